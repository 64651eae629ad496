#!/usr/bin/env python3
"""Writes the machine's steal time every 100 ms, until killed, to the CSV file named.

Steal is CPU time a virtual machine's cores were ready to run but the hypervisor ran another
guest instead (the eighth field of /proc/stat's "cpu" line, summed over the cores, in clock
ticks of 1/USER_HZ s). A burst of it while every agent is late is the host's stall, not ours.

Usage: scripts/steal_watch.py OUT.csv
"""
import os
import sys
import time

TICK_MS = 1000.0 / os.sysconf("SC_CLK_TCK")


def steal_ticks():
    with open("/proc/stat") as f:
        return int(f.readline().split()[8])


def main():
    with open(sys.argv[1], "w", buffering=1) as out:
        out.write("t_s,steal_ms\n")
        start, last = time.monotonic(), steal_ticks()
        try:
            while True:
                time.sleep(0.1)
                now = steal_ticks()
                out.write(f"{time.monotonic() - start:.3f},{(now - last) * TICK_MS:.0f}\n")
                last = now
        except KeyboardInterrupt:
            pass


if __name__ == "__main__":
    main()

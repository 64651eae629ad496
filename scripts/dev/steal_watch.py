#!/usr/bin/env python3
"""Writes the machine's steal time, and how late this loop woke, every PERIOD s until killed.

Steal is CPU time a virtual machine's cores were ready to run but the hypervisor ran another
guest instead (the eighth field of /proc/stat's "cpu" line, summed over the cores, in clock
ticks of 1/USER_HZ s). A burst of it while every agent is late is the host's stall, not ours;
`late_ms`, how much longer than PERIOD a sleep took, shows a stall of the whole guest as this
loop saw it.

Usage: scripts/dev/steal_watch.py OUT.csv [PERIOD_S]   (default 0.1)
"""
import os
import sys
import time
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from usage import check_args  # noqa: E402  (scripts/usage.py)


TICK_MS = 1000.0 / os.sysconf("SC_CLK_TCK")


def steal_ticks():
    with open("/proc/stat") as f:
        return int(f.readline().split()[8])


def main():
    check_args(__doc__, 1, 2)
    period_s = float(sys.argv[2]) if len(sys.argv) > 2 else 0.1
    with open(sys.argv[1], "w", buffering=1) as out:
        out.write("t_s,late_ms,steal_ms\n")
        start = before = time.monotonic()
        last = steal_ticks()
        try:
            while True:
                time.sleep(period_s)
                now, steal = time.monotonic(), steal_ticks()
                late_ms = (now - before - period_s) * 1e3
                out.write(f"{now - start:.3f},{late_ms:.1f},{(steal - last) * TICK_MS:.0f}\n")
                before, last = now, steal
        except KeyboardInterrupt:
            pass


if __name__ == "__main__":
    main()

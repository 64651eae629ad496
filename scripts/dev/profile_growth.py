#!/usr/bin/env python3
"""What grows per agent between two swarm sizes: two `perf record -a` profiles, each normalised
to samples per agent per simulated second, grouped (docs/PERFORMANCE.md, "Scaling").

    scripts/dev/profile_growth.py SMALL.data AGENT_SIM_S_SMALL BIG.data AGENT_SIM_S_BIG

AGENT_SIM_S is agents × simulated seconds the profile covers (the whole run, or the flight
between two reads of flight.csv's last line). Prints each group's samples per agent-second in
both, and the symbols that grew most.
"""
import collections
import re
import subprocess
import sys
import os
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from usage import check_args  # noqa: E402  (scripts/usage.py)


GROUPS = [
    ("replanner", "replanner"), ("plant", "plant"), ("Receiver", "iceoryx2 receive"),
    ("Subscriber", "iceoryx2 receive"), ("retrieve_returned", "iceoryx2 send"),
    ("send_sample", "iceoryx2 send"), ("memmove", "memmove"), ("memcpy", "memmove"),
    ("pv_native_safe_halt", "idle"), ("radio", "radio and checks"),
    ("message_check", "radio and checks"), ("neighbours", "neighbours"),
    ("flt2dec", "float formatting"), ("bignum", "float formatting"), ("LZ4", "recording"),
    ("XXH", "recording"), ("malloc", "allocator"), ("free", "allocator"),
    ("iceoryx2", "iceoryx2 other"), ("world::", "world"), ("config::", "config"),
]


def load(path):
    out = subprocess.run(
        ["perf", "report", "-i", path, "--no-children", "--sort", "sym", "--stdio", "-F", "sample,sym"],
        capture_output=True, text=True, check=True).stdout
    samples = collections.Counter()
    for line in out.splitlines():
        m = re.match(r"\s+(\d+)\s+\[(.)\]\s+(.*)", line)
        if m:
            samples[m.group(3).strip()] += int(m.group(1))
    return samples


def group(symbol):
    for key, name in GROUPS:
        if key in symbol:
            return name
    return "kernel" if symbol[:1].islower() and "::" not in symbol else "other"


check_args(__doc__, 4, 4)
small, big = load(sys.argv[1]), load(sys.argv[3])
ns, nb = float(sys.argv[2]), float(sys.argv[4])
gs, gb = collections.Counter(), collections.Counter()
for s, v in small.items():
    gs[group(s)] += v
for s, v in big.items():
    gb[group(s)] += v
print(f"samples per agent-second: {sum(small.values()) / ns:.2f} and {sum(big.values()) / nb:.2f}")
for g in sorted(set(gs) | set(gb), key=lambda g: -(gb[g] / nb - gs[g] / ns)):
    print(f"{g:18s} {gs[g] / ns:7.3f} {gb[g] / nb:7.3f} {gb[g] / nb - gs[g] / ns:+7.3f}")
print("symbols that grew most:")
for s in sorted(set(small) | set(big), key=lambda s: -(big[s] / nb - small[s] / ns))[:20]:
    print(f"{small[s] / ns:7.3f} {big[s] / nb:7.3f} {s[:100]}")

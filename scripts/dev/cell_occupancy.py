#!/usr/bin/env python3
"""The most vehicles one radio cell held in a run (docs/PERFORMANCE.md, "Memory per agent").

    scripts/dev/cell_occupancy.py RUN_DIR [CELL_SIDE_M=30]

Reads RUN_DIR/flight.csv tick by tick, counts the vehicles in each radio cell (side = the
sensing range) and prints the largest count, its cell and its time.
"""
import collections
import sys
import os
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from usage import check_args  # noqa: E402  (scripts/usage.py)


check_args(__doc__, 1, 2)
run, side = sys.argv[1], float(sys.argv[2]) if len(sys.argv) > 2 else 30.0
best = (0, None, None)
current, counts = None, collections.Counter()


def close(time_s):
    global best
    if counts:
        n, cell = max((v, k) for k, v in counts.items())
        if n > best[0]:
            best = (n, cell, time_s)


with open(f"{run}/flight.csv") as f:
    next(f)
    for line in f:
        t, _, x, y, _ = line.split(",", 4)
        if t != current:
            close(current)
            counts, current = collections.Counter(), t
        counts[(int(float(x) // side), int(float(y) // side))] += 1
close(current)
print(f"{run}: at most {best[0]} vehicles in one {side:.0f} m radio cell, cell {best[1]}, t = {best[2]} s")

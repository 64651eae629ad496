#!/usr/bin/env python3
"""The most vehicles one radio cell held in a run (docs/PERFORMANCE.md, "Memory per agent").

    scripts/dev/cell_occupancy.py RUN_DIR [CELL_SIDE_M=30]

Reads RUN_DIR/flight.csv tick by tick, counts the vehicles in each radio cell (side = the
sensing range) and prints the largest count, its cell and its time.
"""
import collections
import sys


def check_args(least, most=None):
    """Prints the docstring and exits: 0 on -h/--help, 2 on a wrong number of arguments."""
    args = sys.argv[1:]
    if args[:1] in (["-h"], ["--help"]):
        print(__doc__.strip())
        sys.exit(0)
    if len(args) < least or (most is not None and len(args) > most):
        print(__doc__.strip(), file=sys.stderr)
        sys.exit(2)

check_args(1, 2)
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

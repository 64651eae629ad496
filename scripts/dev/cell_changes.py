#!/usr/bin/env python3
"""How often vehicles change radio cell, and how often they go back to a cell they left less
than 5 s before (what keeping a left cell's ports open for a while could save).

    scripts/dev/cell_changes.py RUN_DIR [CELL_SIDE_M=30]
"""
import math
import sys
import os
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from usage import check_args  # noqa: E402  (scripts/usage.py)


check_args(__doc__, 1, 2)
run, side = sys.argv[1], float(sys.argv[2]) if len(sys.argv) > 2 else 30.0
last, recent = {}, {}
changes = returns = 0
end_s = 0.0
with open(f"{run}/flight.csv") as f:
    next(f)
    for line in f:
        t, vid, x, y, _ = line.split(",", 4)
        t = float(t)
        end_s = max(end_s, t)
        cell = (math.floor(float(x) / side), math.floor(float(y) / side))
        before = last.get(vid)
        if before is not None and cell != before:
            changes += 1
            if any(c == cell and t - left_s < 5.0 for left_s, c in recent.get(vid, [])):
                returns += 1
            recent.setdefault(vid, []).append((t, before))
            recent[vid] = recent[vid][-6:]
        last[vid] = cell
n = len(last)
print(f"{n} vehicles, {end_s:.1f} s: {changes} cell changes, {changes / n / end_s:.3f} a vehicle a second; "
      f"{returns} back into a cell left under 5 s before ({100 * returns / max(changes, 1):.1f} %)")

#!/usr/bin/env python3
"""How far behind and how much faster than its reference a vehicle is in the cruise steps where
the safety filter acts, against the other cruise steps (docs/REPLANNER.md §7, catch_up_mps).
The reference's speed is taken from its positions one recorded step apart.

    python3 scripts/study/lag_at_interventions.py RUN_DIR
"""
import csv
import math
import os
import sys
from collections import defaultdict
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from usage import check_args  # noqa: E402  (scripts/usage.py)


def quantile(xs, q):
    xs = sorted(xs)
    return xs[int(q * (len(xs) - 1))] if xs else float("nan")


def main():
    check_args(__doc__, 1, 1)
    path = os.path.join(sys.argv[1], "flight.csv")
    try:
        rows = list(csv.DictReader(open(path)))
    except OSError as e:
        sys.exit(f"{path}: cannot read: {e.strerror}")
    by_vehicle = defaultdict(list)
    for r in rows:
        by_vehicle[r["id"]].append(r)
    steps = {"intervention": [], "other": []}
    for track in by_vehicle.values():
        for a, b in zip(track, track[1:]):
            dt = float(b["time_s"]) - float(a["time_s"])
            if dt <= 0 or b["mode"] != "cruise":
                continue
            ref_speed = math.hypot(float(b["ref_x_m"]) - float(a["ref_x_m"]),
                                   float(b["ref_y_m"]) - float(a["ref_y_m"])) / dt
            speed = math.hypot(float(b["vx_mps"]), float(b["vy_mps"]))
            lag = math.hypot(float(b["ref_x_m"]) - float(b["x_m"]), float(b["ref_y_m"]) - float(b["y_m"]))
            kind = "intervention" if b["safety"] != "0" else "other"
            steps[kind].append((speed - ref_speed, lag))
    print("| cruise steps | count | faster than the reference p50 / p90 | lag p50 / p90 |")
    print("|---|---|---|---|")
    for kind, xs in steps.items():
        faster = [x[0] for x in xs]
        lag = [x[1] for x in xs]
        print(f"| {kind} | {len(xs)} | {quantile(faster, .5):.2f} / {quantile(faster, .9):.2f} m/s "
              f"| {quantile(lag, .5):.1f} / {quantile(lag, .9):.1f} m |")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""How the safety filter's interventions of runs group into streaks: runs of consecutive
control steps of one vehicle at which the filter changed the command (flight.csv's `safety`
column). Prints, per run directory, the interventions, the share in streaks of at least
MIN_STEPS steps, and the longest streaks with their vehicle, start time and position
(docs/REPLANNER.md §7).

    python3 scripts/study/safety_streaks.py [--min-steps N] [--top K] RUN_DIR [RUN_DIR ...]
"""
import csv
import os
import sys
from collections import defaultdict

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from usage import check_args  # noqa: E402  (scripts/usage.py)


def option(args, name, default):
    """Removes `name VALUE` from args and returns VALUE as an int (or the default)."""
    if name not in args:
        return default
    i = args.index(name)
    try:
        value = int(args[i + 1])
    except (IndexError, ValueError):
        sys.exit(f"error: {name} needs a whole number")
    del args[i : i + 2]
    return value


def streaks_of(path):
    """The streaks of one flight.csv: (steps, vehicle, start time, x, y), longest first."""
    steps = defaultdict(list)
    with open(path, newline="") as f:
        rows = csv.DictReader(f)
        missing = {"time_s", "id", "x_m", "y_m", "safety"} - set(rows.fieldnames or [])
        if missing:
            sys.exit(f"error: {path}: no column {', '.join(sorted(missing))}")
        for r in rows:
            try:
                steps[r["id"]].append(
                    (float(r["time_s"]), r["safety"] == "1", float(r["x_m"]), float(r["y_m"]))
                )
            except ValueError as e:
                sys.exit(f"error: {path}: line {rows.line_num}: {e}")
    out = []
    for vehicle, rows in steps.items():
        rows.sort()
        run, start = 0, None
        for t, acted, x, y in rows + [(None, False, 0.0, 0.0)]:
            if acted:
                if run == 0:
                    start = (t, x, y)
                run += 1
            elif run:
                out.append((run, vehicle) + start)
                run = 0
    out.sort(key=lambda s: -s[0])
    return out


def main():
    args = sys.argv[1:]
    min_steps = option(args, "--min-steps", 10)
    top = option(args, "--top", 5)
    sys.argv[1:] = args
    check_args(__doc__, 1)
    for d in args:
        path = os.path.join(d, "flight.csv")
        if not os.path.isfile(path):
            sys.exit(f"error: {path}: no such file")
        s = streaks_of(path)
        total = sum(n for n, *_ in s)
        long_ = sum(n for n, *_ in s if n >= min_steps)
        share = 100.0 * long_ / total if total else 0.0
        print(f"{d}: {total} interventions in {len(s)} streaks; {long_} ({share:.0f} %) in "
              f"streaks of {min_steps} steps or more")
        for n, vehicle, t, x, y in s[:top]:
            print(f"  {n:4d} steps  vehicle {vehicle:>3}  from {t:.2f} s at ({x:.1f}, {y:.1f}) m")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""The impairment table of docs/COORDINATION.md from `swarm sweep` directories.

    python3 scripts/study/coordination_impairments.py NAME=SWEEP_DIR [NAME=SWEEP_DIR ...]

Each sweep's `sweep.csv` holds runs of one variant (or several, told apart by its `predict`
column); NAME labels the sweep's runs, and a sweep with several predictors labels each run
NAME followed by its predictor (NAME may be empty: `=DIR`), or NAME with `{}` replaced by it.
Within an impairment, variants come in the order of the arguments. Prints one row per variant and impairment (broadcast period, latency, loss):
runs, runs complete (every vehicle arrived, exit 0), collisions, conflicts, the mob, mission
time, smallest separation, and messages and bytes on the radio per run (152 bytes a state).
"""
import csv
import statistics
import sys
import os
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from usage import check_args  # noqa: E402  (scripts/usage.py)

STATE_BYTES = 152


def rows(path):
    return list(csv.DictReader(open(f"{path}/sweep.csv")))


def main():
    check_args(__doc__, 1)
    groups = {}
    rank = {}
    for arg in sys.argv[1:]:
        name, path = arg.split("=", 1)
        rs = rows(path)
        predictors = sorted({r["predict"] for r in rs})
        for r in rs:
            if len(predictors) == 1:
                label = name
            elif "{}" in name:
                label = name.replace("{}", r["predict"])
            else:
                label = f"{name}{r['predict']}"
            rank.setdefault(label, len(rank))
            key = (label, int(r["broadcast_ms"]), int(float(r.get("latency_ms") or 0)), float(r.get("loss") or 0))
            groups.setdefault(key, []).append(r)
    print("| variant | broadcast | latency | loss | runs (complete) | collisions | conflicts (total) "
          "| mob per run, median (range) | mission time, median (range) | smallest separation, median "
          "| messages sent per run, median | radio per run, median |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    order = sorted(groups, key=lambda k: (k[1], k[2], k[3], rank[k[0]]))
    for key in order:
        rs = groups[key]
        f = lambda r, k: float(r[k]) if r[k] not in ("", None) else float("nan")
        mob = [f(r, "mob_inversions") + f(r, "mob_pushed_away") + f(r, "mob_time_lost_s") for r in rs]
        mission = [f(r, "mission_time_s") for r in rs]
        complete = sum(r["exit_code"] == "0" and r["arrived"] == r["agents"] for r in rs)
        coll = sum(int(r["vehicle_collisions"]) + int(r["building_collisions"]) + int(r["ground_collisions"])
                   for r in rs)
        sent = statistics.median(f(r, "messages_sent") for r in rs)
        label, b, l, p = key
        print(f"| {label} | {b} ms | {l} ms | {p:g} | {len(rs)} ({complete}) | {coll} "
              f"| {sum(int(r['conflicts']) for r in rs)} "
              f"| {statistics.median(mob):.2f} ({min(mob):.2f}–{max(mob):.2f}) "
              f"| {statistics.median(mission):.1f} s ({min(mission):.1f}–{max(mission):.1f}) "
              f"| {statistics.median(f(r, 'min_separation_m') for r in rs):.2f} m "
              f"| {sent:.0f} | {sent * STATE_BYTES / 1e6:.2f} MB |")


if __name__ == "__main__":
    main()

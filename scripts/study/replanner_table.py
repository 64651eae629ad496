#!/usr/bin/env python3
"""The table of docs/REPLANNER.md §7 from the runs.csv of scripts/study/replanner_study.sh (or of a
`swarm sweep`'s rows with the same columns): one row per set and filter setting.

    python3 scripts/study/replanner_table.py OUT/runs.csv [LABEL]
"""
import csv
import json
import os
import sys
from collections import OrderedDict
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from usage import check_args  # noqa: E402  (scripts/usage.py)


# Control step of every scenario these sets fly (s): for runs of a binary older than the
# `control_steps` key, steps are counted as agents × sim_s / tick from their summary.json.
TICK_S = 0.02


def num(x):
    try:
        return float(x)
    except (TypeError, ValueError):
        return None


def main():
    check_args(__doc__, 1, 2)
    path = sys.argv[1]
    label = sys.argv[2] if len(sys.argv) > 2 else ""
    groups = OrderedDict()
    here = os.path.dirname(path)
    with open(path) as f:
        for r in csv.DictReader(f):
            if not r["control_steps"]:
                run = os.path.join(here, f"{r['set']}-{r['case']}-{r['safety']}", "summary.json")
                try:
                    j = json.load(open(run))
                    r["control_steps"] = str(round(j["agents"] * j["sim_s"] / TICK_S))
                except (OSError, ValueError, KeyError):
                    pass
            groups.setdefault((r["set"], r["safety"]), []).append(r)
    print("| set | filter | runs | runs with a collision | vehicle / building / ground | arrived "
          "| smallest separation | smallest clearance | lowest altitude | mission time mean / max "
          "| interventions per 1000 steps | converged solves |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for (set_, safety), rows in groups.items():
        total = lambda k: sum(int(num(r[k]) or 0) for r in rows)
        low = lambda k: min((num(r[k]) for r in rows if num(r[k]) is not None), default=None)
        collided = sum(1 for r in rows
                       if (num(r["vehicle_collisions"]) or 0) + (num(r["building_collisions"]) or 0)
                       + (num(r["ground_collisions"]) or 0) > 0 or r["exit"] not in ("0", "3"))
        times = [num(r["mission_time_s"]) for r in rows if num(r["mission_time_s"]) is not None]
        steps = total("control_steps")
        solves = sum(total(k) for k in ("converged", "iteration_cap", "time_budget", "stalled"))
        per_k = f"{1000 * total('safety_interventions') / steps:.1f}" if steps else "—"
        conv = f"{100 * total('converged') / solves:.1f} %" if solves else "—"
        fmt = lambda v: "—" if v is None else f"{v:.2f} m"
        name = f"{label} {set_}".strip()
        print(f"| {name} | {safety} | {len(rows)} | {collided} of {len(rows)} ({100 * collided / len(rows):.0f} %) "
              f"| {total('vehicle_collisions')} / {total('building_collisions')} / {total('ground_collisions')} "
              f"| {total('arrived')} of {total('agents')} | {fmt(low('min_separation_m'))} "
              f"| {fmt(low('min_building_clearance_m'))} | {fmt(low('min_altitude_m'))} "
              f"| {sum(times) / len(times):.1f} / {max(times):.1f} s | {per_k} | {conv} |"
              if times else f"| {name} | {safety} | {len(rows)} | runs failed | | | | | | | | |")
    # Runs of a binary that counts interventions by kind (summary.json `safety_causes`).
    causes = [(k, rows) for k, rows in groups.items() if any(r.get("safety_surfaces") for r in rows)]
    if causes:
        print()
        print("| set | filter | interventions | for surfaces / ground / neighbours |")
        print("|---|---|---|---|")
        for (set_, safety), rows in causes:
            total = lambda k: sum(int(num(r.get(k)) or 0) for r in rows)
            name = f"{label} {set_}".strip()
            print(f"| {name} | {safety} | {total('safety_interventions')} "
                  f"| {total('safety_surfaces')} / {total('safety_ground')} / {total('safety_neighbours')} |")


if __name__ == "__main__":
    main()

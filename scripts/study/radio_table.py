#!/usr/bin/env python3
"""The radio study's table of docs/REPLANNER.md §7 from a `swarm sweep`'s sweep.csv: one row per
broadcast period (latencies, losses and seeds pooled), and a total row.

    python3 scripts/study/radio_table.py OUT/sweep.csv LABEL
"""
import csv
import sys
from collections import OrderedDict
import os
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from usage import check_args  # noqa: E402  (scripts/usage.py)


def num(x):
    try:
        return float(x)
    except (TypeError, ValueError):
        return None


def row(label, rows):
    total = lambda k: sum(int(num(r[k]) or 0) for r in rows)
    low = lambda k: min((num(r[k]) for r in rows if num(r[k]) is not None), default=None)
    hit = sum(1 for r in rows
              if total_of(r, ("vehicle_collisions", "building_collisions", "ground_collisions")) > 0)
    steps = total("control_steps")
    solves = sum(total(f"mpc_solves_{k}") for k in ("converged", "iteration_cap", "time_budget", "stalled"))
    fmt = lambda v: "—" if v is None else f"{v:.2f} m"
    per_k = f"{1000 * total('safety_interventions') / steps:.1f}" if steps else "—"
    conv = f"{100 * total('mpc_solves_converged') / solves:.0f} %" if solves else "—"
    return (f"| {label} | {len(rows)} | {hit} ({100 * hit / len(rows):.0f} %) "
            f"| {total('vehicle_collisions')} / {total('building_collisions')} / {total('ground_collisions')} "
            f"| {total('arrived')} of {total('agents')} | {fmt(low('min_separation_m'))} "
            f"| {fmt(low('min_building_clearance_m'))} | {fmt(low('min_altitude_m'))} | {per_k} | {conv} |")


def total_of(r, keys):
    return sum(int(num(r[k]) or 0) for k in keys)


def main():
    check_args(__doc__, 2, 2)
    path, label = sys.argv[1], sys.argv[2]
    groups = OrderedDict()
    rows = list(csv.DictReader(open(path)))
    for r in sorted(rows, key=lambda r: int(r["broadcast_ms"])):
        groups.setdefault(r["broadcast_ms"], []).append(r)
    for b, rs in groups.items():
        print(row(f"{label}, {b} ms", rs))
    print(row(f"{label}, all", rows))


if __name__ == "__main__":
    main()

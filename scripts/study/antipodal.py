#!/usr/bin/env python3
"""Writes the antipodal benchmark of the multi-robot planning literature as scenario files:
N vehicles hovering on a circle in open air, each flying to the point opposite its start
through the common centre.

    scripts/study/antipodal.py N RADIUS_M OUT.toml

Goals are cell centres (the schema's designated points): the cell grid is symmetric about the
centre, each vehicle's goal is the cell centre nearest the antipode of its place on the circle,
and its start is the exact point reflection of that goal, so start and goal are antipodal to
the centimetre. One team, whose split point is the centre: every reference passes through it.
"""
import argparse
import math
import pathlib

parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
parser.add_argument("n", metavar="N", type=int, help="vehicles")
parser.add_argument("radius", metavar="RADIUS_M", type=float, help="radius of the circle (m)")
parser.add_argument("out", metavar="OUT.toml", help="the scenario file to write")
args = parser.parse_args()
n, radius, out = args.n, args.radius, args.out
cell = 2.0
half = radius + 10.0
cols = int(2 * half / cell)
origin = -cols * cell / 2.0
altitude = 10.0

goals, cells = [], []
for i in range(n):
    a = 2 * math.pi * i / n
    gx, gy = -radius * math.cos(a), -radius * math.sin(a)
    c = min(cols - 1, max(0, int((gx - origin) / cell)))
    r = min(cols - 1, max(0, int((gy - origin) / cell)))
    cx, cy = origin + (c + 0.5) * cell, origin + (r + 0.5) * cell
    goals.append((cx, cy))
    cells.append(r * cols + c + 1)
starts = [(-x, -y) for x, y in goals]
for i in range(n):
    for j in range(i + 1, n):
        assert math.dist(starts[i], starts[j]) > 3.0, "starts too close"

fmt = lambda v: f"{v:.3f}"
lines = [
    f"# Antipodal benchmark: {n} vehicles on a {radius:g} m circle in open air, each flying to the",
    "# point opposite its start through the common centre (the standard crossing test of the",
    "# multi-robot planning literature). Written by scripts/study/antipodal.py; replanner values are",
    "# fort_benning.toml's, untuned for this test.",
    "",
    f'name = "antipodal_{n}"',
    "seed = 1",
    "",
    "[map]",
    f"min_m = [{fmt(-half - 20)}, {fmt(-half - 20)}, 0.0]",
    f"max_m = [{fmt(half + 20)}, {fmt(half + 20)}, 30.0]",
    "buildings = []",
    "",
    "[cells]",
    f"origin_m = [{fmt(origin)}, {fmt(origin)}]",
    f"size_m = {cell}",
    f"columns = {cols}",
    f"rows = {cols}",
    "",
    "[vehicles]",
    f"count = {n}",
    "radius_m = 1.0",
    "cruise_speed_mps = 10.0",
    "max_speed_mps = 12.0",
    "max_climb_mps = 3.0",
    "max_accel_mps2 = 4.0",
    "starts_m = [" + ", ".join(f"[{fmt(x)}, {fmt(y)}, {altitude}]" for x, y in starts) + "]",
    "",
    "[vehicles.formation]                       # unused: starts_m gives every start",
    f"center_m = [0.0, 0.0, {altitude}]",
    f"columns = {n}",
    "rows = 1",
    "spacing_m = 10.0",
    "heading_deg = 0.0",
    "speed_mps = 0.0",
    "",
    "[[teams]]",
    'name = "all"',
    'band = "above_roofs"',
    f"altitude_min_m = {altitude - 1}",
    f"altitude_max_m = {altitude + 1}",
    "members = [" + ", ".join(str(i) for i in range(n)) + "]",
    "cells = [" + ", ".join(str(c) for c in cells) + "]",
    f"split_m = [0.0, 0.0, {altitude}]",
    "",
]
base = (pathlib.Path(__file__).resolve().parents[2] / "config/scenarios/fort_benning.toml").read_text()
tail = base[base.index("[radio]"):]
text = "\n".join(lines) + "\n" + tail.replace("time_limit_s = 150.0", "time_limit_s = 60.0")
open(out, "w").write(text)

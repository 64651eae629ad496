#!/usr/bin/env python3
"""Writes the district of world/src/import/tests.rs as GeoJSON: 6 x 6 blocks 20 m wide on a
40 m pitch near Nuremberg, 12 to 20 m tall, one of them (column 3, row 2) an 80 m tower. The
map of docs/SCENARIO.md's "roof line": import it, then fly it.

    scripts/dev/tower_district.py OUT.geojson
"""
import json
import math
import os
import sys
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from usage import check_args  # noqa: E402  (scripts/usage.py)

check_args(__doc__, 1, 1)
lat0, lon0 = 49.46, 11.15
deg_per_m = 1 / 111_000
lon_per_m = deg_per_m / math.cos(math.radians(lat0))
features = []
for i in range(6):
    for j in range(6):
        x, y = i * 40, j * 40
        ring = [[lon0 + (x + dx) * lon_per_m, lat0 + (y + dy) * deg_per_m]
                for dx, dy in [(0, 0), (20, 0), (20, 20), (0, 20), (0, 0)]]
        height = 80.0 if (i, j) == (3, 2) else 12.0 + ((i + 2 * j) % 5) * 2.0
        features.append({"type": "Feature", "properties": {"height": height},
                         "geometry": {"type": "Polygon", "coordinates": [ring]}})
with open(sys.argv[1], "w") as out:
    json.dump({"type": "FeatureCollection", "features": features}, out)
print(f"{sys.argv[1]}: {len(features)} buildings")

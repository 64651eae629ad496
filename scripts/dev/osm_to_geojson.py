#!/usr/bin/env python3
"""Writes the buildings of an OpenStreetMap file as GeoJSON with libosmium's area assembler
(pyosmium), the converter `osmium export` is built on: the independent reading that
`swarm scenario import --osm` is compared with (tests/import_osm.rs, docs/SCENARIO.md).

usage: python3 scripts/dev/osm_to_geojson.py IN.osm[.pbf] OUT.geojson
needs: pip install osmium   (pyosmium 4; wheels bundle libosmium)
"""
import json
import sys

try:
    import osmium
except ImportError:
    sys.exit("osm_to_geojson.py: needs pyosmium: pip install osmium")

KEYS = ("building", "height", "building:height", "render_height", "building:levels", "levels")


class Buildings(osmium.SimpleHandler):
    def __init__(self):
        super().__init__()
        self.features = []

    def area(self, a):
        building = a.tags.get("building")
        if building is None or building == "no":
            return
        polygons = []
        for outer in a.outer_rings():
            rings = [[[n.lon, n.lat] for n in outer]]
            for inner in a.inner_rings(outer):
                rings.append([[n.lon, n.lat] for n in inner])
            polygons.append(rings)
        kind = "way" if a.from_way() else "relation"
        properties = {k: a.tags[k] for k in KEYS if k in a.tags}
        properties["@id"] = f"{kind}/{a.orig_id()}"
        self.features.append({
            "type": "Feature",
            "properties": properties,
            "geometry": {"type": "MultiPolygon", "coordinates": polygons},
        })


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__.strip().splitlines()[-2])
    handler = Buildings()
    handler.apply_file(sys.argv[1], locations=True)
    with open(sys.argv[2], "w") as out:
        json.dump({"type": "FeatureCollection", "features": handler.features}, out, separators=(",", ":"))
        out.write("\n")
    print(f"{sys.argv[2]}: {len(handler.features)} buildings from {sys.argv[1]}")


if __name__ == "__main__":
    main()

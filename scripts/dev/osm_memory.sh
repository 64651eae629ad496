#!/usr/bin/env bash
# Peak memory and time of `swarm scenario import --osm` on a regional-extract-sized file:
# a synthetic town of N buildings as OSM XML, and as PBF when pyosmium is installed
# (pip install osmium), cut to a 200 m square. docs/SCENARIO.md quotes its figures.
# usage: scripts/dev/osm_memory.sh [N=400000] [DIR=/tmp/osm_memory]
set -euo pipefail
cd "$(dirname "$0")/../.."
n=${1:-400000}
dir=${2:-/tmp/osm_memory}
swarm=${SWARM:-target/release/swarm}
mkdir -p "$dir"
python3 scripts/dev/osm_town.py "$n" "$dir/town.osm"
files=("$dir/town.osm")
if python3 -c "import osmium" 2>/dev/null; then
    python3 - "$dir/town.osm" "$dir/town.osm.pbf" <<'PY'
import sys, osmium
w = osmium.SimpleWriter(sys.argv[2])
for o in osmium.FileProcessor(sys.argv[1]):
    w.add(o)
w.close()
PY
    files+=("$dir/town.osm.pbf")
fi
for f in "${files[@]}"; do
    printf '%s (%s bytes): ' "$f" "$(stat -c %s "$f")"
    /usr/bin/time -f '%M kB peak, %e s' "$swarm" scenario import --osm "$f" \
        --origin 49.01,11.01 --radius-m 100 --out "$dir/out.toml" 2>&1 >/dev/null | tail -1
done

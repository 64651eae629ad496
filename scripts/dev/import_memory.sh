#!/usr/bin/env bash
# Memory and time of `swarm scenario import` on two large files (docs/SCENARIO.md): writes a
# 100 MB FeatureCollection of 12 m buildings on a 25 m pitch and a town with one polygon of 10^6
# vertices, imports each (the first cut to a 200 m square, then whole), and prints the peak
# resident set and wall time of each import from /usr/bin/time.
set -euo pipefail
usage="usage: [SWARM=target/release/swarm] scripts/dev/import_memory.sh [DIR=/tmp/urban-swarm-import-memory]"
case ${1:-} in -h | --help) echo "$usage"; exit 0 ;; esac
if [ $# -gt 1 ]; then echo "$usage" >&2; exit 2; fi
repo=$(cd "$(dirname "$0")/../.." && pwd)
dir=${1:-/tmp/urban-swarm-import-memory}; swarm=${SWARM:-$repo/target/release/swarm}
mkdir -p "$dir"
python3 - "$dir" <<'PY'
import math, sys
d = sys.argv[1]
lat0, lon0 = 52.5, 13.4
m_lat = 1 / 111000; m_lon = m_lat / math.cos(math.radians(lat0))
with open(f"{d}/hundred_megabytes.geojson", "w") as out:
    out.write('{"type": "FeatureCollection", "features": [')
    written, k = 0, 0
    while written < 100 << 20:
        x, y = (k % 2000) * 25.0, (k // 2000) * 25.0
        p = lambda dx, dy: "[%.8f,%.8f]" % (lon0 + (x + dx) * m_lon, lat0 + (y + dy) * m_lat)
        f = '%s{"type":"Feature","id":"b%d","properties":{"height":9},"geometry":{"type":"Polygon","coordinates":[[%s,%s,%s,%s,%s]]}}' % (
            "" if k == 0 else ",", k, p(0, 0), p(12, 0), p(12, 12), p(0, 12), p(0, 0))
        out.write(f); written += len(f); k += 1
    out.write("]}")
ring = lambda pts: "[" + ",".join("[%.9f,%.9f]" % (lon0 + x * m_lon, lat0 + y * m_lat) for x, y in pts + pts[:1]) + "]"
town = ['{"type":"Feature","properties":{"height":12},"geometry":{"type":"Polygon","coordinates":[%s]}}'
        % ring([(i * 40, j * 40), (i * 40 + 20, j * 40), (i * 40 + 20, j * 40 + 20), (i * 40, j * 40 + 20)])
        for i in range(3) for j in range(3)]
n = 1_000_000
circle = [(200 + 15 * math.cos(2 * math.pi * k / n), 40 + 15 * math.sin(2 * math.pi * k / n)) for k in range(n)]
town.append('{"type":"Feature","properties":{"height":20},"geometry":{"type":"Polygon","coordinates":[%s]}}' % ring(circle))
with open(f"{d}/million_vertices.geojson", "w") as out:
    out.write('{"type":"FeatureCollection","features":[%s]}' % ",".join(town))
PY
run() { # name args...
  local name=$1; shift
  /usr/bin/time -f "$name: peak %M kB, %e s wall" "$swarm" scenario import "$@" > /dev/null 2> "$dir/$name.err" || true
  tail -1 "$dir/$name.err"
}
run cut_100mb --geojson "$dir/hundred_megabytes.geojson" --origin 52.5003,13.4005 --radius-m 100 --agents 4 --out "$dir/cut.toml"
run whole_100mb --geojson "$dir/hundred_megabytes.geojson" --out "$dir/whole.toml"
run million --geojson "$dir/million_vertices.geojson" --agents 4 --out "$dir/million.toml"

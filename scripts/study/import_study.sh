#!/usr/bin/env bash
# Flying an imported city nobody tuned for (docs/SCENARIO.md, "Bring your own city"): imports the
# shipped Berlin extract (data/berlin_potsdamer_platz) as five squares of 300 m around different
# origins, each with SEEDS seeds (the seed draws the designated cells), and the whole 850 m
# extract with WHOLE_SEEDS seeds; flies every scenario with 16 vehicles and writes OUT/import.csv,
# then prints per set the runs, the share that arrived, collisions and conflicts.
set -euo pipefail
usage="usage: [SWARM=target/release/swarm] scripts/study/import_study.sh [OUT=/tmp/urban-swarm-import] [SEEDS=5] [WHOLE_SEEDS=3]"
case ${1:-} in -h | --help) echo "$usage"; exit 0 ;; esac
if [ $# -gt 3 ] || ! [[ ${2:-5} =~ ^[0-9]+$ && ${3:-3} =~ ^[0-9]+$ ]]; then echo "$usage" >&2; exit 2; fi
repo=$(cd "$(dirname "$0")/../.." && pwd)
swarm=${SWARM:-$repo/target/release/swarm}
out=${1:-/tmp/urban-swarm-import}; seeds=${2:-5}; whole_seeds=${3:-3}
mkdir -p "$out"
data=$repo/data/berlin_potsdamer_platz/buildings.geojson
csv=$out/import.csv
echo "set,seed,exit,arrived,agents,vehicle_collisions,building_collisions,ground_collisions,conflicts,min_separation_m,min_building_clearance_m,mission_time_s" > "$csv"
row() { # set seed dir code
  python3 - "$@" >> "$csv" <<'PY'
import json, sys
name, seed, d, code = sys.argv[1:5]
try:
    s = json.load(open(f"{d}/summary.json"))
except Exception:
    print(f"{name},{seed},{code},,,,,,,,,"); sys.exit()
print(f"{name},{seed},{code},{s['arrived']},{s['agents']},{s['vehicle_collisions']},{s['building_collisions']},"
      f"{s['ground_collisions']},{s['conflicts']},{s['min_separation_m']},{s['min_building_clearance_m']},{s['mission_time_s']}")
PY
}
fly() { # set seed import-args...
  local name=$1 seed=$2; shift 2
  local f=$out/${name}_$seed.toml d=$out/${name}_$seed
  if ! "$swarm" scenario import --geojson "$data" --seed "$seed" "$@" --out "$f" > "$d.import.log" 2>&1; then
    echo "$name,$seed,import-failed,,,,,,,,," >> "$csv"; return
  fi
  local code=0
  "$swarm" run --scenario "$f" --quiet --force --no-mcap --out "$d" > "$d.log" 2>&1 || code=$?
  row "$name" "$seed" "$d" "$code"
}
for origin in 52.5095,13.3740 52.5064,13.3760 52.5040,13.3780 52.5080,13.3790 52.5050,13.3725; do
  for s in $(seq 1 "$seeds"); do
    fly "cut_${origin/,/_}" "$s" --origin "$origin" --radius-m 150
  done
done
for s in $(seq 1 "$whole_seeds"); do
  fly whole "$s"
done
python3 - "$csv" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
def summary(name, rs):
    flown = [r for r in rs if r["arrived"]]
    arrived = sum(int(r["arrived"]) for r in flown); agents = sum(int(r["agents"]) for r in flown)
    col = sum(int(r["vehicle_collisions"]) + int(r["building_collisions"]) + int(r["ground_collisions"]) for r in flown)
    conf = sum(int(r["conflicts"]) for r in flown)
    complete = sum(1 for r in flown if r["arrived"] == r["agents"])
    seps = [float(r["min_separation_m"]) for r in flown]
    print(f"{name:10s} runs {len(rs):2d} (flown {len(flown)}), complete {complete}/{len(flown)}, "
          f"arrived {arrived}/{agents} ({100.0 * arrived / max(agents, 1):.1f} %), collisions {col}, conflicts {conf}, "
          f"smallest separation {min(seps) if seps else float('nan'):.2f} m")
cuts = [r for r in rows if r["set"].startswith("cut_")]
summary("squares", cuts)
summary("whole", [r for r in rows if r["set"] == "whole"])
PY

#!/usr/bin/env bash
# The mob at corridor mouths (docs/COORDINATION.md), measured over seeds. Sets: Fort Benning with
# the start perturbation (2 m, ±1 m/s; seeds differ), generated 16-agent towns with 5 m alleys,
# and hard towns (8 m streets, alleys, towers, irregular, corner entry). PREDICT and CORRIDOR, if
# given, are passed as --predict and --corridor-order. Writes OUT/mob.csv and prints, per set,
# the median and range of each figure over the seeds; scripts/study/mob_table.py tabulates and
# plots several such OUT/mob.csv.
set -euo pipefail
usage="usage: [SWARM=target/release/swarm] [PREDICT=cv|intent|...] [CORRIDOR=on|off] scripts/study/mob.sh [OUT=/tmp/urban-swarm-mob] [SEEDS=10]"
case ${1:-} in -h | --help) echo "$usage"; exit 0 ;; esac
if [ $# -gt 2 ] || ! [[ ${2:-10} =~ ^[1-9][0-9]*$ ]]; then echo "$usage" >&2; exit 2; fi
abs() { case $1 in /*) echo "$1" ;; *) echo "$PWD/$1" ;; esac; }
repo=$(cd "$(dirname "$0")/../.." && pwd)
swarm=${SWARM:-$repo/target/release/swarm}
[[ $swarm == */* ]] && swarm=$(abs "$swarm")
out=$(abs "${1:-/tmp/urban-swarm-mob}"); seeds=${2:-10}
cd "$repo"   # the default mission's scenario path is relative to the repository
mkdir -p "$out"
extra=()
if [ -n "${PREDICT:-}" ]; then extra+=(--predict "$PREDICT"); fi
if [ -n "${CORRIDOR:-}" ]; then extra+=(--corridor-order "$CORRIDOR"); fi
csv=$out/mob.csv
echo "set,seed,exit,arrived,agents,vehicle_collisions,building_collisions,conflicts,min_separation_m,mission_time_s,mouths,entries,inversions,pushed_away,time_lost_s,stop_and_go,mob" > "$csv"
row() { # set seed dir code
  python3 - "$@" >> "$csv" <<'PY'
import json, sys
name, seed, d, code = sys.argv[1:5]
try:
    s = json.load(open(f"{d}/summary.json"))
except Exception:
    print(f"{name},{seed},{code},,,,,,,,,,,,,,"); sys.exit()
m = s["mob"]
mob = m["inversions"] + m["pushed_away"] + m["time_lost_s"]
print(f"{name},{seed},{code},{s['arrived']},{s['agents']},{s['vehicle_collisions']},{s['building_collisions']},"
      f"{s['conflicts']},{s['min_separation_m']},{s['mission_time_s']},{m['corridor_mouths']},{m['entries']},"
      f"{m['inversions']},{m['pushed_away']},{m['time_lost_s']:.2f},{m['stop_and_go']},{mob:.2f}")
PY
}
for s in $(seq 1 "$seeds"); do
  d=$out/fort_benning_$s
  code=0
  "$swarm" run --quiet --force --out "$d" --seed "$s" --start-jitter-m 2 --speed-jitter-mps 1 "${extra[@]}" > "$d.log" 2>&1 || code=$?
  row fort_benning "$s" "$d" "$code"
  for town in alleys hard; do
    f=$out/${town}_$s.toml
    if [ $town = alleys ]; then opts=(--alleys); else opts=(--street-m 8 --alleys --towers --irregular --corner-entry); fi
    "$swarm" scenario generate --agents 16 --seed "$s" "${opts[@]}" --out "$f" > /dev/null || continue
    d=$out/${town}_$s
    code=0
    "$swarm" run --scenario "$f" --quiet --force --out "$d" "${extra[@]}" > "$d.log" 2>&1 || code=$?
    row "$town" "$s" "$d" "$code"
  done
  tail -n 3 "$csv" >&2
done
python3 - "$csv" <<'PY'
import csv, statistics, sys
rows = list(csv.DictReader(open(sys.argv[1])))
keys = ["inversions", "pushed_away", "time_lost_s", "stop_and_go", "mob", "mission_time_s", "conflicts",
        "min_separation_m"]
for name in dict.fromkeys(r["set"] for r in rows):
    rs = [r for r in rows if r["set"] == name and r["arrived"]]
    coll = sum(int(r["vehicle_collisions"]) + int(r["building_collisions"]) for r in rs)
    arrived = sum(int(r["arrived"]) for r in rs); agents = sum(int(r["agents"]) for r in rs)
    print(f"{name}: {len(rs)} runs, {arrived}/{agents} arrived, {coll} collisions, "
          f"{sum(int(r['exit'] != '0') for r in rs)} non-zero exits")
    for k in keys:
        v = [float(r[k]) for r in rs]
        print(f"  {k:16s} median {statistics.median(v):8.2f}   range {min(v):.2f} .. {max(v):.2f}   total {sum(v):.2f}")
PY

#!/usr/bin/env bash
# Flies the default mission N times with --kill-random K (seeds 1..N) in lockstep and prints a
# Markdown table of the outcomes: the study in docs/RESILIENCE.md (results in
# docs/studies/resilience/). Each run's directory and log are kept in OUT.
set -euo pipefail
usage="usage: [SWARM=target/release/swarm] scripts/study/resilience.sh [N=20] [K=4] [OUT=/tmp/urban-swarm-resilience]"
case ${1:-} in -h | --help) echo "$usage"; exit 0 ;; esac
if [ $# -gt 3 ] || ! [[ ${1:-20} =~ ^[1-9][0-9]*$ && ${2:-4} =~ ^[0-9]+$ ]]; then echo "$usage" >&2; exit 2; fi
abs() { case $1 in /*) echo "$1" ;; *) echo "$PWD/$1" ;; esac; }
repo=$(cd "$(dirname "$0")/../.." && pwd)
swarm=${SWARM:-$repo/target/release/swarm}
[[ $swarm == */* ]] && swarm=$(abs "$swarm")
n=${1:-20}; k=${2:-4}; out=$(abs "${3:-/tmp/urban-swarm-resilience}")
cd "$repo"   # the default mission's scenario path is relative to the repository
[ -x "$swarm" ] || command -v "$swarm" > /dev/null || { echo "error: no swarm binary $swarm (cargo build --release, or SWARM=...)" >&2; exit 2; }
mkdir -p "$out"
echo "| seed | killed (id@s) | arrived | lost | cells covered | vehicle collisions | building collisions | ground collisions | conflicts | min separation (m) | mission time (s) | exit |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|"
for seed in $(seq 1 "$n"); do
  dir="$out/seed-$seed"
  code=0
  "$swarm" run --quiet --force --seed "$seed" --kill-random "$k" --out "$dir" > "$dir.log" 2>&1 || code=$?
  python3 - "$dir" "$seed" "$code" <<'PY'
import json, sys, csv
d, seed, code = sys.argv[1], sys.argv[2], sys.argv[3]
s = json.load(open(f"{d}/summary.json"))
kills = [f"{r['vehicle']}@{float(r['time_s']):g}" for r in csv.DictReader(open(f"{d}/events.csv")) if r['kind'] == 'kill']
print(f"| {seed} | {' '.join(kills)} | {s['arrived']} | {s['lost']} | {s['cells_covered']} | {s['vehicle_collisions']} | {s['building_collisions']} | {s.get('ground_collisions', '')} | {s['conflicts']} | {s['min_separation_m']:.2f} | {s['mission_time_s']:.1f} | {code} |")
PY
done

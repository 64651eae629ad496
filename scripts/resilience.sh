#!/usr/bin/env bash
# Flies the default mission N times with --kill-random K (seeds 1..N) in lockstep and prints a
# Markdown table of the outcomes: the study in docs/RESILIENCE.md.
#   scripts/resilience.sh [N=20] [K=4] [OUT=/tmp/urban-swarm-resilience]
# SWARM=path/to/swarm uses that binary instead of building target/release/swarm.
set -euo pipefail
n="${1:-20}"; k="${2:-4}"; out="${3:-/tmp/urban-swarm-resilience}"
cd "$(dirname "$0")/.."
swarm="${SWARM:-./target/release/swarm}"
mkdir -p "$out"
[ -n "${SWARM:-}" ] || cargo build --release --quiet
echo "| seed | killed (id@s) | arrived | lost | cells covered | vehicle collisions | building collisions | ground collisions | conflicts | min separation (m) | mission time (s) | exit |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|"
for seed in $(seq 1 "$n"); do
  dir="$out/seed-$seed"
  set +e
  "$swarm" run --quiet --force --seed "$seed" --kill-random "$k" --out "$dir" > "$dir.log" 2>&1
  code=$?
  set -e
  python3 - "$dir" "$seed" "$code" <<'PY'
import json, sys, csv
d, seed, code = sys.argv[1], sys.argv[2], sys.argv[3]
s = json.load(open(f"{d}/summary.json"))
kills = [f"{r['vehicle']}@{float(r['time_s']):g}" for r in csv.DictReader(open(f"{d}/events.csv")) if r['kind'] == 'kill']
print(f"| {seed} | {' '.join(kills)} | {s['arrived']} | {s['lost']} | {s['cells_covered']} | {s['vehicle_collisions']} | {s['building_collisions']} | {s.get('ground_collisions', '')} | {s['conflicts']} | {s['min_separation_m']:.2f} | {s['mission_time_s']:.1f} | {code} |")
PY
done

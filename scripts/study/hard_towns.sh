#!/usr/bin/env bash
# Hard generated towns (8 m streets, 5 m alleys, 30-60 m towers, irregular blocks, teams entering
# at corners), each flown once in lockstep: the study of docs/REPLANNER.md §6. For each seed S in
# 1..SEEDS: `swarm scenario generate --agents AGENTS --seed S --street-m 8 --alleys --towers
# --irregular --corner-entry`, then `swarm run` on it. Writes OUT/hard.csv, one row per run.
# With BASE_SWARM=BIN, every town is flown by that baseline binary too (rows "base"), on a copy of
# the scenario without the keys an older binary does not know ([safety], input_set, ...).
set -euo pipefail
usage="usage: [SWARM=target/release/swarm] [BASE_SWARM=BIN] scripts/study/hard_towns.sh AGENTS SEEDS OUT"
case ${1:-} in -h | --help) echo "$usage"; exit 0 ;; esac
if [ $# -ne 3 ] || ! [[ $1 =~ ^[1-9][0-9]*$ && $2 =~ ^[1-9][0-9]*$ ]]; then echo "$usage" >&2; exit 2; fi
repo=$(cd "$(dirname "$0")/../.." && pwd)
swarm=${SWARM:-$repo/target/release/swarm}
base=${BASE_SWARM:-}
n=$1; seeds=$2; out=$3
mkdir -p "$out"
echo "agents,seed,version,exit,arrived,agents_total,vehicle_collisions,building_collisions,ground_collisions,min_separation_m,min_building_clearance_m,min_altitude_m,mission_time_s,safety_interventions" > "$out/hard.csv"
for s in $(seq 1 "$seeds"); do
  f=$out/h${n}_$s.toml
  "$swarm" scenario generate --agents "$n" --seed "$s" --street-m 8 --alleys --towers --irregular --corner-entry --out "$f" > /dev/null \
    || { echo "generate failed $s" >&2; continue; }
  versions=(new)
  if [ -n "$base" ]; then
    versions+=(base)
    python3 - "$f" "$out/h${n}_${s}_base.toml" <<'PY'
import sys,re
src=open(sys.argv[1]).read().splitlines()
out=[];skip=False
for l in src:
    if l.strip()=="[safety]": skip=True; continue
    if skip and l.startswith("["): skip=False
    if skip: continue
    if re.match(r"^(input_set|pass_right_bias_m|tracking_linear_beyond_m|position_jitter_m|speed_jitter_mps)\s*=",l): continue
    out.append(l)
open(sys.argv[2],"w").write("\n".join(out)+"\n")
PY
  fi
  for v in "${versions[@]}"; do
    if [ "$v" = new ]; then bin=$swarm; sc=$f; else bin=$base; sc=$out/h${n}_${s}_base.toml; fi
    d=$out/run_${n}_${s}_$v
    code=0
    "$bin" run --scenario "$sc" --out "$d" --quiet --force > "$d.log" 2>&1 || code=$?
    python3 - "$d" "$n" "$s" "$v" "$code" >> "$out/hard.csv" <<'PY'
import json,sys
d,n,s,v,code=sys.argv[1:]
try: j=json.load(open(d+"/summary.json"))
except Exception: print(f"{n},{s},{v},{code},,,,,,,,,,"); sys.exit()
g=lambda k: j.get(k,"")
print(f"{n},{s},{v},{code},{g('arrived')},{g('agents')},{g('vehicle_collisions')},{g('building_collisions')},{g('ground_collisions')},{g('min_separation_m')},{g('min_building_clearance_m')},{g('min_altitude_m')},{g('mission_time_s')},{g('safety_interventions')}")
PY
  done
  tail -n "${#versions[@]}" "$out/hard.csv"
done

#!/usr/bin/env bash
# Hard generated towns flown by a new and a baseline binary (the study of docs/REPLANNER.md §6).
#   scripts/hard_towns.sh NEW_BIN AGENTS SEEDS OUTDIR   (baseline binary: $BASE, default /tmp/swarm-base, a build of an
#   earlier commit; its scenario copies have the keys it does not know stripped; BASE=none flies the new binary only)
set -u
new=$1; n=$2; seeds=$3; out=$4
mkdir -p $out
echo "agents,seed,version,exit,arrived,agents_total,vehicle_collisions,building_collisions,ground_collisions,min_separation_m,min_building_clearance_m,min_altitude_m,mission_time_s,safety_interventions" > $out/hard.csv
for s in $(seq 1 $seeds); do
  f=$out/h${n}_$s.toml
  $new scenario generate --agents $n --seed $s --street-m 8 --alleys --towers --irregular --corner-entry --out $f > /dev/null || { echo "generate failed $s"; continue; }
  python3 - $f $out/h${n}_${s}_base.toml <<'PY'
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
  versions="new base"; [ "${BASE:-}" = none ] && versions=new
  for v in $versions; do
    if [ $v = new ]; then bin=$new; sc=$f; else bin=${BASE:-/tmp/swarm-base}; sc=$out/h${n}_${s}_base.toml; fi
    d=$out/run_${n}_${s}_$v
    $bin run --scenario $sc --out $d --quiet --force > $d.log 2>&1; code=$?
    python3 - $d $n $s $v $code >> $out/hard.csv <<'PY'
import json,sys
d,n,s,v,code=sys.argv[1:]
try: j=json.load(open(d+"/summary.json"))
except Exception: print(f"{n},{s},{v},{code},,,,,,,,,,"); sys.exit()
g=lambda k: j.get(k,"")
print(f"{n},{s},{v},{code},{g('arrived')},{g('agents')},{g('vehicle_collisions')},{g('building_collisions')},{g('ground_collisions')},{g('min_separation_m')},{g('min_building_clearance_m')},{g('min_altitude_m')},{g('mission_time_s')},{g('safety_interventions')}")
PY
  done
  tail -2 $out/hard.csv
done

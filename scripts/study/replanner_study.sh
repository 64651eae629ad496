#!/usr/bin/env bash
# The replanner's acceptance sets (docs/REPLANNER.md §7), each flown with the safety filter on
# and off: the default mission with 10 perturbed starts, 20 generated hard towns of 16 and the
# antipodal crossings of 16 and 32. One row per run in OUT/runs.csv; the table by
# scripts/study/replanner_table.py OUT/runs.csv.
# SCENARIO_OVERRIDE_SED, if given, is a sed expression applied to every scenario file before it
# is flown (an ablation, e.g. 's/^solver = .*/solver = "projected_gradient"/'). To fly another
# build ("before"), name it with SWARM. SETS (default "default hard_town antipodal") and FILTER
# (default "on off") fly a part of it. DEFAULT_SEEDS (default "1 … 10") and TOWN_SEEDS (default
# "1 … 20") fly other seeds of the default mission and other generated towns.
set -euo pipefail
usage="usage: [SWARM=target/release/swarm] [SETS=\"default hard_town antipodal\"] [FILTER=\"on off\"] [DEFAULT_SEEDS=\"1 2 …\"] [TOWN_SEEDS=\"1 2 …\"] scripts/study/replanner_study.sh OUT [SCENARIO_OVERRIDE_SED]"
case ${1:-} in -h | --help) echo "$usage"; exit 0 ;; esac
if [ $# -lt 1 ] || [ $# -gt 2 ]; then echo "$usage" >&2; exit 2; fi
here=$(cd "$(dirname "$0")/../.." && pwd)
swarm=${SWARM:-$here/target/release/swarm}
out=$1
override=${2:-}
sets=${SETS:-default hard_town antipodal}
filters=${FILTER:-on off}
default_seeds=${DEFAULT_SEEDS:-$(seq 1 10)}
town_seeds=${TOWN_SEEDS:-$(seq 1 20)}
for s in $sets; do
  case $s in default | hard_town | antipodal) ;; *) echo "SETS: unknown set '$s' (default, hard_town, antipodal)" >&2; exit 2 ;; esac
done
for f in $filters; do
  case $f in on | off) ;; *) echo "FILTER: '$f' is neither on nor off" >&2; exit 2 ;; esac
done
mkdir -p "$out"
csv=$out/runs.csv
echo "set,case,safety,exit,arrived,agents,vehicle_collisions,building_collisions,ground_collisions,min_separation_m,min_building_clearance_m,min_altitude_m,mission_time_s,safety_interventions,control_steps,converged,iteration_cap,time_budget,stalled,solve_p99_ms,safety_surfaces,safety_ground,safety_neighbours,solve_cpu_p99_ms,iterations_mean,iterations_p99" > "$csv"

# Writes the scenario $1 to $2 with the override applied.
prepare() {
  if [ -n "$override" ]; then sed -e "$override" "$1" > "$2"; else cp "$1" "$2"; fi
}

# Flies one run: set, case, scenario, then extra `swarm run` flags.
fly() {
  local set=$1 case=$2 scenario=$3
  shift 3
  for safety in $filters; do
    local dir=$out/$set-$case-$safety
    local code=0
    "$swarm" run --scenario "$scenario" --out "$dir" --quiet --force --no-mcap --safety "$safety" "$@" \
      > "$dir.log" 2>&1 || code=$?
    python3 - "$dir" "$set" "$case" "$safety" "$code" >> "$csv" <<'PY'
import json, sys
d, set_, case, safety, code = sys.argv[1:]
try:
    j = json.load(open(d + "/summary.json"))
except (OSError, ValueError):
    print(f"{set_},{case},{safety},{code}" + "," * 22)
    sys.exit()
g = lambda k: "" if j.get(k) is None else j.get(k)
s = j.get("mpc_solves", {})
p99 = (j.get("mpc_solve_ms") or {}).get("p99", "")
cpu_p99 = (j.get("mpc_solve_cpu_ms") or {}).get("p99", "")
it = j.get("mpc_iterations") or {}
c = j.get("safety_causes") or {}
print(",".join(str(x) for x in [set_, case, safety, code, g("arrived"), g("agents"),
    g("vehicle_collisions"), g("building_collisions"), g("ground_collisions"),
    g("min_separation_m"), g("min_building_clearance_m"), g("min_altitude_m"),
    g("mission_time_s"), g("safety_interventions"), g("control_steps"),
    s.get("converged", ""), s.get("iteration_cap", ""), s.get("time_budget", ""),
    s.get("stalled", ""), p99, c.get("surfaces", ""), c.get("ground", ""),
    c.get("neighbours", ""), cpu_p99, it.get("mean", ""), it.get("p99", "")]))
PY
    tail -1 "$csv"
  done
}

wanted() { case " $sets " in *" $1 "*) return 0 ;; *) return 1 ;; esac; }
if wanted default; then
  prepare "$here/config/scenarios/fort_benning.toml" "$out/default.toml"
  for seed in $default_seeds; do
    fly default "$seed" "$out/default.toml" --seed "$seed" --start-jitter-m 2 --speed-jitter-mps 1
  done
fi
if wanted hard_town; then
  for seed in $town_seeds; do
    "$swarm" scenario generate --agents 16 --seed "$seed" --street-m 8 --alleys --towers --irregular \
      --corner-entry --out "$out/town_$seed.gen.toml" > /dev/null
    prepare "$out/town_$seed.gen.toml" "$out/town_$seed.toml"
    fly hard_town "$seed" "$out/town_$seed.toml"
  done
fi
if wanted antipodal; then
  for n in 16 32; do
    prepare "$here/tests/scenarios/antipodal_$n.toml" "$out/antipodal_$n.toml"
    fly antipodal "$n" "$out/antipodal_$n.toml"
  done
fi

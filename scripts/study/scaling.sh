#!/usr/bin/env bash
# Scaling run: generated scenarios of 16, 32, 64, 128 and 256 agents (Fort Benning's vehicle
# density, `swarm scenario generate --agents N --seed 1`), each flown once in lockstep with
# `swarm run --quiet --force` (docs/PERFORMANCE.md, "Scaling"; results in docs/studies/scaling/).
#
# Writes OUT_DIR/scaling.csv (one row per swarm size) and OUT_DIR/scaling.svg (each figure
# relative to the smallest swarm), and keeps every run's directory in OUT_DIR/run_<N>/.
#
# Figures per swarm size:
#   wall_ms_per_sim_s_per_agent   summary.json wall_s / sim_s / agents, in ms
#   rx_per_agent_per_sim_s        summary.json messages.received / agents / sim_s
#   peak_rss_mb_per_agent_*       VmHWM (peak resident set, shared-memory pages it touched
#                                 included) of every agent process, read from
#                                 /proc/<pid>/status every 0.5 s while it runs; mean and max
#                                 over the agents (the last read before exit, so a lower bound
#                                 by at most 0.5 s of growth)
#   anon_mb_per_agent_mean        RssAnon (private heap and stack) at the same last read
# The plot needs the report example scaling_plot (built here with cargo if missing).
set -euo pipefail
usage="usage: [SWARM=target/release/swarm] scripts/study/scaling.sh [OUT_DIR=/tmp/urban-swarm-scaling] [AGENTS...]   (default: 16 32 64 128 256)"
case ${1:-} in -h | --help) echo "$usage"; exit 0 ;; esac
for n in "${@:2}"; do [[ $n =~ ^[1-9][0-9]*$ ]] || { echo "$usage" >&2; exit 2; }; done
repo=$(cd "$(dirname "$0")/../.." && pwd)
out=${1:-/tmp/urban-swarm-scaling}
shift || true
sizes=("$@")
[ ${#sizes[@]} -gt 0 ] || sizes=(16 32 64 128 256)
swarm=${SWARM:-$repo/target/release/swarm}
[ -x "$swarm" ] || { echo "error: $swarm missing: run 'cargo build --release' first, or set SWARM" >&2; exit 2; }
mkdir -p "$out"
csv="$out/scaling.csv"
echo "agents,exit,sim_s,wall_s,wall_ms_per_sim_s_per_agent,rx_per_agent_per_sim_s,peak_rss_mb_per_agent_mean,peak_rss_mb_per_agent_max,anon_mb_per_agent_mean,arrived,lost,vehicle_collisions,building_collisions,ground_collisions,min_separation_m,min_building_clearance_m,safety_interventions" >"$csv"

# Last VmHWM and RssAnon (kB) of every agent process under launcher $1, into files in $2.
sample_agents() {
    local launcher=$1 dir=$2 pid
    while kill -0 "$launcher" 2>/dev/null; do
        for pid in $(pgrep -P "$launcher" -f ' agent ' 2>/dev/null || true); do
            if awk '/^VmHWM:/ {h=$2} /^RssAnon:/ {a=$2} END {if (h) print h, a}' \
                "/proc/$pid/status" 2>/dev/null >"$dir/$pid.tmp"; then
                mv "$dir/$pid.tmp" "$dir/$pid" || true
            fi
        done
        sleep 0.5
    done
}

for n in "${sizes[@]}"; do
    scenario="$out/generated_$n.toml"
    run="$out/run_$n"
    "$swarm" scenario generate --agents "$n" --seed 1 --out "$scenario" >/dev/null
    mem="$out/mem_$n"
    rm -rf "$mem" && mkdir -p "$mem"
    echo "== $n agents: $(date -u +%H:%M:%S), load $(cut -d' ' -f1-3 /proc/loadavg)" >&2
    set +e
    "$swarm" run --scenario "$scenario" --quiet --force --out "$run" >"$out/run_$n.log" 2>&1 &
    launcher=$!
    sample_agents "$launcher" "$mem" &
    sampler=$!
    wait "$launcher"
    code=$?
    wait "$sampler"
    set -e
    if [ ! -f "$run/summary.json" ]; then
        echo "   no summary.json (exit $code); see $out/run_$n.log" >&2
        echo "$n,$code,,,,,,,,,,,,,,," >>"$csv"
        continue
    fi
    mem_stats=$(cat "$mem"/* 2>/dev/null | awk '{h+=$1; a+=$2; if ($1>m) m=$1; k++} END {if (k) printf "%.1f,%.1f,%.1f", h/k/1024, m/1024, a/k/1024; else printf ",,"}')
    python3 - "$run/summary.json" "$n" "$code" "$mem_stats" >>"$csv" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
n, code, mem = int(sys.argv[2]), sys.argv[3], sys.argv[4]
sim, wall = s["sim_s"], s["wall_s"]
rx = s["messages"]["received"]
print(f"{n},{code},{sim:.2f},{wall:.2f},{wall / sim / n * 1e3:.3f},{rx / n / sim:.2f},{mem},"
      f"{s['arrived']},{s['lost']},{s['vehicle_collisions']},{s['building_collisions']},"
      f"{s.get('ground_collisions', '')},{s['min_separation_m']},{s['min_building_clearance_m']},"
      f"{s.get('safety_interventions', '')}")
PY
    tail -n 1 "$csv" >&2
done

plot=$repo/target/release/examples/scaling_plot
if [ ! -x "$plot" ]; then
    (cd "$repo" && cargo build --release -p report --example scaling_plot >&2)
fi
"$plot" "$csv" "$out/scaling.svg"
column -s, -t <"$csv"

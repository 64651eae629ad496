#!/usr/bin/env bash
# Wall-mode loop jitter and deadline misses of the default mission: RUNS runs of
# `swarm run --clock wall`, one table row each (docs/PERFORMANCE.md).
# Usage: scripts/wall_deadlines.sh [RUNS] [OUT_DIR] [-- extra swarm run flags]
set -euo pipefail
runs=${1:-5}
out=${2:-/tmp/wall_deadlines}
shift $(( $# > 2 ? 2 : $# )); [[ ${1:-} == -- ]] && shift
swarm=${SWARM:-target/release/swarm}
mkdir -p "$out"
echo "| run | load before | mission | arrived | deadline misses (of all agents' steps) | lateness p99, median agent / worst | lateness max, median agent / worst | MPC solve p99 / max |"
echo "|---|---|---|---|---|---|---|---|"
for i in $(seq 1 "$runs"); do
  load=$(cut -d' ' -f1 /proc/loadavg)
  "$swarm" run --clock wall --quiet --force "$@" --out "$out/run-$i" >/dev/null 2>&1 || true
  python3 - "$out/run-$i" "$i" "$load" <<'PY'
import csv, json, statistics, sys
d, i, load = sys.argv[1:4]
s = json.load(open(f"{d}/summary.json"))
rows = list(csv.DictReader(open(f"{d}/agents.csv")))
tick_s = 0.02
steps = len(rows) * s["sim_s"] / tick_s
miss = s["deadline_misses"]
p99 = sorted(float(r["loop_late_p99_ms"]) for r in rows)
mx = sorted(float(r["loop_late_max_ms"]) for r in rows)
m = s["mpc_solve_ms"]
print(f"| {i} | {load} | {s['mission_time_s']:.1f} s | {s['arrived']}/{s['agents']} | {miss} ({100 * miss / steps:.3f} %) "
      f"| {statistics.median(p99):.2f} / {p99[-1]:.2f} ms | {statistics.median(mx):.1f} / {mx[-1]:.1f} ms "
      f"| {m['p99']:.2f} / {m['max']:.2f} ms |")
PY
done

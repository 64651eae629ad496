#!/usr/bin/env bash
# Wall-mode loop lateness and deadline misses of the default mission: RUNS runs of
# `swarm run --clock wall`, one Markdown table row each (docs/PERFORMANCE.md, "Wall mode").
# Run it from the repository root (the default mission's scenario path is relative); flags
# after -- go to every `swarm run` (e.g. -- --hosts a=tcp/127.0.0.1:17448,b=tcp/127.0.0.1:17449).
#
# Beside each run, steal_watch.py (this folder) reads the machine's steal time (CPU time the
# hypervisor gave to other guests while this one wanted it) every 100 ms into
# OUT_DIR/run-N/steal.csv: the last column says how much of the run the host took, in
# all and in its worst 100 ms, so a miss in a host stall can be told from one of ours.
set -euo pipefail
usage="usage: [SWARM=target/release/swarm] scripts/dev/wall_deadlines.sh [RUNS=5] [OUT_DIR=/tmp/wall_deadlines] [-- swarm run flags]"
case ${1:-} in -h | --help) echo "$usage"; exit 0 ;; esac
if [[ ${1:-5} != -- ]] && ! [[ ${1:-5} =~ ^[1-9][0-9]*$ ]]; then echo "$usage" >&2; exit 2; fi
runs=5; out=/tmp/wall_deadlines
if [[ ${1:-} != -- && $# -gt 0 ]]; then runs=$1; shift; fi
if [[ ${1:-} != -- && $# -gt 0 ]]; then out=$1; shift; fi
if [[ ${1:-} == -- ]]; then shift; elif [ $# -gt 0 ]; then echo "$usage" >&2; exit 2; fi
here=$(dirname "$0")
swarm=${SWARM:-$(cd "$here/../.." && pwd)/target/release/swarm}
mkdir -p "$out"
echo "| run | load before | mission | arrived | deadline misses (of all agents' steps) | lateness p99, median agent / worst | lateness max, median agent / worst | MPC solve p99 / max | host steal, all / worst 100 ms |"
echo "|---|---|---|---|---|---|---|---|---|"
for i in $(seq 1 "$runs"); do
  load=$(cut -d' ' -f1 /proc/loadavg)
  mkdir -p "$out/run-$i"
  python3 "$here/steal_watch.py" "$out/run-$i/steal.csv" &
  watcher=$!
  "$swarm" run --clock wall --quiet --force "$@" --out "$out/run-$i" >/dev/null 2>&1 || true
  kill "$watcher" 2>/dev/null || true; wait "$watcher" 2>/dev/null || true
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
steal = [float(r["steal_ms"]) for r in csv.DictReader(open(f"{d}/steal.csv"))]
print(f"| {i} | {load} | {s['mission_time_s']:.1f} s | {s['arrived']}/{s['agents']} | {miss} ({100 * miss / steps:.3f} %) "
      f"| {statistics.median(p99):.2f} / {p99[-1]:.2f} ms | {statistics.median(mx):.1f} / {mx[-1]:.1f} ms "
      f"| {m['p99']:.2f} / {m['max']:.2f} ms | {sum(steal):.0f} / {max(steal, default=0):.0f} ms |")
PY
done

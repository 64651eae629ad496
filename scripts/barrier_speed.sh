#!/usr/bin/env bash
# The default mission's speed in lockstep windows against the per-tick barrier, alternated in
# one sitting: median wall time, speed (sim / wall) and cores busy ((user + sys) / elapsed of
# the whole `swarm run`). Usage: scripts/barrier_speed.sh [RUNS] [OUT_DIR] [-- swarm run flags]
set -euo pipefail
runs=${1:-5}
out=${2:-/tmp/barrier_speed}
shift $(( $# > 2 ? 2 : $# )); [[ ${1:-} == -- ]] && shift
swarm=${SWARM:-target/release/swarm}
mkdir -p "$out"
: > "$out/runs.csv"
echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)"
for i in $(seq 1 "$runs"); do
  for b in window per-tick; do
    dir="$out/$b-$i"
    /usr/bin/time -f "%e %U %S" -o "$out/time.txt" \
      "$swarm" run --quiet --force --barrier "$b" "$@" --out "$dir" >/dev/null 2>&1
    python3 - "$dir/summary.json" "$out/time.txt" "$b" >> "$out/runs.csv" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
e, u, k = map(float, open(sys.argv[2]).read().split())
print(f"{sys.argv[3]},{s['sim_s']},{s['wall_s']},{(u + k) / e:.2f},{s['clock_windows']}")
PY
  done
done
python3 - "$out/runs.csv" <<'PY'
import csv, statistics, sys
rows = list(csv.reader(open(sys.argv[1])))
med = {}
for b in ("window", "per-tick"):
    r = [x for x in rows if x[0] == b]
    walls = sorted(float(x[2]) for x in r)
    wall = statistics.median(walls)
    sim = float(r[0][1])
    cores = statistics.median(float(x[3]) for x in r)
    med[b] = wall
    print(f"{b:9} wall {', '.join(f'{w:.2f}' for w in walls)} s; median {wall:.2f} s = "
          f"{sim / wall:.1f}x real time; cores busy {cores:.2f}; windows {r[0][4]} for {sim / 0.02:.0f} ticks")
print(f"windows / per-tick speed: {med['per-tick'] / med['window']:.2f}x")
PY
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"

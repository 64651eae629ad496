#!/usr/bin/env bash
# The default mission's speed in lockstep windows against the per-tick barrier, alternated in
# one sitting: median wall time, speed (sim / wall) and cores busy ((user + sys) / elapsed of
# the whole `swarm run`, from /usr/bin/time). Run it from the repository root (the default
# mission's scenario path is relative); flags after -- go to every `swarm run`.
set -euo pipefail
usage="usage: [SWARM=target/release/swarm] scripts/dev/barrier_speed.sh [RUNS=5] [OUT_DIR=/tmp/barrier_speed] [-- swarm run flags]"
case ${1:-} in -h | --help) echo "$usage"; exit 0 ;; esac
if [[ ${1:-5} != -- ]] && ! [[ ${1:-5} =~ ^[1-9][0-9]*$ ]]; then echo "$usage" >&2; exit 2; fi
runs=5; out=/tmp/barrier_speed
if [[ ${1:-} != -- && $# -gt 0 ]]; then runs=$1; shift; fi
if [[ ${1:-} != -- && $# -gt 0 ]]; then out=$1; shift; fi
if [[ ${1:-} == -- ]]; then shift; elif [ $# -gt 0 ]; then echo "$usage" >&2; exit 2; fi
repo=$(cd "$(dirname "$0")/../.." && pwd)
swarm=${SWARM:-$repo/target/release/swarm}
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

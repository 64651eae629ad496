#!/usr/bin/env bash
# Flies each case under the per-tick barrier and under lockstep windows, and checks that
# flight.csv is the same bytes, events.csv too but for wall-clock delays, and that summary.json
# agrees but for wall-clock figures. Cases: the default mission, the pop-up threats, two kills, a
# kill and a restart, a lossy radio, 100 ms broadcasts, Berlin; TOWN=SCENARIO adds one. Exit 0
# when every case agrees.
set -euo pipefail
usage="usage: [SWARM=target/release/swarm] [TOWN=SCENARIO] scripts/dev/barrier_check.sh [OUT_DIR=/tmp/barrier_check]"
case ${1:-} in -h | --help) echo "$usage"; exit 0 ;; esac
if [ $# -gt 1 ]; then echo "$usage" >&2; exit 2; fi
abs() { case $1 in /*) echo "$1" ;; *) echo "$PWD/$1" ;; esac; }
repo=$(cd "$(dirname "$0")/../.." && pwd)
swarm=${SWARM:-$repo/target/release/swarm}
[[ $swarm == */* ]] && swarm=$(abs "$swarm")
out=$(abs "${1:-/tmp/barrier_check}")
town=${TOWN:-}
[ -z "$town" ] || town=$(abs "$town")
cd "$repo"   # the cases' scenario paths are relative to the repository
mkdir -p "$out"
cases=(
  "default|"
  "popup|--scenario config/scenarios/fort_benning_popup.toml"
  "kill|--kill 3@20,7@25"
  "restart|--kill 3@10 --restart 3@15"
  "loss|--loss 0.3 --latency-ms 200"
  "broadcast100|--broadcast-ms 100"
  "berlin|--scenario config/scenarios/berlin_potsdamer_platz.toml"
)
if [[ -n "$town" ]]; then cases+=("town|--scenario $town"); fi
fail=0
for c in "${cases[@]}"; do
  name=${c%%|*}; args=${c#*|}
  for b in window per-tick; do
    # shellcheck disable=SC2086
    "$swarm" run --quiet --force --no-mcap --barrier "$b" $args --out "$out/$name-$b" >/dev/null 2>&1 || true
  done
  same=yes
  cmp -s "$out/$name-window/flight.csv" "$out/$name-per-tick/flight.csv" || same="no (flight.csv differs)"
  # Events may quote wall-clock delays ("joined after 35 ms (wall)"); those are masked.
  mask() { sed -E 's/[0-9.]+ ms \(wall\)/N ms (wall)/g' "$1"; }
  cmp -s <(mask "$out/$name-window/events.csv") <(mask "$out/$name-per-tick/events.csv") \
    || same="no (events.csv differs)"
  if ! python3 - "$out/$name-window/summary.json" "$out/$name-per-tick/summary.json" <<'PY'
import json, sys
wall = {"wall_s", "join_s", "mpc_solve_ms", "loop_late_ms", "clock_windows"}
a, b = (json.load(open(p)) for p in sys.argv[1:3])
strip = lambda d: {k: v for k, v in d.items() if k not in wall}
sys.exit(0 if strip(a) == strip(b) else 1)
PY
  then same="no (summary.json differs)"; fi
  wall_w=$(python3 -c "import json;print(json.load(open('$out/$name-window/summary.json'))['wall_s'])")
  wall_p=$(python3 -c "import json;print(json.load(open('$out/$name-per-tick/summary.json'))['wall_s'])")
  md5=$(md5sum < "$out/$name-window/flight.csv" | cut -c1-8)
  printf '%-13s flight %s  same: %-26s wall window %.2f s, per-tick %.2f s\n' "$name" "$md5" "$same" "$wall_w" "$wall_p"
  [[ $same == yes ]] || fail=1
done
exit $fail

#!/usr/bin/env bash
# A refactor keeps behaviour: flies the reference runs with a baseline and a new binary and
# compares what they wrote byte for byte (issues 15 and 37).
usage="usage: scripts/dev/same_flights.sh BASE_BIN NEW_BIN [OUT=/tmp/urban-swarm-same-flights]"
# Runs: the default mission, fort_benning_popup.toml, --kill 3@20,7@25, --loss 0.3 --latency-ms
# 200, --broadcast-ms 100, and --kill 3@10 --restart 3@20. Compares flight.csv,
# events.csv and agents.csv (less their wall times) and the three pictures. Exit 0 when all
# are identical; prints each flight's md5.
set -euo pipefail
if [ $# -lt 2 ] || [ "$1" = -h ] || [ "$1" = --help ]; then echo "$usage"; exit 2; fi
base=$1; new=$2; out=${3:-/tmp/urban-swarm-same-flights}
cd "$(git -C "$(dirname "$0")" rev-parse --show-toplevel)"
mkdir -p "$out"
status=0
# agents.csv without the columns that hold wall time.
agents() { python3 - "$1" <<'PY'
import csv, sys
rows = list(csv.reader(open(sys.argv[1])))
keep = [i for i, c in enumerate(rows[0]) if not c.startswith("loop_late")]
for r in rows: print(",".join(r[i] for i in keep))
PY
}
# events.csv with its wall-time figures ("detected 81 ms (wall)") blanked.
walls() { sed -E 's/[0-9]+ ms \(wall\)/_ ms (wall)/g' "$1"; }
run() { # name args...
  local name=$1; shift
  for v in base new; do
    local bin=$base; [ $v = new ] && bin=$new
    "$bin" run --quiet --force --out "$out/$name-$v" "$@" > "$out/$name-$v.log" 2>&1 || true
  done
  local a b f diff=""
  a=$(md5sum < "$out/$name-base/flight.csv" | cut -c1-32)
  b=$(md5sum < "$out/$name-new/flight.csv" | cut -c1-32)
  [ "$a" = "$b" ] || diff="$diff flight.csv"
  cmp -s <(walls "$out/$name-base/events.csv") <(walls "$out/$name-new/events.csv") || diff="$diff events.csv"
  for f in top_view.svg separation.svg snapshots.svg; do
    cmp -s "$out/$name-base/$f" "$out/$name-new/$f" || diff="$diff $f"
  done
  cmp -s <(agents "$out/$name-base/agents.csv") <(agents "$out/$name-new/agents.csv") || diff="$diff agents.csv"
  if [ -z "$diff" ]; then echo "$name: identical (flight.csv $a)"
  else echo "$name: DIFFERENT:$diff (flight.csv base $a, new $b)"; status=1; fi
}
run default
run popup --scenario config/scenarios/fort_benning_popup.toml
run kill --kill 3@20,7@25
run lossy --loss 0.3 --latency-ms 200
run broadcast100 --broadcast-ms 100
run restart --kill 3@10 --restart 3@20
exit $status

#!/usr/bin/env bash
# A refactor keeps behaviour: flies the four reference runs with a baseline and a new binary and
# compares their flight logs byte for byte (issue 15's acceptance).
#   scripts/same_flights.sh BASE_BIN NEW_BIN [OUT=/tmp/urban-swarm-same-flights]
# Runs: the default mission, fort_benning_popup.toml, --kill 3@20,7@25, --loss 0.3 --latency-ms 200.
# Exit 0 when all four flight.csv are identical; prints each pair's md5.
set -u
base=$1; new=$2; out=${3:-/tmp/urban-swarm-same-flights}
cd "$(dirname "$0")/.."
mkdir -p "$out"
status=0
run() { # name args...
  local name=$1; shift
  for v in base new; do
    local bin=$base; [ $v = new ] && bin=$new
    "$bin" run --quiet --force --out "$out/$name-$v" "$@" > "$out/$name-$v.log" 2>&1
  done
  local a b
  a=$(md5sum < "$out/$name-base/flight.csv" | cut -c1-32)
  b=$(md5sum < "$out/$name-new/flight.csv" | cut -c1-32)
  if [ "$a" = "$b" ]; then echo "$name: identical ($a)"; else echo "$name: DIFFERENT (base $a, new $b)"; status=1; fi
}
run default
run popup --scenario config/scenarios/fort_benning_popup.toml
run kill --kill 3@20,7@25
run lossy --loss 0.3 --latency-ms 200
exit $status

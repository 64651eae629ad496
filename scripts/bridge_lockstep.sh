#!/usr/bin/env bash
# Measures the lockstep barrier across two hosts (docs/SCALING.md): two iceoryx2 domains on
# this machine stand for two hosts, each with a `radio-bridge lockstep` stepper sending
# STATES radio states a window on one cell and waiting for the other's end of window. Bridged,
# the states and the ends (fences) cross `radio-bridge bridge` over Zenoh both ways; in-host,
# both steppers share one domain and wait for each other directly.
# Usage: scripts/bridge_lockstep.sh [OUT=/tmp/urban-swarm-lockstep] [WINDOWS=5000]
# Environment: REPS (3), STATES (16), POLL_US (100: sleep between empty polls; 0 only
# yields), RADIO_BRIDGE (binary). Every figure printed is the median over the REPS
# repetitions and the two hosts; results.tsv holds each one.
# Build first: cd prototypes/radio_bridge && CARGO_TARGET_DIR=../../target cargo build --release
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
out=${1:-/tmp/urban-swarm-lockstep}
windows=${2:-5000}
reps=${REPS:-3}
states=${STATES:-16}
poll_us=${POLL_US:-100}
bin=${RADIO_BRIDGE:-$here/target/release/radio-bridge}
cell=3,4
[[ -x $bin ]] || { echo "bridge_lockstep: no $bin; build prototypes/radio_bridge first" >&2; exit 1; }
mkdir -p "$out"
results=$out/results.tsv
printf 'path\trep\thost\twindows\tsent\tpeer_states\tlate\tmissing\techoes\twindow_p50_us\twindow_p99_us\twindow_max_us\twindows_per_s\n' >"$results"

# cleanup (on exit), start, wait_line, field
source "$here/scripts/bridge_lib.sh"

# record PATH REP HOST LOG: one row from a stepper's summary line.
record() {
  if ! grep -q '^lockstep: windows=' "$4"; then
    echo "bridge_lockstep: $1 rep $2 host $3 failed: $(grep -m1 error "$4" || echo 'no summary')" >&2
    return
  fi
  local row="$1\t$2\t$3" k
  for k in windows sent peer_states late missing echoes window_p50_us window_p99_us window_max_us windows_per_s; do
    row+="\t$(field "$4" "$k")"
  done
  printf "$row\n" >>"$results"
}

# in_host REP: both steppers in one domain, each waiting for the other's end directly.
in_host() {
  local d=$out/in-host-$1 dom=bl$$-h-$1
  mkdir -p "$d"; domains+=("$dom")
  start "$d/a.log" lockstep --domain "$dom" --cell "$cell" --sender 1 --windows "$windows" --states "$states" \
    --fence-out a --fence-in b --out "$d/a.csv" --poll-us "$poll_us"
  local a=$started
  start "$d/b.log" lockstep --domain "$dom" --cell "$cell" --sender 2 --windows "$windows" --states "$states" \
    --fence-out b --fence-in a --out "$d/b.csv" --poll-us "$poll_us"
  wait "$started" || true; wait "$a" || true
  record in-host "$1" a "$d/a.log"; record in-host "$1" b "$d/b.log"
}

# bridged REP PORT: a stepper and a bridge per domain, the bridges linked over Zenoh.
bridged() {
  local d=$out/bridged-$1 a=bl$$-a-$1 b=bl$$-b-$1 port=$2 ep br_a try
  local secs=$((windows / 200 + 20))
  mkdir -p "$d"; domains+=("$a" "$b")
  # A port another program holds makes the listening bridge fail at once: try the next one.
  for ((try = 0; try < 10; try++, port++)); do
    ep=tcp/127.0.0.1:$port
    start "$d/bridge_a.log" bridge --domain "$a" --cell "$cell" --zenoh-listen "$ep" --seconds "$secs" --poll-us "$poll_us"
    br_a=$started
    sleep 0.3
    kill -0 "$br_a" 2>/dev/null && break
    br_a=
  done
  [[ -n $br_a ]] || { echo "bridge_lockstep: bridge: $(cat "$d/bridge_a.log")" >&2; return; }
  start "$d/bridge_b.log" bridge --domain "$b" --cell "$cell" --zenoh-connect "$ep" --seconds "$secs" --poll-us "$poll_us"
  local br_b=$started
  wait_line "$d/bridge_a.log" "bridge: matched" "$br_a" && wait_line "$d/bridge_b.log" "bridge: matched" "$br_b" ||
    { echo "bridge_lockstep: bridges: $(cat "$d"/bridge_*.log)" >&2; return; }
  start "$d/a.log" lockstep --domain "$a" --cell "$cell" --sender 1 --windows "$windows" --states "$states" \
    --out "$d/a.csv" --poll-us "$poll_us"
  local st_a=$started
  start "$d/b.log" lockstep --domain "$b" --cell "$cell" --sender 2 --windows "$windows" --states "$states" \
    --out "$d/b.csv" --poll-us "$poll_us"
  wait "$started" || true; wait "$st_a" || true
  # SIGTERM ends a bridge's loop; it still prints its counts (fence mismatches, refusals).
  kill "$br_a" "$br_b" 2>/dev/null || true; wait "$br_a" "$br_b" 2>/dev/null || true
  grep -h '^bridge: states_out' "$d"/bridge_*.log | sed "s/^/bridge_lockstep: rep $1: /"
  record bridged "$1" a "$d/a.log"; record bridged "$1" b "$d/b.log"
  next_port=$((port + 1))
}

echo "bridge_lockstep: $reps repetitions of $windows windows of $states states, polls $poll_us µs; load: $(cut -d' ' -f1-3 /proc/loadavg)"
next_port=$((20000 + $$ % 20000))
for ((rep = 1; rep <= reps; rep++)); do
  in_host "$rep"
  bridged "$rep" "$next_port"
  echo "bridge_lockstep: rep $rep done; load: $(cut -d' ' -f1-3 /proc/loadavg)"
done
echo "bridge_lockstep: rows in $results"

python3 - "$results" <<'PY'
import csv, statistics, sys
rows = list(csv.DictReader(open(sys.argv[1]), delimiter="\t"))
cols = ["windows", "peer_states", "late", "missing", "echoes", "window_p50_us", "window_p99_us", "window_max_us", "windows_per_s"]
sums = ("late", "missing", "echoes")
print(f"{'path':<8} {'n':>2} " + " ".join(f"{c:>13}" for c in cols))
for path in ("in-host", "bridged"):
    g = [r for r in rows if r["path"] == path]
    if not g:
        continue
    # Counts of faults are summed over every run; the rest is the median.
    val = {c: (sum if c in sums else statistics.median)(float(r[c]) for r in g) for c in cols}
    print(f"{path:<8} {len(g):>2} " + " ".join(f"{val[c]:>13.{1 if c.endswith('_us') or c.endswith('_s') else 0}f}" for c in cols))
PY

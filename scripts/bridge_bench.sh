#!/usr/bin/env bash
# Measures one radio cell bridged between two iceoryx2 domains over Zenoh (docs/SCALING.md)
# against the same cell inside one domain, with prototypes/radio_bridge's `radio-bridge`.
# Usage: scripts/bridge_bench.sh [OUT=/tmp/urban-swarm-bridge] [SECONDS=10]
# Environment: RATES ("25 1000 5000 10000 0": Hz, 0 = flat out), REPS (3), POLL_US (100: the
# subscriber's and bridge-out's sleep between empty polls; 0 only yields), RADIO_BRIDGE (binary).
# Every figure printed is the median over the REPS repetitions; results.tsv holds each one.
# Build first: cd prototypes/radio_bridge && CARGO_TARGET_DIR=../../target cargo build --release
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
out=${1:-/tmp/urban-swarm-bridge}
secs=${2:-10}
rates=${RATES:-25 1000 5000 10000 0}
reps=${REPS:-3}
poll_us=${POLL_US:-100}
bin=${RADIO_BRIDGE:-$here/target/release/radio-bridge}
cell=3,4
# Subscribers and bridges start first and outlive the publisher by this much (s).
tail_s=5
[[ -x $bin ]] || { echo "bridge_bench: no $bin; build prototypes/radio_bridge first" >&2; exit 1; }
mkdir -p "$out"
results=$out/results.tsv
printf 'path\trate_hz\trep\tsent\treceived\tlost\tp50_us\tp99_us\tmax_us\tmsgs_per_s\tlink_msgs_per_s\n' >"$results"

# cleanup (on exit), start, wait_line, field
source "$here/scripts/bridge_lib.sh"

# record PATH RATE REP DIR: one row of results from DIR's publish and subscribe logs.
record() {
  local d=$4
  if ! grep -q '^subscribe: received=' "$d/sub.log" || ! grep -q '^publish: sent=' "$d/pub.log"; then
    echo "bridge_bench: $1 $2 Hz rep $3 failed: $(cat "$d"/*.log | grep -m1 error || echo 'no summary')" >&2
    return
  fi
  local sent received link=
  sent=$(field "$d/pub.log" sent); received=$(field "$d/sub.log" received)
  # What Zenoh itself carried: bridge-in's samples over their span.
  if [[ -f $d/in.log ]] && grep -q '^bridge-in: received=' "$d/in.log"; then
    link=$(awk -v n="$(field "$d/in.log" received)" -v s="$(field "$d/in.log" span_s)" \
      'BEGIN { printf "%.1f", (s > 0) ? (n - 1) / s : 0 }')
  fi
  printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\n' "$1" "$2" "$3" "$sent" "$received" \
    "$((sent - received))" "$(field "$d/sub.log" p50_us)" "$(field "$d/sub.log" p99_us)" \
    "$(field "$d/sub.log" max_us)" "$(field "$d/sub.log" msgs_per_s)" "${link:--}" >>"$results"
}

# in_host RATE REP: publisher and subscriber in one domain.
in_host() {
  local d=$out/in-host-$1-$2 dom=bb$$-h-$1-$2
  mkdir -p "$d"; domains+=("$dom")
  start "$d/sub.log" subscribe --domain "$dom" --cell "$cell" --seconds $((secs + tail_s)) --out "$d/latency.csv" --poll-us "$poll_us"
  local sub=$started
  wait_line "$d/sub.log" "subscribe: ready" "$sub" || { echo "bridge_bench: subscriber: $(cat "$d/sub.log")" >&2; return; }
  start "$d/pub.log" publish --domain "$dom" --cell "$cell" --rate "$1" --seconds "$secs"
  wait "$started" || true; wait "$sub" || true
  record in-host "$1" "$2" "$d"
}

# bridged RATE REP PORT: publisher in A, bridge-out A → Zenoh → bridge-in B, subscriber in B.
bridged() {
  local d=$out/bridged-$1-$2 a=bb$$-a-$1-$2 b=bb$$-b-$1-$2 port=$3 ep out_pid try
  mkdir -p "$d"; domains+=("$a" "$b")
  start "$d/sub.log" subscribe --domain "$b" --cell "$cell" --seconds $((secs + tail_s)) --out "$d/latency.csv" --poll-us "$poll_us"
  local sub=$started
  wait_line "$d/sub.log" "subscribe: ready" "$sub" || { echo "bridge_bench: subscriber: $(cat "$d/sub.log")" >&2; return; }
  # A port another program holds makes bridge-out fail at once: try the next one.
  for ((try = 0; try < 10; try++, port++)); do
    ep=tcp/127.0.0.1:$port
    start "$d/out.log" bridge-out --domain "$a" --cell "$cell" --zenoh-listen "$ep" --seconds $((secs + tail_s - 1)) --poll-us "$poll_us"
    out_pid=$started
    wait_line "$d/out.log" "bridge-out: listening" "$out_pid" && break
    out_pid=
  done
  [[ -n $out_pid ]] || { echo "bridge_bench: bridge-out: $(cat "$d/out.log")" >&2; return; }
  start "$d/in.log" bridge-in --domain "$b" --cell "$cell" --zenoh-connect "$ep" --seconds $((secs + tail_s - 1))
  local in_pid=$started
  # Connected, and bridge-in's Zenoh subscriber known to bridge-out's publisher: the path is up.
  wait_line "$d/out.log" "bridge-out: matched" "$out_pid" || { echo "bridge_bench: bridge: $(cat "$d/out.log" "$d/in.log")" >&2; return; }
  start "$d/pub.log" publish --domain "$a" --cell "$cell" --rate "$1" --seconds "$secs"
  wait "$started" || true; wait "$sub" || true; wait "$out_pid" || true; wait "$in_pid" || true
  record bridged "$1" "$2" "$d"
  next_port=$((port + 1))
}

echo "bridge_bench: $reps repetitions of $secs s at ${rates// /, } Hz (0: flat out), polls $poll_us µs; load: $(cut -d' ' -f1-3 /proc/loadavg)"
next_port=$((20000 + $$ % 20000))
for rate in $rates; do
  for ((rep = 1; rep <= reps; rep++)); do
    in_host "$rate" "$rep"
    bridged "$rate" "$rep" "$next_port"
    echo "bridge_bench: $rate Hz rep $rep done; load: $(cut -d' ' -f1-3 /proc/loadavg)"
  done
done
echo "bridge_bench: load at the end: $(cut -d' ' -f1-3 /proc/loadavg); rows in $results"

python3 - "$results" <<'PY'
import csv, statistics, sys
rows = list(csv.DictReader(open(sys.argv[1]), delimiter="\t"))
groups = {}
for r in rows:
    groups.setdefault((r["path"], int(r["rate_hz"])), []).append(r)
cols = ["sent", "received", "lost", "p50_us", "p99_us", "max_us", "msgs_per_s", "link_msgs_per_s"]
print(f"{'path':<8} {'rate':>8} {'n':>2} " + " ".join(f"{c:>10}" for c in cols))
counts = ("sent", "received", "lost", "msgs_per_s", "link_msgs_per_s")
order = lambda k: (k[1] == 0, k[1], k[0] != "in-host")
for key in sorted(groups, key=order):
    g = groups[key]
    med = {c: statistics.median(float(r[c]) for r in g) if g[0][c] != "-" else None for c in cols}
    rate = "flat-out" if key[1] == 0 else f"{key[1]} Hz"
    fmt = lambda c: f"{'-':>10}" if med[c] is None else f"{med[c]:>10.{0 if c in counts else 1}f}"
    cells = [fmt(c) for c in cols]
    print(f"{key[0]:<8} {rate:>8} {len(g):>2} " + " ".join(cells))
PY

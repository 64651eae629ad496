#!/usr/bin/env bash
# The world process's own cost over a stretch of flight: its CPU time (utime + stime of
# /proc/<world>/stat), how far the flight got, and its openat calls (perf stat), over SPAN_S of
# wall time starting WAIT_S after `swarm run --no-mcap` of SCENARIO starts; then the run is
# interrupted. One line (docs/PERFORMANCE.md, "The world's cost"). Needs perf.
set -euo pipefail
usage="usage: [SWARM=target/release/swarm] scripts/dev/world_cpu.sh SCENARIO WAIT_S [SPAN_S=20]"
case ${1:-} in -h | --help) echo "$usage"; exit 0 ;; esac
if [ $# -lt 2 ] || [ $# -gt 3 ]; then echo "$usage" >&2; exit 2; fi
repo=$(cd "$(dirname "$0")/../.." && pwd)
scenario=$1 wait_s=$2 span_s=${3:-20}
swarm=${SWARM:-$repo/target/release/swarm}
out=$(mktemp -d /tmp/world_cpu.XXXXXX)
"$swarm" run --scenario "$scenario" --quiet --force --no-mcap --out "$out/run" >/dev/null 2>&1 &
launcher=$!
trap 'kill -INT "$launcher" 2>/dev/null || true; wait "$launcher" 2>/dev/null || true; rm -rf "$out"' EXIT
sleep "$wait_s"
world=$(pgrep -P "$launcher" -f ' world --scenario ') || { echo "error: no world process under $launcher after ${wait_s} s" >&2; exit 1; }
flight_s() { tail -c 400 "$out/run/flight.csv" | tail -1 | cut -d, -f1; }
cpu_ticks() { awk '{print $14 + $15}' "/proc/$world/stat"; }
t0=$(flight_s) c0=$(cpu_ticks)
perf stat -e syscalls:sys_enter_openat -p "$world" -x, -o "$out/perf.txt" -- sleep "$span_s"
t1=$(flight_s) c1=$(cpu_ticks)
python3 - "$t0" "$t1" "$c0" "$c1" "$(getconf CLK_TCK)" "$(grep openat "$out/perf.txt" | cut -d, -f1)" <<'PY'
import sys
t0, t1, c0, c1, hz = (float(x) for x in sys.argv[1:6])
cpu_s = (c1 - c0) / hz
print(f"world CPU {cpu_s:.2f} s; flight {t0:.1f} -> {t1:.1f} s; {cpu_s / max(t1 - t0, 1e-9):.2f} s CPU per simulated s; openat {sys.argv[6]}")
PY

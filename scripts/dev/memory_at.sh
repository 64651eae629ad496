#!/usr/bin/env bash
# Every agent's memory part way through a run (docs/PERFORMANCE.md, "Memory per agent"). Starts
# `swarm run` on SCENARIO paced at real time, reads each agent's VmHWM and RssAnon from
# /proc/<pid>/status after SECONDS of wall time, prints their medians and the first agent's
# count of iceoryx2 connection maps, then stops the run.
set -euo pipefail
usage="usage: [SWARM=target/release/swarm] scripts/dev/memory_at.sh SCENARIO [SECONDS=30]"
case ${1:-} in -h | --help) echo "$usage"; exit 0 ;; esac
if [ $# -lt 1 ] || [ $# -gt 2 ]; then echo "$usage" >&2; exit 2; fi
repo=$(cd "$(dirname "$0")/../.." && pwd)
scenario=$1; wait_s=${2:-30}; swarm=${SWARM:-$repo/target/release/swarm}
out=$(mktemp -d)
"$swarm" run --scenario "$scenario" --speed 1 --quiet --force --no-mcap --out "$out/run" > "$out/log" 2>&1 &
launcher=$!
sleep "$wait_s"
pids=$(pgrep -P "$launcher" -f ' agent ' || true)
if [ -z "$pids" ]; then echo "error: no agent of run $launcher is alive after $wait_s s" >&2; kill -INT "$launcher" || true; exit 1; fi
# shellcheck disable=SC2086  # one argument per PID
python3 - $pids <<'PY'
import statistics, sys
hwm, anon = [], []
for pid in sys.argv[1:]:
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("VmHWM:"):
            hwm.append(int(line.split()[1]) / 1024)
        elif line.startswith("RssAnon:"):
            anon.append(int(line.split()[1]) / 1024)
print(f"agents {len(hwm)}: VmHWM median {statistics.median(hwm):.1f} MB (max {max(hwm):.1f}), "
      f"RssAnon median {statistics.median(anon):.1f} MB")
PY
first=${pids%%[[:space:]]*}
echo "first agent's iceoryx2 connection maps: $(grep -c '\.connection' "/proc/$first/maps" || true)"
kill -INT "$launcher" || true; wait "$launcher" 2>/dev/null || true
rm -rf "$out"

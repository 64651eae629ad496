#!/usr/bin/env bash
# Where an agent's memory goes (docs/PERFORMANCE.md, "Memory per agent"). Starts `swarm run` on
# SCENARIO (paced at SPEED simulated seconds per wall second, so that a small swarm still flies
# when it is read; SPEED=max: not paced), reads the first agent's /proc/<pid>/smaps after
# SECONDS of wall time (with EVERY=K: every K-th agent's, averaged), prints its heap, unnamed
# private maps, iceoryx2 shared segments by kind and the rest by file (maps, resident, mapped),
# then stops the run.
set -euo pipefail
usage="usage: [SWARM=target/release/swarm] [SPEED=1] [EVERY=K] scripts/dev/agent_memory.sh SCENARIO [SECONDS=30]"
case ${1:-} in -h | --help) echo "$usage"; exit 0 ;; esac
if [ $# -lt 1 ] || [ $# -gt 2 ]; then echo "$usage" >&2; exit 2; fi
repo=$(cd "$(dirname "$0")/../.." && pwd)
scenario=$1; wait_s=${2:-30}; swarm=${SWARM:-$repo/target/release/swarm}
pace=(--speed "${SPEED:-1}")
[ "${SPEED:-1}" = max ] && pace=()
out=$(mktemp -d)
"$swarm" run --scenario "$scenario" "${pace[@]}" --quiet --force --no-mcap --out "$out/run" > "$out/log" 2>&1 &
launcher=$!
sleep "$wait_s"
if [ -n "${EVERY:-}" ]; then
    agents=$(pgrep -P "$launcher" -f ' agent ' | awk -v k="$EVERY" 'NR % k == 1' || true)
else
    agents=$(pgrep -P "$launcher" -f ' agent ' | head -1 || true)
fi
if [ -z "$agents" ]; then echo "error: no agent of run $launcher is alive after $wait_s s" >&2; kill -INT "$launcher" || true; exit 1; fi
# shellcheck disable=SC2086
python3 - $agents <<'PY'
import collections, re, sys
pids = sys.argv[1:]
kinds = collections.defaultdict(lambda: [0, 0, 0])  # maps, resident kB, mapped kB
for pid in pids:
    current = None
    for line in open(f"/proc/{pid}/smaps"):
        m = re.match(r"^([0-9a-f]+)-([0-9a-f]+) \S+ \S+ \S+ \S+\s*(.*)$", line)
        if m:
            start, end, name = m.groups()
            if "/dev/shm" in name:
                current = "iceoryx2 ." + name.rsplit(".", 1)[-1]
            elif name in ("[heap]", ""):
                current = "heap" if name else "unnamed private"
            else:
                current = name.rsplit("/", 1)[-1]
            kinds[current][0] += 1
            kinds[current][2] += (int(end, 16) - int(start, 16)) // 1024
        elif line.startswith("Rss:") and current:
            kinds[current][1] += int(line.split()[1])
n = len(pids)
print(f"agent pid {pids[0]}" if n == 1 else f"{n} agents (pids {pids[0]} …), per agent")
for k, (maps, rss, mapped) in sorted(kinds.items(), key=lambda kv: -kv[1][1]):
    print(f"  {k:28s} {maps / n:7.1f} maps  {rss / 1024 / n:8.2f} MB resident  {mapped / 1024 / n:9.1f} MB mapped")
PY
kill -INT "$launcher"; wait "$launcher" 2>/dev/null || true; rm -rf "$out"

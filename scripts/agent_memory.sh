#!/usr/bin/env bash
# Where an agent's memory goes (docs/PERFORMANCE.md, "Memory per agent"):
#   [SWARM=target/release/swarm] [SPEED=1] scripts/agent_memory.sh SCENARIO [SECONDS=30]
# Starts `swarm run` on SCENARIO (paced at SPEED simulated seconds per wall second, so that a
# small swarm still flies when it is read), reads the first agent's /proc/<pid>/smaps after SECONDS of wall
# time, prints its heap, unnamed private maps and iceoryx2 shared segments by kind (maps,
# resident, mapped), then stops the run.
set -u
scenario=$1; wait_s=${2:-30}; swarm=${SWARM:-target/release/swarm}
cd "$(dirname "$0")/.."
out=$(mktemp -d)
"$swarm" run --scenario "$scenario" --speed "${SPEED:-1}" --quiet --force --no-mcap --out "$out/run" > "$out/log" 2>&1 &
launcher=$!
sleep "$wait_s"
agent=$(pgrep -P "$launcher" -f ' agent ' | head -1)
if [ -z "$agent" ]; then echo "error: no agent of run $launcher is alive after $wait_s s" >&2; kill -INT "$launcher"; exit 1; fi
python3 - "$agent" <<'PY'
import collections, re, sys
pid = sys.argv[1]
kinds = collections.defaultdict(lambda: [0, 0, 0])  # maps, resident kB, mapped kB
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
            current = None
        if current:
            kinds[current][0] += 1
            kinds[current][2] += (int(end, 16) - int(start, 16)) // 1024
    elif line.startswith("Rss:") and current:
        kinds[current][1] += int(line.split()[1])
print(f"agent pid {pid}")
for k, (maps, rss, mapped) in sorted(kinds.items()):
    print(f"  {k:28s} {maps:5d} maps  {rss / 1024:8.1f} MB resident  {mapped / 1024:9.1f} MB mapped")
PY
kill -INT "$launcher"; wait "$launcher" 2>/dev/null; rm -rf "$out"

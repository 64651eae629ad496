#!/usr/bin/env bash
# Watches the machine while a large run flies (docs/PERFORMANCE.md, "Scaling"). Every
# INTERVAL_S appends one line to LOG: the time, MemAvailable, AnonPages, Shmem and PageTables
# from /proc/meminfo (MB), and the open files of the run's world process. When the available
# memory falls under MIN_AVAILABLE_MB it interrupts every `swarm run` (of any binary named
# swarm*, as SWARM= copies are; SIGINT, so the launcher ends every process and keeps the logs)
# and notes it, so a swarm too big for the machine stops before the kernel's OOM killer picks
# processes. Start it in the background (&) and stop it with kill.
set -euo pipefail
usage="usage: scripts/dev/mem_watch.sh LOG [INTERVAL_S=5] [MIN_AVAILABLE_MB=1500] &"
case ${1:-} in -h | --help) echo "$usage"; exit 0 ;; esac
if [ $# -lt 1 ] || [ $# -gt 3 ]; then echo "$usage" >&2; exit 2; fi
log=$1
every=${2:-5}; min_mb=${3:-1500}
while sleep "$every"; do
    mem=$(awk '/^(MemAvailable|AnonPages|Shmem|PageTables):/ {sub(":", "", $1); printf "%s_mb=%d ", $1, $2 / 1024}' /proc/meminfo)
    world=$(pgrep -f 'swarm[^ /]* world' | head -1 || true)
    files=0
    if [ -n "$world" ]; then
        files=$(find "/proc/$world/fd" -mindepth 1 -maxdepth 1 2>/dev/null | wc -l) || files=0
    fi
    echo "$(date -u +%H:%M:%S) ${mem}world_open_files=$files" >> "$log"
    avail=$(awk '/^MemAvailable:/ {print int($2 / 1024)}' /proc/meminfo)
    if [ "$avail" -lt "$min_mb" ]; then
        echo "$(date -u +%H:%M:%S) available ${avail} MB < ${min_mb} MB: interrupting swarm run" >> "$log"
        pkill -INT -f 'swarm[^ /]* run' || true
    fi
done

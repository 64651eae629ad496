#!/usr/bin/env bash
# Removes the shared-memory files and iceoryx2 root directories of urban-swarm runs whose
# processes are gone (killed from outside, or a crashed launcher). A live run is left alone:
# its launcher's PID is part of its run id (r<PID>-...), and a run whose launcher still exists
# is skipped.
# `swarm clean` does the same; this script needs no build, for when there is no working binary.
set -euo pipefail
usage="usage: scripts/dev/clean-shm.sh   (no arguments)"
case ${1:-} in -h | --help) echo "$usage"; exit 0 ;; esac
if [ $# -gt 0 ]; then echo "$usage" >&2; exit 2; fi
root="${TMPDIR:-/tmp}/urban-swarm"
removed=0
shopt -s nullglob
for f in /dev/shm/us_r*_*; do
  run=$(basename "$f" | sed -E 's/^us_(r[0-9]+-[0-9]+)_.*/\1/')
  pid=$(echo "$run" | sed -E 's/^r([0-9]+)-.*/\1/')
  if [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null; then
    continue
  fi
  rm -f -- "$f"
  removed=$((removed + 1))
  if [ -d "$root/$run" ]; then rm -rf -- "${root:?}/$run"; fi
done
echo "removed $removed shared-memory files of finished runs"

#!/usr/bin/env bash
# One run across N `swarm host` daemons on this machine (loopback, each its own iceoryx2
# domain), as docs/SCALING.md describes for real machines; the daemons end with the script.
# Their logs go to /tmp/urban-swarm-host-h<i>.log. Run it from the repository root when the
# run flies the default mission (its scenario path is relative), e.g.
#   scripts/study/hosts_run.sh 2 --out /tmp/two --force
set -euo pipefail
usage="usage: [SWARM=target/release/swarm] [PORT=17500] scripts/study/hosts_run.sh N [swarm run flags...]   (N hosts on loopback)"
case ${1:-} in -h | --help) echo "$usage"; exit 0 ;; esac
if [ $# -lt 1 ] || ! [[ $1 =~ ^[1-9][0-9]*$ ]]; then
  echo "$usage" >&2
  exit 2
fi
n=$1
shift
repo=$(cd "$(dirname "$0")/../.." && pwd)
swarm=${SWARM:-$repo/target/release/swarm}
port=${PORT:-17500}
pids=()
hosts=()
trap 'kill "${pids[@]}" 2>/dev/null || true; wait 2>/dev/null || true' EXIT
for i in $(seq 1 "$n"); do
  name="h$i"
  endpoint="tcp/127.0.0.1:$((port + i))"
  "$swarm" host --name "$name" --listen "$endpoint" > "/tmp/urban-swarm-host-$name.log" 2>&1 &
  pids+=($!)
  hosts+=("$name=$endpoint")
done
sleep 0.5
"$swarm" run --hosts "$(IFS=,; echo "${hosts[*]}")" "$@"

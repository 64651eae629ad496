#!/usr/bin/env bash
# One run across N `swarm host` daemons on this machine (loopback, each its own iceoryx2
# domain), as docs/SCALING.md describes for real machines; the daemons end with the script.
# usage: [SWARM=target/release/swarm] [PORT=17500] scripts/hosts_run.sh N [swarm run flags...]
#   e.g. scripts/hosts_run.sh 2 --out /tmp/two --force
set -euo pipefail
if [ $# -lt 1 ] || ! [[ $1 =~ ^[1-9][0-9]*$ ]]; then
  echo "usage: $0 N [swarm run flags...]   (N hosts on loopback)" >&2
  exit 2
fi
n=$1
shift
swarm=${SWARM:-target/release/swarm}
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

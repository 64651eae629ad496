# Shared by scripts/bridge_bench.sh and scripts/bridge_lockstep.sh (sourced, not run): the
# processes of `radio-bridge` they start, and the domains they made. The sourcing script sets
# $bin (the radio-bridge binary) and adds every domain it makes to the array `domains`.

domains=()
# Kills the children of the script still running (never a reaped, reusable pid), then
# removes the files of the domains it made.
cleanup() {
  local pid d
  for pid in $(jobs -pr); do kill "$pid" 2>/dev/null || true; done
  wait 2>/dev/null || true
  for d in "${domains[@]}"; do "$bin" clean --domain "$d" >/dev/null || true; done
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# start LOG ARGS...: runs radio-bridge ARGS in the background, its output in LOG; sets $started.
start() {
  local log=$1; shift
  "$bin" "$@" >"$log" 2>&1 &
  started=$!
}

# wait_line LOG PATTERN PID: until PATTERN is in LOG (0), PID has died (1) or 20 s passed (2).
wait_line() {
  local i
  for ((i = 0; i < 400; i++)); do
    grep -q -- "$2" "$1" 2>/dev/null && return 0
    kill -0 "$3" 2>/dev/null || { grep -q -- "$2" "$1" 2>/dev/null && return 0; return 1; }
    sleep 0.05
  done
  return 2
}

# field LOG KEY: the value of KEY=value in LOG's summary line.
field() { grep -o -- "$2=[^ ]*" "$1" | tail -1 | cut -d= -f2; }

# Sourced by the stand-in test scripts. wait_ready FILE PID [TIMEOUT_S]: waits until the stand-in created its
# --ready-file (boot complete, frames flowing) — Python start-up on a loaded CI machine takes seconds, so a
# fixed sleep is a flake. Fails when the process exits first or after TIMEOUT_S (default 60).
wait_ready() {
  local file=$1 pid=$2 limit=${3:-60} waited=0
  while [ ! -e "$file" ]; do
    kill -0 "$pid" 2>/dev/null || return 1
    sleep 0.05; waited=$((waited + 1))
    [ "$waited" -ge $((limit * 20)) ] && return 1
  done
  sleep 0.1  # a few sample periods of traffic before the caller looks at the bus
  return 0
}

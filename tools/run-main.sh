#!/usr/bin/env bash
# The README's main job: the paper suite (scenarios/paper.yaml — PID, robust output γ=100 C1=0.2 C2=10,
# observer-based, robust full state; 5 sin(2π·3t) deg on the motor angle, 2 s each) end to end on real
# processes: `finhil bench run` starts finhil-plant and finhil-controller, talks to them over DDS (loopback
# profile), records the udp CAN bus (127.0.0.1 multicast), runs in lockstep, and writes
#   out/paper/<scenario>/<run_id>/   records (timeseries.csv, can.log, plan.json, design.json, status.json, logs/)
#   out/junit.xml out/report.json out/report.html out/summary.md
# Extra arguments go to `finhil bench run` (e.g. -j 2, --out DIR, scenarios/robustness.yaml).
# Exit: 0 every run met its expect, 1 some run did not, 2 bad input / infrastructure error (docs/bench.md).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
bin="${FINHIL_BIN:-$here/build/bin/finhil}"
for b in "$bin" "$(dirname "$bin")/finhil-plant" "$(dirname "$bin")/finhil-controller"; do
  if [ ! -x "$b" ]; then
    echo "run-main: $b not found — build first (cmake --preset default && cmake --build --preset default)" >&2
    exit 2
  fi
done
exec "$bin" bench run scenarios/paper.yaml scenarios/certificate.yaml --out out "$@"

#!/usr/bin/env bash
# run.mcap end to end (docs/records.md §run.mcap): a 2 s lockstep bench run with real finhil-plant /
# finhil-controller processes, then the independent reader (check.mjs: @mcap/core + Foxglove's OMG IDL/CDR decoder)
# reads every message back; check.py compares the counts with can.log, timeseries.csv and status.json. A second
# run with --no-mcap must leave no run.mcap.
#   mcap_e2e.sh FINHIL WORKDIR        exit 0 pass, 1 fail, 77 skip (node / @mcap/core / node executables missing)
set -uo pipefail
finhil="$1"; work="$2"
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
bindir="$(dirname "$finhil")"
fail() { echo "FAIL: $*"; exit 1; }
command -v node >/dev/null || { echo "SKIP: node not installed (tools/setup.sh installs nodejs)"; exit 77; }
[ -f "$here/node_modules/@mcap/core/package.json" ] ||
  { echo "SKIP: $here/node_modules/@mcap/core missing (tools/setup.sh runs npm ci there)"; exit 77; }
[ -x "$bindir/finhil-plant" ] && [ -x "$bindir/finhil-controller" ] ||
  { echo "SKIP: $bindir/finhil-plant or finhil-controller not built"; exit 77; }
rm -rf "$work"; mkdir -p "$work"
# Own DDS domain and CAN port (other e2e tests use 150-195, 210-227).
bench() { "$finhil" bench run "$here/suite.yaml" --domain 201 --can-port 45720 --bin-dir "$bindir" --progress plain "$@"; }

bench --out "$work/with" > "$work/with.log" 2>&1; rc=$?
[ $rc -eq 0 ] || { cat "$work/with.log"; fail "bench run exit $rc"; }
run_dir=$(dirname "$(find "$work/with" -name run.json | head -1)")
[ -s "$run_dir/run.mcap" ] || fail "no run.mcap in $run_dir"
node "$here/check.mjs" "$run_dir/run.mcap" > "$work/check.json" || fail "independent reader failed on $run_dir/run.mcap"
/usr/bin/python3 "$here/check.py" "$run_dir" "$work/check.json" || exit 1

bench --out "$work/without" --no-mcap > "$work/without.log" 2>&1; rc=$?
[ $rc -eq 0 ] || { cat "$work/without.log"; fail "--no-mcap run exit $rc"; }
run_dir2=$(dirname "$(find "$work/without" -name run.json | head -1)")
[ ! -e "$run_dir2/run.mcap" ] || fail "--no-mcap wrote $run_dir2/run.mcap"
grep -q '"mcap"' "$run_dir2/run.json" && fail "--no-mcap: run.json has an mcap entry"
echo "PASS: run.mcap read back by @mcap/core; --no-mcap writes none"

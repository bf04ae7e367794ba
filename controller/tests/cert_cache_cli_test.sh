#!/bin/sh
# The certificate cache across processes: `finhil design` twice with one FINHIL_CACHE_DIR (miss, then hit with
# the same design), a corrupted entry (detected, recomputed), a changed parameter (miss), --no-cache and
# FINHIL_NO_CACHE=1 (off). Usage: cert_cache_cli_test.sh FINHIL DIR
set -eu
finhil=$1
dir=$2
rm -rf "$dir"
mkdir -p "$dir"
export FINHIL_CACHE_DIR="$dir/cache"
unset FINHIL_NO_CACHE || true
design() {  # design OUT [extra args]: design.json of the default full-state design (no 3-state bound)
  out=$1
  shift
  "$finhil" design --plant config/plant/reference_fin.yaml --controller robust_full_state \
    --param inductance_bound=0 --json "$@" > "$out"
}
cache_of() { /usr/bin/python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["certificate"]["cache"])' "$1"; }
# design.json without the proof's wall time and the cache states
stripped() {
  /usr/bin/python3 -c '
import json, sys
d = json.load(open(sys.argv[1])); c = d["certificate"]
c.pop("cache"); c["proof"].pop("cache"); c["proof"].pop("compute_s")
print(json.dumps(d, sort_keys=True))' "$1"
}
expect() {  # expect FILE STATE
  got=$(cache_of "$1")
  if [ "$got" != "$2" ]; then echo "FAIL: $1: certificate.cache = $got, expected $2" >&2; exit 1; fi
  echo "ok: $1: cache $got"
}
design "$dir/1.json"; expect "$dir/1.json" miss
n=$(ls "$FINHIL_CACHE_DIR" | grep -c '^cert-.*\.json$')
[ "$n" -ge 1 ] || { echo "FAIL: no cache entry written" >&2; exit 1; }
for f in "$FINHIL_CACHE_DIR"/cert-*.json; do
  mode=$(stat -c %a "$f")
  [ "$mode" = 600 ] || { echo "FAIL: $f has mode $mode, expected 600" >&2; exit 1; }
done
design "$dir/2.json"; expect "$dir/2.json" hit
[ "$(stripped "$dir/1.json")" = "$(stripped "$dir/2.json")" ] || { echo "FAIL: the hit's design differs" >&2; exit 1; }
# Corrupt every entry: a tighter level c in the stored proof (fails its re-check), then plain garbage.
for f in "$FINHIL_CACHE_DIR"/cert-*.json; do
  /usr/bin/python3 - "$f" <<'PY'
import json, sys
p = sys.argv[1]; e = json.load(open(p)); t = json.loads(e["text"]); t["c"] *= 0.5; e["text"] = json.dumps(t)
open(p, "w").write(json.dumps(e))
PY
done
design "$dir/3.json"; expect "$dir/3.json" miss
[ "$(stripped "$dir/1.json")" = "$(stripped "$dir/3.json")" ] || { echo "FAIL: recomputed design differs" >&2; exit 1; }
for f in "$FINHIL_CACHE_DIR"/cert-*.json; do printf '{"schema": "finhil-cert' > "$f"; done
design "$dir/4.json"; expect "$dir/4.json" miss
design "$dir/5.json"; expect "$dir/5.json" hit
design "$dir/6.json" --param kappa=0.9; expect "$dir/6.json" miss
design "$dir/7.json" --no-cache; expect "$dir/7.json" off
FINHIL_NO_CACHE=1 design "$dir/8.json"; expect "$dir/8.json" off
echo "certificate cache CLI: all cases passed"

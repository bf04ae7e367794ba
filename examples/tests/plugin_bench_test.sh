#!/usr/bin/env bash
# Controller plugins through `finhil bench run` (in-tree plugins from build/lib):
#   plugin_bench_test.sh CASE FINHIL LIBDIR
# CASE certificate: the PD example declaring a bound it keeps (PASS) and one it breaks (FAIL), the built-in
#                   robust_full_state through the plugin ABI with its certificate exported (PASS, declared).
# CASE bad:         bad plugins are rejected at validation (file:line:col, exit 2, nothing run), and certificate
#                   criteria for a plugin that cannot declare a certificate; a plugin whose
#                   create() fails is rejected by finhil-controller at arm with its message (ERROR, nothing runs).
# Exit 0 pass, 1 fail, 77 skip (nodes not built). Own DDS domains 226/227 and udp ports 45260/45270.
set -uo pipefail
case_="$1"; finhil="$2"; libdir="$3"
src="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
bindir="$(dirname "$finhil")"; work="$(dirname "$bindir")/plugin-bench/$case_"
fail() { echo "FAIL: $*"; exit 1; }
[ -x "$bindir/finhil-plant" ] && [ -x "$bindir/finhil-controller" ] || { echo "SKIP: nodes not built"; exit 77; }
rm -rf "$work"; mkdir -p "$work"
card="$src/config/plant/reference_fin.yaml"
head() {
  printf 'suite: %s\ndefaults:\n  plant: {card: %s}\n  duration_s: %s\n  settle_time_s: %s\n  time_mode: lockstep\n' "$1" "$card" "$2" "$3"
  printf '  control_period_s: 0.001\n  reference: {kind: sine, axis: fin, amplitude_deg: 5, frequency_hz: 3}\n'
  printf '  criteria: {deadline_misses_max: 0, e2e_errors_max: 0}\nscenarios:\n'
}

case "$case_" in
certificate)
  sed -e "s#../../../build-pd/libpd_plugin.so#$libdir/libfinhil_example_pd_plugin.so#" -e "s#../../../config/plant/#$src/config/plant/#" \
    "$src/examples/controllers/pd_plugin/paper_pd.yaml" > "$work/suite.yaml"
  cat >> "$work/suite.yaml" <<YAML

  - name: builtin_full_state_as_plugin
    description: robust_full_state through the plugin ABI; its sampled-data certificate exported as a declared one
    controller: {name: plugin, params: {library: $libdir/libfinhil_builtin_plugin.so, controller: robust_full_state}}
    requires: [tachometer]
    criteria: {rms_fin_error_deg_max: 0.04}
    expect: pass

  - name: direct_full_state
    description: the same controller by name (the records must equal the plugin run's)
    controller: {name: robust_full_state}
    criteria: {rms_fin_error_deg_max: 0.04}
    expect: pass
YAML
  "$finhil" bench run --domain 226 --can-port 45260 --bin-dir "$bindir" "$work/suite.yaml" --out "$work/out" --progress plain
  rc=$?
  [ $rc -eq 0 ] || fail "bench exit $rc, expected 0 (every run meets its expect)"
  /usr/bin/python3 - "$work/out" <<'PY' || exit 1
import json, os, sys
rep = json.load(open(os.path.join(sys.argv[1], "report.json")))
def run(name):
    for r in rep["runs"]:
        if name in r["run_id"]: return r
    sys.exit("FAIL: no run " + name)
want = {"pd_plugin_keeps_claim": ("PASS", "contained"), "pd_plugin_breaks_claim": ("FAIL", "left_set"),
        "builtin_full_state_as_plugin": ("PASS", "contained")}
for name, (verdict, cert) in want.items():
    r = run(name)
    c = r["certificate"]
    print("%-30s %-5s certificate %s (%s, %s) bound %.4g deg, rms %.4g peak %.4g deg, margin %s" % (
        name, r["verdict"], r.get("certificate_result"), c["kind"], c["origin"], c["bound_fin_deg"],
        r["metrics"]["rms_fin_error_deg"], r["metrics"]["peak_fin_error_deg"], r.get("stability", {}).get("margin")))
    if r["verdict"] != verdict: sys.exit("FAIL: %s: verdict %s, expected %s (%s)" % (name, r["verdict"], verdict, r.get("reasons")))
    if r.get("certificate_result") != cert: sys.exit("FAIL: %s: certificate %s, expected %s" % (name, r.get("certificate_result"), cert))
    if c["kind"] != "sampled_ellipsoid" or c["origin"] != "declared" or not c["declared"]:
        sys.exit("FAIL: %s: certificate not scored as a declared sampled_ellipsoid: %s" % (name, c))
b = run("pd_plugin_breaks_claim")
if not any(x.startswith("margin_min") for x in b["reasons"]): sys.exit("FAIL: broken claim not failed by the certificate: %s" % b["reasons"])
if not (run("pd_plugin_breaks_claim")["metrics"]["peak_fin_error_deg"] > 0.05): sys.exit("FAIL: the PD does not break 0.05 deg")
# the built-in through the ABI and by name: the same records (every column but timing), the same certificate
import csv, glob
def rows(name):
    f = glob.glob(os.path.join(sys.argv[1], "**", run(name)["run_id"], "timeseries.csv"), recursive=True)
    if not f: sys.exit("FAIL: no timeseries.csv for " + name)
    return list(csv.DictReader(l for l in open(f[0]) if not l.startswith("#")))
A, B = rows("builtin_full_state_as_plugin"), rows("direct_full_state")
cols = [c for c in A[0] if not any(s in c for s in ("compute", "wall", "late", "_ns"))]
bad = {c: sum(1 for x, y in zip(A, B) if x[c] != y[c]) for c in cols}
bad = {c: n for c, n in bad.items() if n}
if len(A) != len(B) or len(A) < 1000 or bad: sys.exit("FAIL: plugin vs direct records differ: %d/%d rows, %s" % (len(A), len(B), bad))
d, p = run("direct_full_state")["certificate"], run("builtin_full_state_as_plugin")["certificate"]
if d["origin"] != "derived" or d["bound_fin_deg"] != p["bound_fin_deg"]: sys.exit("FAIL: certificates differ: %s vs %s" % (d, p))
print("built-in via plugin = direct: %d rows x %d columns identical, bound %.4g deg (derived vs declared)" % (len(A), len(cols), p["bound_fin_deg"]))
md = open(os.path.join(sys.argv[1], "summary.md")).read()
if md.count("declared, not derived") < 3: sys.exit("FAIL: summary.md does not mark the three certificates 'declared, not derived'")
print("declared certificates scored: kept -> PASS, broken -> FAIL")
PY
  ;;

bad)
  printf 'not a shared library\n' > "$work/libtext.so"
  { head bad_plugins 0.5 0.25
    for v in not_a_plugin abi_mismatch missing_update; do
      printf '  - name: %s\n    controller: {name: plugin, params: {library: %s}}\n' "$v" "$libdir/libfinhil_test_plugin_$v.so"
    done
    printf '  - name: text_file\n    controller: {name: plugin, params: {library: libtext.so}}\n'
    printf '  - name: missing_file\n    controller: {name: plugin, params: {library: no/such/libplugin.so}}\n'
    printf '  - name: no_certificate\n    controller: {name: plugin, params: {library: %s}}\n    criteria: {margin_min: 0}\n' \
      "$libdir/libfinhil_test_plugin_c_zero.so"
  } > "$work/bad.yaml"
  "$finhil" bench run --domain 227 --can-port 45270 --bin-dir "$bindir" "$work/bad.yaml" --out "$work/out" >"$work/stdout" 2>"$work/stderr"
  rc=$?
  cat "$work/stderr"
  [ $rc -eq 2 ] || fail "bad plugins: exit $rc, expected 2"
  [ ! -e "$work/out" ] || fail "bad plugins: output directory created (something ran)"
  grep -q "nothing run" "$work/stderr" || fail "no 'nothing run'"
  for pat in "bad.yaml:[0-9]+:[0-9]+: .*not_a_plugin.*not a finhil plugin \(no exported symbol 'finhil_controller_plugin_v1'" \
             "bad.yaml:[0-9]+:[0-9]+: .*ABI version mismatch: the plugin was built for finhil plugin ABI 2, this finhil speaks ABI 1" \
             "bad.yaml:[0-9]+:[0-9]+: .*no function pointer 'update'" \
             "bad.yaml:[0-9]+:[0-9]+: .*libtext.so': not a loadable shared library" \
             "bad.yaml:[0-9]+:[0-9]+: .*no/such/libplugin.so" \
             "bad.yaml:[0-9]+:[0-9]+: .*c_zero.so', expected a plugin that can declare a certificate \(the scenario uses certificate criteria: margin_min"; do
    grep -Eq "$pat" "$work/stderr" || fail "no message matching: $pat"
  done
  # create() failing (its parameters are the plugin's: only create() can judge them) -> rejected at arm
  { head create_fails 0.5 0.25
    printf '  - name: create_fails\n    controller: {name: plugin, params: {library: %s, gain: -3}}\n    expect: error\n' \
      "$libdir/libfinhil_test_plugin_create_fails.so"
  } > "$work/create.yaml"
  "$finhil" bench run --domain 227 --can-port 45270 --bin-dir "$bindir" "$work/create.yaml" --out "$work/create" --progress plain
  rc=$?
  [ $rc -eq 0 ] || fail "create_fails: exit $rc, expected 0 (expect: error met)"
  /usr/bin/python3 - "$work/create" <<'PY' || exit 1
import json, os, sys
r = json.load(open(os.path.join(sys.argv[1], "report.json")))["runs"][0]
print(r["verdict"], r["reasons"])
if r["verdict"] != "ERROR": sys.exit("FAIL: verdict " + r["verdict"])
if not any("create() of plugin 'bad_plugin' failed: parameter 'gain': value '-3' must be > 0" in x for x in r["reasons"]):
    sys.exit("FAIL: the reason does not carry create()'s message")
if not any("rejected" in x for x in r["reasons"]): sys.exit("FAIL: not a rejected plan")
PY
  ;;
*) echo "unknown case $case_"; exit 2 ;;
esac
echo PASS

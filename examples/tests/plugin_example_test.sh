#!/usr/bin/env bash
# The PD plugin example built OUT OF TREE against a staged install, then the paper scenario run with it.
#   plugin_example_test.sh BUILD_DIR FINHIL CMAKE CXX
# Exit 0 pass, 1 fail, 77 skip (node executables not built).
set -uo pipefail
build="$1"; finhil="$2"; cmake="$3"; cxx="$4"
src="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
stage="$build/stage"; work="$build/plugin-example"; pdb="$work/build-pd"
bindir="$(dirname "$finhil")"
fail() { echo "FAIL: $*"; exit 1; }
[ -x "$bindir/finhil-plant" ] && [ -x "$bindir/finhil-controller" ] || { echo "SKIP: nodes not built"; exit 77; }
rm -rf "$stage" "$work"; mkdir -p "$work"

# 1. the package: only the plugin SDK component (header, CMake config + version, imported target, built-in plugin)
"$cmake" --install "$build" --component plugin_sdk --prefix "$stage" || fail "cmake --install"
for f in include/finhil/controller/plugin_abi.h lib/cmake/finhil/finhilConfig.cmake \
         lib/cmake/finhil/finhilConfigVersion.cmake lib/cmake/finhil/finhilTargets.cmake \
         lib/finhil/libfinhil_builtin_plugin.so; do
  [ -f "$stage/$f" ] || fail "staged install has no $f"
done
grep -q 'finhil::plugin_abi' "$stage/lib/cmake/finhil/finhilTargets.cmake" || fail "no imported target finhil::plugin_abi"

# 2. the example, configured and built like a user would (nothing from the source tree on its include path)
gen=(); command -v ninja >/dev/null && gen=(-G Ninja)
"$cmake" -S "$src/examples/controllers/pd_plugin" -B "$pdb" "${gen[@]}" -DCMAKE_PREFIX_PATH="$stage" \
  -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_BUILD_TYPE=Release >"$work/configure.log" 2>&1 || { cat "$work/configure.log"; fail "configure"; }
grep -q "$stage" "$pdb/CMakeCache.txt" || fail "finhil_DIR is not the staged install"
"$cmake" --build "$pdb" >"$work/build.log" 2>&1 || { cat "$work/build.log"; fail "build"; }
lib="$pdb/libpd_plugin.so"
[ -f "$lib" ] || fail "no $lib"
if grep -q -- "-I$src/controller/include" "$pdb/build.ninja" 2>/dev/null; then fail "the example compiled against the source tree"; fi
# a package that is too old is refused
mkdir -p "$work/old"; printf 'cmake_minimum_required(VERSION 3.16)\nproject(x NONE)\nfind_package(finhil 0.2 REQUIRED)\n' > "$work/old/CMakeLists.txt"
if "$cmake" -S "$work/old" -B "$work/old/b" -DCMAKE_PREFIX_PATH="$stage" >"$work/old.log" 2>&1; then fail "find_package(finhil 0.2) accepted 0.1"; fi

# 3. the paper scenario with it, through the bench (own domain and port)
sed -e "s#../../../build-pd/libpd_plugin.so#$lib#" -e "s#../../../config/plant/#$src/config/plant/#" \
  "$src/examples/controllers/pd_plugin/paper_pd.yaml" > "$work/paper_pd.yaml"
"$finhil" bench run --domain 225 --can-port 45250 --bin-dir "$bindir" "$work/paper_pd.yaml" --out "$work/out" \
  --progress plain; rc=$?
[ $rc -eq 0 ] || fail "bench exit $rc (expected 0: both runs meet their expect)"
/usr/bin/python3 - "$work/out" <<'PY' || exit 1
import json, sys, glob, os
out = sys.argv[1]
rep = json.load(open(os.path.join(out, "report.json")))
runs = {r["scenario"] if "scenario" in r else r["run_id"]: r for r in rep["runs"]}
def find(name):
    for r in rep["runs"]:
        if name in r["run_id"]: return r
    sys.exit("FAIL: no run " + name)
keep, brk = find("pd_plugin_keeps_claim"), find("pd_plugin_breaks_claim")
for r, v in ((keep, "PASS"), (brk, "FAIL")):
    print(r["run_id"], r["verdict"], "rms", r["metrics"]["rms_fin_error_deg"], "peak", r["metrics"]["peak_fin_error_deg"],
          "cert", r["certificate"]["bound_fin_deg"], r["certificate"]["origin"], r.get("certificate_result"))
    if r["verdict"] != v: sys.exit("FAIL: %s verdict %s, expected %s: %s" % (r["run_id"], r["verdict"], v, r.get("reasons")))
    if r["certificate"]["origin"] != "declared": sys.exit("FAIL: certificate not marked declared")
for d in glob.glob(os.path.join(out, "**", "design.json"), recursive=True):
    j = json.load(open(d))
    if j.get("kind") != "plugin" or j["plugin"]["name"] != "pd_plugin": sys.exit("FAIL: %s is not a pd_plugin design" % d)
if not any("margin_min" in x for x in brk["reasons"]): sys.exit("FAIL: the broken claim's reason is not the certificate")
md = open(os.path.join(out, "summary.md")).read()
if "declared, not derived" not in md: sys.exit("FAIL: summary.md does not say 'declared, not derived'")
print("out-of-tree plugin: both verdicts as expected")
PY
echo "PASS"

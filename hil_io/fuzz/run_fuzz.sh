#!/usr/bin/env bash
# Build a libFuzzer target with clang++ straight from its sources and run it for a bounded time.
#   hil_io/fuzz/run_fuzz.sh <fuzzer-source.cpp> <seconds> [extra sources…]
# Generic: any target defining LLVMFuzzerTestOneInput; include path is <repo>/hil_io/include plus
# $FINHIL_FUZZ_CXXFLAGS. Sanitizers: -fsanitize=fuzzer,address,undefined, every report is fatal.
# Output (binary, corpus, crash artifacts) in $FINHIL_FUZZ_DIR/<name>/ (default ${TMPDIR:-/tmp}/finhil-fuzz).
# Seed corpus: <dir of the source>/corpus/<name>/ when it exists (read only).
# Exit: 0 no crash and no sanitizer report, 1 a finding (artifact path printed), 2 usage/build error,
#       77 clang++ or libFuzzer not available (CTest SKIP_RETURN_CODE).
# Deterministic input generation (-seed=1); rebuilds only when a source or header is newer than the binary.
set -euo pipefail

if [ $# -lt 2 ]; then
  echo "usage: $0 <fuzzer-source.cpp> <seconds> [extra sources…]" >&2
  exit 2
fi
src=$1
secs=$2
shift 2
case "$secs" in '' | *[!0-9]*) echo "run_fuzz: seconds must be an integer, got '$secs'" >&2; exit 2 ;; esac
[ -f "$src" ] || { echo "run_fuzz: no such source $src" >&2; exit 2; }
for x in "$@"; do [ -f "$x" ] || { echo "run_fuzz: no such source $x" >&2; exit 2; }; done

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/../.." && pwd)
cxx=${FINHIL_FUZZ_CXX:-clang++}
if ! command -v "$cxx" > /dev/null 2>&1; then
  echo "SKIP: $cxx not found (install clang and libclang-rt-14-dev, see tools/setup.sh)"
  exit 77
fi

name=$(basename "$src" .cpp)
out=${FINHIL_FUZZ_DIR:-${TMPDIR:-/tmp}/finhil-fuzz}/$name
mkdir -p "$out/corpus" "$out/artifacts"
bin=$out/$name

# libFuzzer runtime present?
probe_src=$out/.probe.cpp
printf 'extern "C" int LLVMFuzzerTestOneInput(const unsigned char*, unsigned long){return 0;}\n' > "$probe_src"
if ! "$cxx" -fsanitize=fuzzer "$probe_src" -o "$out/.probe" > "$out/.probe.log" 2>&1; then
  echo "SKIP: $cxx cannot link -fsanitize=fuzzer (libclang-rt missing?):"
  sed 's/^/  /' "$out/.probe.log" | head -5
  exit 77
fi

flags=(-std=c++20 -g -O1 -fno-omit-frame-pointer -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all
       -I"$root/hil_io/include")
# shellcheck disable=SC2206
[ -n "${FINHIL_FUZZ_CXXFLAGS:-}" ] && flags+=(${FINHIL_FUZZ_CXXFLAGS})

rebuild=1
if [ -x "$bin" ] && [ -f "$out/.flags" ] && [ "$(cat "$out/.flags")" = "$cxx ${flags[*]} $src $*" ]; then
  if [ -z "$(find "$src" "$@" "$root/hil_io/include" -newer "$bin" -print -quit)" ]; then rebuild=0; fi
fi
if [ $rebuild -eq 1 ]; then
  echo "run_fuzz: building $name with $cxx"
  t0=$(date +%s)
  if ! "$cxx" "${flags[@]}" "$src" "$@" -o "$bin.tmp" 2> "$out/build.log"; then
    echo "run_fuzz: build failed:" >&2
    head -40 "$out/build.log" >&2
    exit 2
  fi
  mv "$bin.tmp" "$bin"
  echo "$cxx ${flags[*]} $src $*" > "$out/.flags"
  echo "run_fuzz: built in $(( $(date +%s) - t0 )) s"
fi

corpora=("$out/corpus")
[ -d "$here/corpus/$name" ] && corpora+=("$here/corpus/$name")

echo "run_fuzz: running $name for $secs s"
set +e
ASAN_OPTIONS=${ASAN_OPTIONS:-abort_on_error=1:detect_leaks=1:allocator_may_return_null=1} \
UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1} \
  "$bin" -max_total_time="$secs" -seed=1 -timeout=10 -rss_limit_mb=1024 -print_final_stats=1 \
         -artifact_prefix="$out/artifacts/" "${corpora[@]}" > "$out/run.log" 2>&1
rc=$?
set -e
grep -E "^(stat::number_of_executed_units|stat::peak_rss_mb|#[0-9]+ +DONE)" "$out/run.log" || true
if [ $rc -ne 0 ] || grep -qE "ERROR: (AddressSanitizer|libFuzzer|UndefinedBehaviorSanitizer)|runtime error:" "$out/run.log"; then
  echo "run_fuzz: FINDING in $name (exit $rc); log $out/run.log" >&2
  grep -E "ERROR|runtime error|SUMMARY|artifact|Test unit written" "$out/run.log" | head -20 >&2
  exit 1
fi
echo "run_fuzz: $name OK (no crash, no sanitizer report); corpus $(ls "$out/corpus" | wc -l) inputs"
exit 0

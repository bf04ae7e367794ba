#!/usr/bin/env bash
# The loader fuzzers (scenario suites, plant cards, actuator profiles) through hil_io/fuzz/run_fuzz.sh:
#   bench/fuzz/run_loader_fuzz.sh scenario|plant_card|actuator_profile SECONDS BUILD_DIR
# The loader's own sources are compiled by clang++ with libFuzzer + ASan/UBSan (coverage where the parsing
# is); what they call is linked from the default build's static libraries in BUILD_DIR/lib. The seed corpus
# is scenarios/ and config/ (copied into the fuzzer's corpus directory on the first run).
# Exit codes are run_fuzz.sh's (0 ok, 1 finding, 2 usage/build error, 77 skip).
set -euo pipefail
[ $# -eq 3 ] || { echo "usage: $0 scenario|plant_card|actuator_profile SECONDS BUILD_DIR" >&2; exit 2; }
which=$1 secs=$2 build=$(cd "$3" && pwd)
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
lib=$build/lib
for l in bench plant_model controller; do
  [ -f "$lib/libfinhil_$l.a" ] || { echo "SKIP: $lib/libfinhil_$l.a not built (build finhil first)"; exit 77; }
done
inc="-I$root/bench/include -I$root/bench/src -I$root/plant_emulator/include -I$root/controller/include"
inc+=" -I$root/idl/include -I$root/reports/include -I$root/hil_io/mcap/include -isystem /usr/include/eigen3"
inc+=" -isystem $build/idl/generated/include -DFINHIL_BENCH_CHECKS_PLUGINS=1 -DFOONATHAN_MEMORY=1"
# -O0 after run_fuzz.sh's -O1 (CTest): the build stays within the test's budget on a shared 2-core machine
[ "${FINHIL_FUZZ_FULL:-0}" = 1 ] || inc+=" -O0"
export FINHIL_FUZZ_CXXFLAGS="$inc ${FINHIL_FUZZ_CXXFLAGS:-}"
export FINHIL_SOURCE_DIR=$root
# static libraries in link order, then the system libraries they need (given as files: run_fuzz.sh checks them)
sys=/usr/lib/x86_64-linux-gnu
libs=("$lib/libfinhil_bench.a" "$lib/libfinhil_controller_plugin.a" "$lib/libfinhil_controller.a")
[ -f "$lib/libfinhil_sim.a" ] && libs+=("$lib/libfinhil_sim.a")
libs+=("$lib/libfinhil_plant.a" "$lib/libfinhil_plant_model.a" "$lib/libfinhil_hil_io.a" "$lib/libfinhil_can.a"
       "$lib/libfinhil_safety.a" "$lib/libfinhil_rt.a" "$sys/libyaml-cpp.so")
corpus_dir=${FINHIL_FUZZ_DIR:-${TMPDIR:-/tmp}/finhil-fuzz}
case "$which" in
  scenario)
    src=$root/bench/fuzz/fuzz_scenario.cpp
    # CTest: files, includes, names and the document checks instrumented, the rest from libfinhil_bench.a (the
    # build fits the test's budget); FINHIL_FUZZ_FULL=1: every loader source instrumented (the campaign runs)
    extra=("$root"/bench/src/scenario.cpp "$root"/bench/src/scenario_fields.cpp)
    [ "${FINHIL_FUZZ_FULL:-0}" = 1 ] && extra+=("$root"/bench/src/scenario_entry.cpp "$root"/bench/src/scenario_parts.cpp
                                               "$root"/bench/src/scenario_sweep.cpp "$root"/bench/src/scenario_search.cpp)
    seeds=("$root"/scenarios/*.yaml "$root"/tests/bad_inputs/suites/*.yaml)
    name=fuzz_scenario ;;
  plant_card)
    src=$root/plant_emulator/fuzz/fuzz_plant_card.cpp
    extra=("$root"/plant_emulator/src/plant_card.cpp)
    seeds=("$root"/config/plant/*.yaml "$root"/tests/bad_inputs/cards/card_*[!e].yaml)
    name=fuzz_plant_card ;;
  actuator_profile)
    src=$root/bench/fuzz/fuzz_actuator_profile.cpp
    extra=("$root"/bench/src/actuator_profile.cpp)
    seeds=("$root"/config/actuators/*.yaml "$root"/tests/bad_inputs/actuators/*.yaml)
    name=fuzz_actuator_profile ;;
  *) echo "unknown fuzzer '$which'" >&2; exit 2 ;;
esac
mkdir -p "$corpus_dir/$name/corpus"
for s in "${seeds[@]}"; do [ -f "$s" ] && cp -n "$s" "$corpus_dir/$name/corpus/seed-$(basename "$(dirname "$s")")-$(basename "$s")"; done
exec bash "$root/hil_io/fuzz/run_fuzz.sh" "$src" "$secs" "${extra[@]}" "${libs[@]}" "$sys/libdl.so.2"

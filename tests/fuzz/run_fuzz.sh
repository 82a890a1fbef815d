#!/usr/bin/env bash
# Build the scene-parser fuzz target with clang and run it.
# usage: run_fuzz.sh CLANGXX SOURCE_DIR WORK_DIR SECONDS [RUNS]
#   without RUNS: for SECONDS (CI: 6 s, ctest label fuzz; with the build of the target (17 s) beside the other
#   tests of ctest -j2, about 26 s: under the 30 s CI allows it);
#   with RUNS: until RUNS inputs have run (-runs), failing when SECONDS pass first (the slow tier's
#   fuzz.scene_parser_1M: 1 000 000 inputs, ctest labels fuzz;slow).
# The last line is the count: "fuzz: N inputs in S s".
set -euo pipefail
cxx=$1 src=$2 work=$3 seconds=$4 runs=${5:-}
mkdir -p "$work/corpus" "$work/generated/wave"
printf '#pragma once\n#define WAVE_SUITE_VERSION "fuzz"\n' > "$work/generated/wave/version.hpp"
"$cxx" -std=c++20 -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined \
  -DTOML_HEADER_ONLY=1 "-DTOML_ASSERT(expr)=((void)0)" -I "$src/common/include" -I "$work/generated" \
  "$src/tests/fuzz/fuzz_scene.cpp" "$src/common/src/scene.cpp" "$src/common/src/material.cpp" \
  "$src/common/src/time_function.cpp" -o "$work/fuzz_scene"
cp "$src"/scenes/*.toml "$src"/scenes/bad/*.toml "$work/corpus/"
# toml++ 3.3.0's own debug assertion in parse_key() fires on inputs like "[^]" that its parser then
# refuses correctly; Debian's release library (built without it) gives a clean parse error, so the
# fuzz build disables toml++'s internal asserts to fuzz the code that actually ships.
# -max_total_time bounds the run; ASan's leak checker is on by default; exit != 0 on any finding.
bound=()
[ -n "$runs" ] && bound=(-runs="$runs")
log="$work/fuzz.log"
status=0
"$work/fuzz_scene" "$work/corpus" -max_total_time="$seconds" "${bound[@]}" -max_len=8192 \
  -print_final_stats=1 -timeout=10 -rss_limit_mb=2048 -artifact_prefix="$work/" > "$log" 2>&1 || status=$?
tail -n 25 "$log"
[ "$status" -eq 0 ] || exit "$status"
executed=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
elapsed=$(sed -n 's/^Done \([0-9]*\) runs in \([0-9]*\) second.*/\2/p' "$log" | tail -n 1)
echo "fuzz: ${executed:-?} inputs in ${elapsed:-?} s"
if [ -n "$runs" ] && [ "${executed:-0}" -lt "$runs" ]; then
  echo "fuzz: only ${executed:-0} of the $runs inputs ran within $seconds s" >&2
  exit 1
fi

#!/usr/bin/env bash
# Build the scene-parser fuzz target with clang and run it for a bounded time (CI: 60 s).
# usage: run_fuzz.sh CLANGXX SOURCE_DIR WORK_DIR SECONDS
set -euo pipefail
cxx=$1 src=$2 work=$3 seconds=$4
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
"$work/fuzz_scene" "$work/corpus" -max_total_time="$seconds" -max_len=8192 -print_final_stats=1 \
  -timeout=10 -rss_limit_mb=2048 -artifact_prefix="$work/" 2>&1 | tail -n 25

#!/usr/bin/env bash
# Builds tests/fuzz with clang and runs input_fuzzer (world files, TUM, recordings) for a
# bounded time, seeded with tests/fuzz/corpus. A crash, sanitizer report or hang fails it; the
# input that did it is left in build/fuzz/findings/.
#   tests/fuzz/run_input_fuzzer.sh [SECONDS]     (default 60)
set -euo pipefail
cd "$(dirname "$0")/../.."
seconds=${1:-60}
cmake -S tests/fuzz -B build/fuzz -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build build/fuzz -j"$(nproc)" --target input_fuzzer
# The first byte of an input picks the parser (input_fuzzer.cpp): seeds are the corpus, prefixed.
seeds=build/fuzz/input_seeds
rm -rf "$seeds"
mkdir -p "$seeds" build/fuzz/input_corpus build/fuzz/findings
prefix=0
for parser in world tum recording; do
  n=0
  for f in tests/fuzz/corpus/"$parser"/*; do
    { printf "\\x0$prefix"; cat "$f"; } >"$seeds/$parser-$n"
    n=$((n + 1))
  done
  prefix=$((prefix + 1))
done
echo "fuzz: input_fuzzer for ${seconds} s"
ASAN_OPTIONS=detect_leaks=0 build/fuzz/input_fuzzer -max_total_time="$seconds" -timeout=10 \
  -rss_limit_mb=2048 -artifact_prefix=build/fuzz/findings/ -print_final_stats=1 \
  build/fuzz/input_corpus "$seeds" 2>build/fuzz/input_fuzzer.log || {
  tail -40 build/fuzz/input_fuzzer.log >&2
  echo "fuzz: input_fuzzer found a failure; the input is in build/fuzz/findings/" >&2
  exit 1
}
grep -E "^stat::number_of_executed_units|^stat::peak_rss_mb" build/fuzz/input_fuzzer.log || true

#!/usr/bin/env bash
# Builds tests/fuzz with clang and runs, each for a bounded time, input_fuzzer (world files,
# TUM, recordings, GLB tiles) and cad_worker_fuzzer (CAD models through the isolated importer), seeded
# with tests/fuzz/corpus. A crash, sanitizer report or hang fails it; the input that did it is
# left in build/fuzz/findings/.
#   tests/fuzz/run_fuzzers.sh [SECONDS]     (default 60, per fuzzer)
# The random seed is fixed (PIPESLAM_FUZZ_SEED, default 1) so that CI explores the same inputs
# each time and a failure is reproducible; run it by hand with other seeds to explore further.
# cad_worker_fuzzer's child is the release build's pipeslam-cad-worker: build that first.
set -euo pipefail
cd "$(dirname "$0")/../.."
seconds=${1:-60}
fuzz_seed=${PIPESLAM_FUZZ_SEED:-1}
worker=${PIPESLAM_CAD_WORKER:-build/release/app/pipeslam-cad-worker}
if [ ! -x "$worker" ]; then
  echo "fuzz: $worker is missing (build the release tree first)" >&2
  exit 1
fi
cmake -S tests/fuzz -B build/fuzz -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build build/fuzz -j"$(nproc)" --target input_fuzzer cad_worker_fuzzer
mkdir -p build/fuzz/findings

# The first byte of an input picks the parser (input_fuzzer.cpp) or the file extension
# (cad_fuzz_input.h): the seeds are the corpus files, prefixed.
seed() {  # seed DIR PREFIX_BYTE FILE...
  local dir=$1 prefix=$2 n=0
  shift 2
  for f in "$@"; do
    { printf "\\x0$prefix"; cat "$f"; } >"$dir/seed-$prefix-$n"
    n=$((n + 1))
  done
}
# fresh DIR: an empty folder of seeds (and the fuzzer's corpus beside it)
fresh() {
  rm -rf "build/fuzz/$1_seeds"
  mkdir -p "build/fuzz/$1_seeds" "build/fuzz/$1_corpus"
}
fresh input
prefix=0
for parser in world tum recording block glb; do
  seed build/fuzz/input_seeds "$prefix" tests/fuzz/corpus/"$parser"/*
  prefix=$((prefix + 1))
done
fresh cad
# cad_fuzz_input.h's extension order: .stl .obj .ply .dae .gltf .glb .off .3ds
prefix=0
for ext in stl obj ply dae gltf glb; do
  files=(tests/fuzz/corpus/cad/*."$ext")
  [ -e "${files[0]}" ] && seed build/fuzz/cad_seeds "$prefix" "${files[@]}"
  prefix=$((prefix + 1))
done
cp tests/fuzz/seeds/* build/fuzz/cad_seeds/  # already prefixed

run() {  # run NAME CORPUS SEEDS [ENV...]
  local name=$1 corpus=$2 seeds=$3
  shift 3
  echo "fuzz: $name for ${seconds} s"
  env ASAN_OPTIONS=detect_leaks=0 "$@" build/fuzz/"$name" -max_total_time="$seconds" -seed="$fuzz_seed" -timeout=20 \
    -rss_limit_mb=2048 -artifact_prefix=build/fuzz/findings/ -print_final_stats=1 \
    "$corpus" "$seeds" 2>build/fuzz/"$name".log || {
    tail -40 build/fuzz/"$name".log >&2
    echo "fuzz: $name found a failure; the input is in build/fuzz/findings/" >&2
    exit 1
  }
  grep -E "^stat::number_of_executed_units|^stat::peak_rss_mb" build/fuzz/"$name".log || true
}
run input_fuzzer build/fuzz/input_corpus build/fuzz/input_seeds
run cad_worker_fuzzer build/fuzz/cad_corpus build/fuzz/cad_seeds PIPESLAM_CAD_WORKER="$(realpath "$worker")"

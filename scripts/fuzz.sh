#!/usr/bin/env bash
# Bounded libFuzzer runs of both lidar parsers (CI job; docs/drivers/sick.md and hokuyo.md,
# "Fuzzing"): builds the fuzz targets with clang (ASan + UBSan + libFuzzer) in their own build
# directory, then runs each for SECONDS against its seed corpus in the repository. A crash, a
# leak, a sanitizer report, an invariant failure or an input slower than 10 s fails the script;
# the input that did it is left in out/fuzz/<target>/ (add it to the target's regression folder,
# tests/fuzz/sick/regressions or tests/fuzz/hokuyo/crashes, with a line in its README).
#
#   scripts/fuzz.sh [SECONDS]      # default 60 per target
#
# New inputs the fuzzer finds go to out/fuzz/<target>/corpus, not into the repository.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-60}"
build="${SAFETRACK_FUZZ_BUILD_DIR:-build-fuzz}"
jobs="${SAFETRACK_FUZZ_BUILD_JOBS:-$(nproc)}"

if ! command -v clang++ > /dev/null; then
  echo "fuzz.sh: clang++ not found (scripts/install-deps.sh installs it)" >&2
  exit 2
fi
CC=clang CXX=clang++ cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DSAFETRACK_BUILD_FUZZ=ON -DSAFETRACK_BUILD_BENCH=OFF > /dev/null
cmake --build "$build" -j "$jobs" --target fuzz_sick_parser fuzz_scip_parser

# target           seed corpus              max input [bytes]
fuzzers=(
  "fuzz_sick_parser tests/fuzz/sick/corpus   16384"
  "fuzz_scip_parser tests/fuzz/hokuyo/corpus 8192"
)
status=0
for entry in "${fuzzers[@]}"; do
  read -r name seeds max_len <<< "$entry"
  # Where the binary lands depends on which CMakeLists adds the fuzz folder.
  binary=$(find "$build/tests" -type f -name "$name" -perm -u+x | head -n 1)
  if [[ -z "$binary" ]]; then
    echo "fuzz.sh: $name was not built in $build" >&2
    status=1
    continue
  fi
  work="out/fuzz/$name"
  rm -rf "$work"
  mkdir -p "$work/corpus"
  echo "fuzz.sh: $name for ${seconds} s (seeds: $seeds, $(ls "$seeds" | wc -l) files)"
  # The first corpus directory receives new inputs; the seeds are only read.
  if "$binary" -max_total_time="$seconds" -max_len="$max_len" -timeout=10 -rss_limit_mb=2048 \
      -print_final_stats=1 -artifact_prefix="$work/" "$work/corpus" "$seeds" \
      > "$work/fuzz.log" 2>&1; then
    execs=$(grep -E '^stat::number_of_executed_units' "$work/fuzz.log" | awk '{print $2}')
    echo "fuzz.sh: $name ok: ${execs:-?} inputs, $(ls "$work/corpus" | wc -l) new corpus files"
  else
    status=1
    echo "fuzz.sh: $name FAILED; log $work/fuzz.log, input(s):" >&2
    ls "$work" | grep -E '^(crash|leak|timeout|oom|slow-unit)-' | sed "s|^|  $work/|" >&2 || true
    grep -E 'ERROR|SUMMARY|==[0-9]+==' "$work/fuzz.log" | head -20 >&2 || true
  fi
done
exit "$status"

#!/usr/bin/env bash
# Fuzz the scenario loader (YAML + --set overrides) and the gains loader with
# libFuzzer + ASan + UBSan: scripts/fuzz.sh [SECONDS] (default 600).
# Each of the two targets (fuzz_scenario, fuzz_gains) runs for SECONDS/2, one
# after the other, on one core.
#
# Build folder: build-fuzz/ (clang-14; every library compiled with
# -fsanitize=fuzzer-no-link,address,undefined; only the fuzz targets are built).
# Seeds: fuzz/corpus/<target>/ and fuzz/regressions/<target>/ (read only).
# New inputs go to build-fuzz/corpus-<target>/, crashes, leaks, timeouts and
# out-of-memory inputs to build-fuzz/crashes-<target>/, the logs to
# build-fuzz/fuzz-<target>.log. Prints each target's executions and final
# coverage; exits non-zero if any target found a crash, leak, timeout or OOM.
# A finding: minimise it (build-fuzz/bin/fuzz_<target> -minimize_crash=1
# -runs=100000 FILE), fix the loader, and add it to fuzz/regressions/<target>/
# (tests/test_fuzz_corpus.cpp runs every file there in the regular suite).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
secs="${1:-600}"
[[ "$secs" =~ ^[0-9]+$ && "$secs" -ge 2 ]] || { echo "usage: $0 [SECONDS >= 2]" >&2; exit 2; }
per=$((secs / 2))
build="$here/build-fuzz"
mkdir -p "$build"
flags="-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g -O1"
CC=clang-14 CXX=clang++-14 cmake -S "$here" -B "$build" -DCMAKE_BUILD_TYPE=Debug -DSWITCHTUNE_FUZZ=ON \
  -DSWITCHTUNE_BUILD_TESTS=OFF -DSWITCHTUNE_BUILD_BENCH=OFF -DCMAKE_CXX_FLAGS="$flags" > "$build/configure.log" 2>&1 || { cat "$build/configure.log"; exit 1; }
cmake --build "$build" -j2 --target fuzz_scenario fuzz_gains > "$build/build.log" 2>&1 || { tail -50 "$build/build.log"; exit 1; }

status=0
for t in scenario gains; do
  mkdir -p "$build/corpus-$t" "$build/crashes-$t" "$here/fuzz/regressions/$t"
  log="$build/fuzz-$t.log"
  echo "== fuzz_$t: $per s"
  rc=0
  ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    "$build/bin/fuzz_$t" -max_total_time="$per" -rss_limit_mb=2048 -max_len=65536 -timeout=10 \
    -print_final_stats=1 -dict="$here/fuzz/yaml.dict" -artifact_prefix="$build/crashes-$t/" \
    "$build/corpus-$t" "$here/fuzz/corpus/$t" "$here/fuzz/regressions/$t" > "$log" 2>&1 || rc=$?
  grep -E '^#[0-9]+.*(INITED|DONE)' "$log" | tail -2 || true
  grep -E '^stat::(number_of_executed_units|average_exec_per_sec|new_units_added|peak_rss_mb)' "$log" || true
  echo "corpus-$t: $(find "$build/corpus-$t" -type f | wc -l) files"
  findings=$(find "$build/crashes-$t" -type f | wc -l)
  if [[ $rc -ne 0 || $findings -ne 0 ]]; then
    echo "fuzz_$t: FINDING (exit $rc, $findings file(s) in $build/crashes-$t/):"
    grep -E 'ERROR: (libFuzzer|AddressSanitizer|LeakSanitizer)|runtime error|SUMMARY|Test unit written' "$log" | head -20 || true
    status=1
  fi
done
exit $status

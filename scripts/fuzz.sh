#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, ASan + UBSan) and runs each for a bounded time,
# starting from its seed corpus (fuzz/corpus/<target>/) after replaying its regression
# corpus (tests/corpus/<target>/). Fails on any finding: a crash, a sanitizer report, a
# leak, a timeout, an exception that is not bbw::Error, or an error message that does not
# name the file.
#
#   scripts/fuzz.sh [SECONDS_PER_TARGET (default 20)] [BUILD_DIR (default build/fuzz)]
#
# Environment: FUZZ_JOBS (targets run at once, default 2), FUZZ_TARGETS (a space separated
# subset, default all). A finding is saved under BUILD_DIR/artifacts/<target>/; once fixed,
# copy it into tests/corpus/<target>/ so the ordinary tests replay it.
set -euo pipefail
cd "$(dirname "$0")/.."

seconds="${1:-20}"
build="${2:-build/fuzz}"
jobs="${FUZZ_JOBS:-2}"

if ! command -v clang++ >/dev/null; then
  echo "fuzz.sh: clang++ not found (apt-get install clang)" >&2
  exit 1
fi

CC=clang CXX=clang++ cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DBBW_FUZZ=ON -DBBW_BUILD_TESTS=OFF >"$build.cmake.log" 2>&1 ||
  { cat "$build.cmake.log" >&2; exit 1; }
ninja -C "$build" -j "$jobs" fuzz_all

targets="${FUZZ_TARGETS:-$(cd fuzz && ls -d corpus/*/ | xargs -n1 basename)}"
mkdir -p "$build/logs"

# Runs one target: replay its regression corpus, then fuzz for $seconds from its seeds.
run_one() {
  local t="$1" bin="$build/fuzz/fuzz_$1" work="$build/work/$1" art="$build/artifacts/$1/"
  local log="$build/logs/$1.log"
  mkdir -p "$work" "$art"
  # A fixed seed (FUZZ_SEED, default 1; 0 lets libFuzzer pick one) fixes where the mutations
  # start, not the run: how many inputs the time allows depends on the machine, and even with
  # -runs fixed two runs added different inputs here. A finding is replayed from its saved
  # input (artifacts), not by rerunning.
  local opts=(-seed="${FUZZ_SEED:-1}" -timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=1024 -max_len=8192
              -artifact_prefix="$art" -print_final_stats=1)
  if [ -d "tests/corpus/$t" ] && [ -n "$(ls -A "tests/corpus/$t")" ]; then
    if ! "$bin" "${opts[@]}" tests/corpus/"$t"/* >"$log.replay" 2>&1; then
      echo "fuzz $t: regression corpus replay FAILED (see $log.replay)"
      tail -30 "$log.replay"
      return 1
    fi
  fi
  if "$bin" "${opts[@]}" -max_total_time="$seconds" "$work" "fuzz/corpus/$t" >"$log" 2>&1; then
    echo "fuzz $t: ok, $(grep -o 'stat::number_of_executed_units: [0-9]*' "$log" | awk '{print $2}') runs, corpus $(ls "$work" | wc -l)"
    return 0
  fi
  echo "fuzz $t: FINDING (log $log, input under $art)"
  grep -E 'ERROR|finding|SUMMARY|Test unit written' "$log" | head -20
  return 1
}

failed=0
running=0
for t in $targets; do
  # bvh, pose, svg and png exist only with their modules (src/pose, src/meshing).
  [ -x "$build/fuzz/fuzz_$t" ] || { echo "fuzz $t: not built (its module is absent), skipped"; continue; }
  if [ "$running" -ge "$jobs" ]; then
    wait -n || failed=1
    running=$((running - 1))
  fi
  run_one "$t" &
  running=$((running + 1))
done
while [ "$running" -gt 0 ]; do
  wait -n || failed=1
  running=$((running - 1))
done

if [ "$failed" -ne 0 ]; then
  echo "fuzz.sh: FAILED" >&2
  exit 1
fi
echo "fuzz.sh: every target ran ${seconds}s with no finding"

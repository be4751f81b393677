#!/usr/bin/env bash
# Builds and runs every test, whatever was configured before (e.g. by scripts/demo.sh, which
# turns the tests off): Release (all tests, including the heavy real-mesh cases), then
# ASan + UBSan (everything but the heavy cases), then the readers' fuzz targets. Each stage
# forces the options it needs, and a ctest stage that finds no tests fails.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh
# The Khronos glTF validator for the export tests (npm, pinned in tools/gltf-validator/).
bash scripts/validator.sh --install
jobs=$(nproc)

# Options every stage forces on its build folder (a cache left by anyone else is overridden).
# Add a module's option on a line of its own, e.g. release_opts+=(-DBBW_PYTHON=ON).
common_opts=(-G Ninja -DBBW_BUILD_TESTS=ON)
release_opts=(-DCMAKE_BUILD_TYPE=Release -DBBW_SANITIZE=OFF)
asan_opts=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DBBW_SANITIZE=ON)

# stage NAME BUILD_DIR OPTS_ARRAY_NAME CTEST_ARGS...: configure, build everything, run ctest.
stage() {
  local name="$1" dir="$2"
  local -n opts="$3"
  shift 3
  echo "== test.sh: $name ($dir)"
  cmake -S . -B "$dir" "${common_opts[@]}" "${opts[@]}" >/dev/null
  cmake --build "$dir" -j "$jobs"
  (cd "$dir" && ctest --output-on-failure --no-tests=error "$@")
}

stage Release build/release release_opts -j 1
ASAN_OPTIONS=detect_leaks=1 stage "ASan + UBSan" build/asan asan_opts -j "$jobs" -E '^Heavy'
# Every reader's libFuzzer target (clang, ASan + UBSan) for a bounded time; fails on any
# finding (see fuzz/ and scripts/fuzz.sh).
echo "== test.sh: fuzz (build/fuzz)"
bash scripts/fuzz.sh 15 build/fuzz
echo "test.sh: every stage passed"

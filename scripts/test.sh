#!/usr/bin/env bash
# Builds and runs every test: Release (all tests, including the heavy real-mesh cases),
# then ASan + UBSan (everything but the heavy cases).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh
# The Khronos glTF validator for the export tests (npm, pinned in tools/gltf-validator/).
bash scripts/validator.sh --install
jobs=$(nproc)
cmake -S . -B build/release -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build/release -j "$jobs"
(cd build/release && ctest --output-on-failure -j 1)
cmake -S . -B build/asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DBBW_SANITIZE=ON >/dev/null
cmake --build build/asan -j "$jobs"
(cd build/asan && ASAN_OPTIONS=detect_leaks=1 ctest --output-on-failure -j "$jobs" -E '^Heavy')
# Every reader's libFuzzer target (clang, ASan + UBSan) for a bounded time; fails on any
# finding (see fuzz/ and scripts/fuzz.sh).
bash scripts/fuzz.sh 15 build/fuzz

#!/usr/bin/env bash
# The main job: builds bbw (Release) and computes weights on the bundled example,
# writing out/demo/ (weights, report, a PNG contact sheet of the weights).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh
cmake -S . -B build/release -G Ninja -DCMAKE_BUILD_TYPE=Release -DBBW_BUILD_TESTS=OFF >/dev/null
cmake --build build/release --target bbw
./build/release/bbw demo -o out/demo "$@"

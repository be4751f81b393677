#!/usr/bin/env bash
# The main job: builds bbw (Release) and computes weights on the bundled example,
# writing out/demo/: the weights, a report, pictures of the weights (weights.png) and of the
# shape posed by them (deform.png), the posed meshes and a glTF animation.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh
cmake -S . -B build/release -G Ninja -DCMAKE_BUILD_TYPE=Release -DBBW_BUILD_TESTS=OFF >/dev/null
cmake --build build/release --target bbw
./build/release/bbw demo -o out/demo "$@"

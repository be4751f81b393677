#!/usr/bin/env bash
# The viewer's screenshots for the docs (docs/viewer/*.png), made by its tests in a headless
# run like CI's (xvfb-run, Mesa's software OpenGL): the puppet before and after a drag, its
# weight colour map, the hand posed with hand-pose.dmat, the bar's colour map with isolines.
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build/release -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build/release --target bbw_tests bbw-view
BBW_VIEW_SCREENSHOTS="$PWD/docs/viewer" build/release/bbw_tests --gtest_filter='HeavyView.*'
ls -l docs/viewer/

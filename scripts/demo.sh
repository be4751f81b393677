#!/usr/bin/env bash
# The main job: builds bbw (Release): the command-line tool, the Python module and the
# Blender add-on (both zips), then computes weights on the bundled example, writing
# out/demo/: the weights, a report, pictures of the weights (weights.png) and of the shape
# posed by them (deform.png), the posed meshes and a glTF animation.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh
cmake -S . -B build/release -G Ninja -DCMAKE_BUILD_TYPE=Release -DBBW_BUILD_TESTS=OFF >/dev/null
# The Python module and the add-on zips are targets only where pybind11 and Python were
# found (scripts/deps.sh installs them).
targets=(bbw)
for t in bbw_blender_zip; do
  if cmake --build build/release --target help | grep -Eq "(^|/)$t: "; then targets+=("$t"); fi
done
cmake --build build/release --target "${targets[@]}"
./build/release/bbw demo -o out/demo "$@"
echo
echo "Built:"
echo "  command-line tool  build/release/bbw"
if [[ -f build/release/bbw_blender.zip ]]; then
  echo "  Python module      build/release/python/bbw  (PYTHONPATH=build/release/python /usr/bin/python3 -c 'import bbw')"
  echo "  Blender add-on     build/release/bbw_blender.zip  (Blender 3.4-4.1: Preferences > Add-ons > Install)"
  if [[ -f build/release/bbw_blender_extension.zip ]]; then
    echo "  Blender extension  build/release/bbw_blender_extension.zip  (Blender 4.2+: Preferences > Get Extensions > Install from Disk)"
  fi
else
  echo "  (no Python module or Blender add-on: pybind11 or Python 3 was not found)"
fi

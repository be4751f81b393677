#!/usr/bin/env bash
# Installs the Debian 12 packages bbw needs, when missing. Safe to rerun.
set -euo pipefail
pkgs=(build-essential cmake ninja-build pkg-config libeigen3-dev libsuitesparse-dev libopenblas-dev
      libcli11-dev nlohmann-json3-dev libstb-dev libgtest-dev libbenchmark-dev
      libcgal-dev libgmp-dev libmpfr-dev libtet1.5-dev libtinygltf-dev clang libclang-rt-14-dev)
pkgs+=(libglfw3-dev libimgui-dev libgl-dev libgl1-mesa-dri xvfb xauth)  # the viewer (apps/view)
pkgs+=(pybind11-dev python3-dev python3-numpy python3-pytest blender)  # the Python module and the Blender add-on
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "bbw: installing ${missing[*]}" >&2
  sudo_cmd=""
  [ "$(id -u)" -ne 0 ] && sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
# Node.js and npm run the Khronos glTF validator in the tests; Debian's packages when the
# machine has none (a machine with its own Node.js keeps it).
if ! command -v npm >/dev/null 2>&1; then
  echo "bbw: installing nodejs npm" >&2
  sudo_cmd=""
  [ "$(id -u)" -ne 0 ] && sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq --no-install-recommends nodejs npm >/dev/null
fi

#!/usr/bin/env bash
# The Khronos glTF validator (npm `gltf-validator`, pinned in tools/gltf-validator/).
#
#   bash scripts/validator.sh --install    install it (npm ci) unless it is there already
#   bash scripts/validator.sh --installed  exit 0 when it is installed, 1 otherwise
#   bash scripts/validator.sh FILE...      validate each .gltf/.glb: print the JSON report,
#                                          exit 0 when no file has errors or warnings
#
# Needs Node.js (>= 16) and npm; the tests (tests/gltf/) call the same runner.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
dir="$root/tools/gltf-validator"
installed() { [[ -f "$dir/node_modules/gltf-validator/package.json" ]]; }

case "${1:-}" in
  --install)
    if installed; then exit 0; fi
    command -v npm >/dev/null || { echo "validator.sh: npm not found (install nodejs and npm)" >&2; exit 1; }
    (cd "$dir" && npm ci --no-audit --no-fund --loglevel=error)
    installed
    ;;
  --installed)
    installed && command -v node >/dev/null
    ;;
  ""|-h|--help)
    sed -n '2,9p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'
    [[ -n "${1:-}" ]]
    ;;
  *)
    installed || { echo "validator.sh: not installed; run: bash scripts/validator.sh --install" >&2; exit 1; }
    rc=0
    for f in "$@"; do
      node "$dir/validate.mjs" "$f" || rc=1
    done
    exit $rc
    ;;
esac

#!/usr/bin/env bash
# Regenerates the reference states of the regression tests, on purpose, after a change that
# is meant to change results. Review `git diff tests/reference` before committing.
#   scripts/refresh-references.sh [build-dir]     (default: build/ci)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/ci}
pliant="$build/bin/pliant"
[ -x "$pliant" ] || { echo "error: $pliant not built" >&2; exit 2; }
# name scene steps: keep in step with pliant_add_scene_regression() calls in tests/CMakeLists.txt
while read -r name scene steps _tolerance; do
  [ -n "$name" ] || continue
  "$pliant" run "$scene" --steps "$steps" --quiet --dump-state "tests/reference/$name.json"
  echo "refreshed tests/reference/$name.json ($scene, $steps steps)"
done < tests/reference/scenes.txt
"$pliant" components --markdown > docs/components.md
echo "refreshed docs/components.md"

#!/usr/bin/env bash
# Installs what Pliant needs, builds it (release preset), and runs the main job on the
# bundled scene.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake --preset release >/dev/null
cmake --build --preset release -j "$(nproc)"
exec build/release/bin/pliant run scenes/engine/oscillators.xml --steps 2000 --timers \
  --dump-state build/release/oscillators_state.json

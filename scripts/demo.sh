#!/usr/bin/env bash
# Installs what Pliant needs, builds it (release preset), and runs the main job: the paper's
# task (scenes/paper/inverse_cylinder.xml): a soft cylinder (E = 7489 Pa, nu = 0.05) deformed by
# three fingertip forces so that three points of its rim follow a trajectory; FEM loop 50 Hz,
# QP loop 600 Hz, 4 s of simulated time. Outputs go to build/release/demo/: the per-step CSV
# (targets, effector positions, lambda, delta, QP residual, linearisation error) and snapshots.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
bash scripts/install-deps.sh
cmake --preset release >/dev/null
cmake --build --preset release -j "$(nproc)"
mkdir -p build/release/demo
cd build/release/demo
"$root/build/release/bin/pliant" run "$root/scenes/paper/inverse_cylinder.xml" --until 4 --timers
echo "demo: wrote $(pwd)/inverse_cylinder.csv and $(pwd)/inverse_cylinder_snapshots/"

#!/usr/bin/env bash
# Installs what Pliant needs, builds it, and runs the whole test suite: the `ci` preset
# (optimised, assertions on), then the AddressSanitizer + UBSan build of the engine, then a
# short libFuzzer run on the scene loader and the PLY reader. `.ci/run` calls exactly this.
#   scripts/test.sh            everything
#   PLIANT_SKIP_ASAN=1 / PLIANT_SKIP_FUZZ=1 to leave a stage out locally
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
jobs=$(nproc)

echo "== ci: configure, build, test"
cmake --preset ci >/dev/null
cmake --build --preset ci -j "$jobs"
# PLIANT_SLOW_TESTS=1: also the calibrations of the three CalculiX example recordings (~5 min).
PLIANT_SLOW_TESTS=1 ctest --preset ci -j "$jobs" --label-exclude bench
ctest --preset ci -L bench  # benchmarks run once, briefly, so they cannot rot

if [ -z "${PLIANT_SKIP_ASAN:-}" ]; then
  echo "== asan: the engine, the example plugin and the runner under AddressSanitizer + UBSan"
  cmake --preset asan >/dev/null
  cmake --build --preset asan -j "$jobs" --target pliant pliant_example testplugin_good \
    testplugin_bad_api testplugin_no_entry core_field_test core_scene_loader_test \
    core_animation_loop_test core_plugin_test core_state_io_test runner_test \
    example_harmonic_oscillator_test
  # (the snapshot test renders through Mesa's llvmpipe, which is not ours to sanitise)
  ctest --preset asan -j "$jobs" -R '^(core_|runner_test\.|HarmonicOscillatorTest\.)' \
    -E 'SnapshotsThroughTheRenderPlugin'
fi

if [ -z "${PLIANT_SKIP_FUZZ:-}" ]; then
  echo "== fuzz: scene loader 60 s, recording PLY reader 30 s"
  cmake --preset fuzz >/dev/null
  cmake --build --preset fuzz --target scene_loader_fuzz ply_reader_fuzz
  mkdir -p build/fuzz/corpus build/fuzz/corpus_ply
  build/fuzz/bin/scene_loader_fuzz -max_total_time=60 -max_len=4096 -timeout=10 \
    -rss_limit_mb=2048 build/fuzz/corpus tests/fuzz/corpus
  build/fuzz/bin/ply_reader_fuzz -max_total_time=30 -max_len=4096 -timeout=10 \
    -rss_limit_mb=2048 build/fuzz/corpus_ply tests/fuzz/corpus_ply
fi
echo "== all tests passed"

#!/usr/bin/env bash
# The whole test suite under the sanitizers, beyond the fixed subsets that scripts/test.sh (and so
# CI) runs: every test executable under AddressSanitizer + UBSan (the `asan` preset, clang), and
# every test that runs threads under ThreadSanitizer (the `tsan` preset, tests/sanitize/tsan.txt).
#   scripts/sanitize.sh          both
#   scripts/sanitize.sh asan     ASan + UBSan only
#   scripts/sanitize.sh tsan     TSan only
# Suppressions: tests/sanitize/lsan.supp and tsan.supp (third-party libraries only).
set -euo pipefail
cd "$(dirname "$0")/.."
which=${1:-both}
jobs=$(nproc)
rc=0
if [ "$which" = both ] || [ "$which" = asan ]; then
  echo "== asan: every test executable"
  cmake --preset asan >/dev/null
  cmake --build --preset asan -j "$jobs"
  ctest --preset asan -j "$jobs" --label-exclude bench -E 'SnapshotsThroughTheRenderPlugin' || rc=1
fi
if [ "$which" = both ] || [ "$which" = tsan ]; then
  echo "== tsan: every executable of tests/sanitize/tsan.txt, all of its tests"
  targets=$(grep -vE '^\s*(#|$|exclude )' tests/sanitize/tsan.txt | awk '{print $1}' | cut -d. -f1 | sort -u)
  cmake --preset tsan >/dev/null
  export TSAN_OPTIONS="suppressions=$PWD/tests/sanitize/tsan.supp"  # for the test discovery
  # shellcheck disable=SC2086
  cmake --build --preset tsan -j "$jobs" --target $targets
  ctest --preset tsan -j "$jobs" -R "^($(echo $targets | tr ' ' '|'))\." || rc=1
fi
exit $rc

#!/usr/bin/env bash
# Installs what Pliant needs, builds it, and runs the whole test suite in three builds:
#   ci     optimised with assertions (gcc): every ctest test (unit, scene, regression, slow),
#          then each benchmark once, briefly, so none can rot;
#   asan   AddressSanitizer + UBSan with libFuzzer (clang): a fixed subset of every module's
#          tests (tests/sanitize/asan.txt), then 20000 inputs of each fuzz target;
#   tsan   ThreadSanitizer (gcc): the tests that run threads (tests/sanitize/tsan.txt).
# Every stage runs even when an earlier one failed; one summary of all stages closes the run,
# and the exit code is non-zero if any stage failed. `.ci/run` calls exactly this.
#
#   PLIANT_TEST_ISOLATED=1   first copy the checkout (tracked and untracked, not ignored files)
#                            into a fresh temporary folder with nothing beside it and run there,
#                            so a test that reads a path outside the repository fails (CI sets it)
#   PLIANT_SKIP_ASAN=1, PLIANT_SKIP_TSAN=1, PLIANT_SKIP_FUZZ=1, PLIANT_SKIP_BENCH=1
#                            leave a stage out locally (CI runs them all)
#   PLIANT_FUZZ_RUNS=N       inputs per fuzz target, seed 1 (default 20000, a few seconds each;
#                            scripts/fuzz.sh for long runs)
set -uo pipefail
cd "$(dirname "$0")/.."

if [ -n "${PLIANT_TEST_ISOLATED:-}" ] && [ -z "${PLIANT_TEST_ISOLATED_COPY:-}" ]; then
  top=$(git rev-parse --show-toplevel) || { echo "test.sh: PLIANT_TEST_ISOLATED needs a git checkout"; exit 2; }
  copy="$(mktemp -d)/pliant"
  mkdir -p "$copy"
  echo "== isolated: copying the checkout to $copy (nothing beside it)"
  (cd "$top" && git ls-files -z --cached --others --exclude-standard | \
    tar --null -T - --ignore-failed-read -cf - 2>/dev/null) | tar -C "$copy" -xf -
  PLIANT_TEST_ISOLATED_COPY=1 exec bash "$copy/scripts/test.sh"
fi

bash scripts/install-deps.sh || { echo "test.sh: installing the packages failed"; exit 2; }
jobs=$(nproc)
export CTEST_OUTPUT_ON_FAILURE=1

declare -a stage_names stage_results stage_seconds
total_passed=0 total_failed=0 total_skipped=0

# record NAME STATUS SECONDS [DETAIL]
record() {
  stage_names+=("$1")
  stage_results+=("$2${4:+ ($4)}")
  stage_seconds+=("$3")
}

# run_ctest LOG ARGS...: runs ctest, adds its counts to the totals, returns its exit status.
run_ctest() {
  local log=$1; shift
  ctest "$@" 2>&1 | tee "$log"
  local rc=${PIPESTATUS[0]}
  local line passed failed total skipped
  line=$(grep -E '^[0-9]+% tests passed, [0-9]+ tests? failed out of [0-9]+' "$log" | tail -n1)
  if [ -n "$line" ]; then
    failed=$(sed -E 's/.* ([0-9]+) tests? failed out of ([0-9]+).*/\1/' <<<"$line")
    total=$(sed -E 's/.* failed out of ([0-9]+).*/\1/' <<<"$line")
    skipped=$(grep -cE '\(Skipped\)$' "$log" || true)
    passed=$((total - failed - skipped))
    total_passed=$((total_passed + passed))
    total_failed=$((total_failed + failed))
    total_skipped=$((total_skipped + skipped))
    last_counts="$passed passed, $failed failed, $skipped skipped"
  else
    last_counts="no test ran"
    [ "$rc" -eq 0 ] && rc=1
  fi
  return "$rc"
}

# stage NAME COMMAND...: runs one stage, timing it and recording its result.
stage() {
  local name=$1; shift
  echo
  echo "== $name"
  local t0=$SECONDS
  last_counts=""
  if "$@"; then
    record "$name" passed $((SECONDS - t0)) "$last_counts"
  else
    record "$name" FAILED $((SECONDS - t0)) "$last_counts"
  fi
}

skipped_stage() { record "$1" skipped 0 "$2"; }

# group PREFIX BUILD_FN "TITLE:FN:SKIP_VARIABLE"...: a build, then the stages that need it
# (each left out when the build failed or when its SKIP_VARIABLE is set).
group() {
  local prefix=$1 build=$2 spec title fn skipvar ok
  shift 2
  stage "$prefix: build" "$build"
  ok=${stage_results[-1]%% *}
  for spec in "$@"; do
    IFS=: read -r title fn skipvar <<<"$spec"
    if [ "$ok" != passed ]; then skipped_stage "$prefix: $title" "the build failed"
    elif [ -n "$skipvar" ] && [ -n "${!skipvar:-}" ]; then skipped_stage "$prefix: $title" "$skipvar"
    else stage "$prefix: $title" "$fn"; fi
  done
}

mkdir -p build/logs

# --- ci ---------------------------------------------------------------------------------------
ci_build() { cmake --preset ci >/dev/null && cmake --build --preset ci -j "$jobs"; }
# PLIANT_SLOW_TESTS=1: also the calibrations of the three CalculiX example recordings.
ci_tests() { PLIANT_SLOW_TESTS=1 run_ctest build/logs/ci.log --preset ci -j "$jobs" --label-exclude bench; }
ci_bench() { run_ctest build/logs/bench.log --preset ci -L bench; }

group ci ci_build "tests:ci_tests:" "benchmarks once:ci_bench:PLIANT_SKIP_BENCH"

# --- asan + fuzz ------------------------------------------------------------------------------
# A list file (tests/sanitize/*.txt) names, one per line, a test executable (all its tests) or
# one test as EXECUTABLE.Suite.Test; `exclude REGEX` lines name tests left out, with the reason
# in a comment above them.
list_entries() { grep -vE '^\s*(#|$|exclude )' "$1" | awk '{print $1}'; }
list_targets() { list_entries "$1" | cut -d. -f1 | sort -u; }
list_regex() {
  echo "^($(list_entries "$1" | sed -E 's/^([^.]+)$/\1./; s/^([^.]+)\.(.+)$/\1.\2$/; s/\./\\./g' | paste -sd'|'))"
}
list_exclude() { grep -E '^exclude ' "$1" | awk '{print $2}' | paste -sd'|'; }
# sanitized_ctest PRESET LIST LOG: runs the listed executables' tests under that preset.
sanitized_ctest() {
  local exclude args=()
  exclude=$(list_exclude "$2")
  [ -n "$exclude" ] && args=(-E "$exclude")
  run_ctest "$3" --preset "$1" -j "$jobs" -R "$(list_regex "$2")" "${args[@]}"
}

# The fuzz targets, one per line of tests/fuzz/targets.txt: name, seed corpus, largest input.
fuzz_targets() { grep -vE '^\s*(#|$)' tests/fuzz/targets.txt; }

asan_build() {
  cmake --preset asan >/dev/null || return 1
  local fuzz=()
  [ -z "${PLIANT_SKIP_FUZZ:-}" ] && mapfile -t fuzz < <(fuzz_targets | awk '{print $1}')
  # shellcheck disable=SC2046
  cmake --build --preset asan -j "$jobs" --target pliant $(list_targets tests/sanitize/asan.txt) "${fuzz[@]}"
}
asan_tests() { sanitized_ctest asan tests/sanitize/asan.txt build/logs/asan.log; }
fuzz_run() {
  # A fixed seed and count of inputs, so that CI replays the same inputs on every run (a
  # time limit would make what it finds depend on the machine's speed).
  local runs=${PLIANT_FUZZ_RUNS:-20000} rc=0 name corpus max_len work log
  export LSAN_OPTIONS="suppressions=$PWD/tests/sanitize/lsan.supp:print_suppressions=0"
  while read -r name corpus max_len; do
    work=build/asan/fuzz-corpus/$name log=build/logs/fuzz-$name.log
    mkdir -p "$work" "build/asan/fuzz-artifacts/$name"
    if build/asan/bin/"$name" -seed=1 -runs="$runs" -max_total_time=120 -max_len="$max_len" -timeout=10 \
        -rss_limit_mb=2048 -artifact_prefix="build/asan/fuzz-artifacts/$name/" \
        "$work" "tests/fuzz/$corpus" >"$log" 2>&1; then
      echo "-- $name: $(grep -E '^#[0-9]+' "$log" | tail -n1)"
    else
      echo "-- $name FAILED:"; tail -n 40 "$log"
      rc=1
    fi
  done < <(fuzz_targets)
  return $rc
}

if [ -z "${PLIANT_SKIP_ASAN:-}" ]; then
  group asan asan_build "tests:asan_tests:" "fuzz:fuzz_run:PLIANT_SKIP_FUZZ"
else
  skipped_stage "asan" "PLIANT_SKIP_ASAN"
fi

# --- tsan -------------------------------------------------------------------------------------
tsan_build() {
  cmake --preset tsan >/dev/null || return 1
  # The build runs each test executable once to list its tests: with the suppressions too.
  export TSAN_OPTIONS="suppressions=$PWD/tests/sanitize/tsan.supp"
  # shellcheck disable=SC2046
  cmake --build --preset tsan -j "$jobs" --target $(list_targets tests/sanitize/tsan.txt)
}
tsan_tests() { sanitized_ctest tsan tests/sanitize/tsan.txt build/logs/tsan.log; }
if [ -z "${PLIANT_SKIP_TSAN:-}" ]; then group tsan tsan_build "tests:tsan_tests:"
else skipped_stage "tsan" "PLIANT_SKIP_TSAN"; fi

# --- summary ----------------------------------------------------------------------------------
echo
echo "== summary"
failed_stages=0
for i in "${!stage_names[@]}"; do
  printf '  %-22s %6ss  %s\n' "${stage_names[$i]}" "${stage_seconds[$i]}" "${stage_results[$i]}"
  case "${stage_results[$i]}" in FAILED*) failed_stages=$((failed_stages + 1)) ;; esac
done
echo "  whole run: ${SECONDS} s"
if [ "$failed_stages" -ne 0 ]; then echo "test.sh: $failed_stages stage(s) failed"
else echo "test.sh: every stage passed"; fi
echo "tests: $total_passed passed, $total_failed failed, $total_skipped skipped"
[ "$failed_stages" -eq 0 ]

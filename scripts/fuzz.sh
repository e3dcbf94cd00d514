#!/usr/bin/env bash
# Long libFuzzer runs of every fuzz target (tests/fuzz/targets.txt), built in the `asan` preset
# (clang, ASan + UBSan). Each target runs to RUNS executions (default 10^6) or SECONDS, whichever comes
# first, from its seed corpus in the repository plus a working corpus under build/asan/, and
# the script prints, per target, the executions, the corpus size and the coverage libFuzzer
# reports. A crash leaves its input as build/asan/fuzz-artifacts/TARGET/crash-*: make it a
# regression test. scripts/test.sh runs each target for a few seconds only.
#   scripts/fuzz.sh [RUNS] [SECONDS]
set -uo pipefail
cd "$(dirname "$0")/.."
runs=${1:-1000000}
seconds=${2:-3600}
mapfile -t lines < <(grep -vE '^\s*(#|$)' tests/fuzz/targets.txt)
names=()
for l in "${lines[@]}"; do names+=("$(awk '{print $1}' <<<"$l")"); done
cmake --preset asan >/dev/null || exit 2
cmake --build --preset asan -j "$(nproc)" --target "${names[@]}" || exit 2
mkdir -p build/logs
export LSAN_OPTIONS="suppressions=$PWD/tests/sanitize/lsan.supp:print_suppressions=0"
rc=0
printf '%-22s %12s %8s %8s %8s  %s\n' target executions corpus cov ft result
for l in "${lines[@]}"; do
  read -r name corpus max_len <<<"$l"
  work=build/asan/fuzz-corpus/$name art=build/asan/fuzz-artifacts/$name/
  mkdir -p "$work" "$art"
  log=build/logs/fuzz-$name.log
  if build/asan/bin/"$name" -runs="$runs" -max_total_time="$seconds" -max_len="$max_len" \
      -timeout=10 -rss_limit_mb=2048 -artifact_prefix="$art" -print_final_stats=1 \
      "$work" "tests/fuzz/$corpus" >"$log" 2>&1; then
    result=ok
  else
    result="FAILED (see $log)"; rc=1
  fi
  done_line=$(grep -E '^#[0-9]+' "$log" | tail -n1)
  execs=$(sed -nE 's/^stat::number_of_executed_units: *([0-9]+)/\1/p' "$log" | tail -n1)
  cov=$(sed -nE 's/.* cov: ([0-9]+).*/\1/p' <<<"$done_line")
  ft=$(sed -nE 's/.* ft: ([0-9]+).*/\1/p' <<<"$done_line")
  corp=$(sed -nE 's/.* corp: ([0-9]+)\/.*/\1/p' <<<"$done_line")
  printf '%-22s %12s %8s %8s %8s  %s\n' "$name" "${execs:-?}" "${corp:-?}" "${cov:-?}" "${ft:-?}" "$result"
done
exit $rc

#!/usr/bin/env bash
# Runs one libFuzzer target of tests/fuzz for a while and says what it found (README.md).
#
#   tests/fuzz/run.sh TARGET SECONDS     fuzz for SECONDS on a fresh copy of the seed corpus
#   tests/fuzz/run.sh TARGET FILE...     run the target once on each FILE (reproduce a crash)
#
# TARGET: mcap_reader | calibration_data | unit_calibration | lab_config.
# Builds build-fuzz/ first when needed (configured with clang-14 and the sanitizers, as in
# README.md). The committed corpus tests/fuzz/corpus/TARGET/ and the regression inputs
# tests/fuzz/regressions/TARGET/ are copied to build-fuzz/fuzz-runs/TARGET-<time>/corpus/,
# which the fuzzer grows; the committed folders are never written. Crash, leak, timeout and
# out-of-memory inputs go to build-fuzz/fuzz-runs/TARGET-<time>/artifacts/.
# Environment: LVT_FUZZ_BUILD (build folder, default <repo>/build-fuzz), LVT_FUZZ_NICE (nice
# level, default 10), LVT_FUZZ_ARGS (more libFuzzer flags, e.g. "-jobs=2").
set -euo pipefail

usage() {
  sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//'
  exit 2
}
[[ $# -ge 2 ]] || usage
target=$1
shift
case "$target" in
  mcap_reader | calibration_data | unit_calibration | lab_config) ;;
  *) echo "run.sh: unknown target '$target'" >&2; usage ;;
esac

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
repo=$(cd "$here/../.." && pwd)
build=${LVT_FUZZ_BUILD:-$repo/build-fuzz}
nice_level=${LVT_FUZZ_NICE:-10}
flags="-fsanitize=fuzzer-no-link,address,undefined"

# ---- build (ninja does nothing when the target is up to date) ----
if [[ ! -f "$build/build.ninja" ]]; then
  echo "== configuring $build (clang-14, $flags)"
  CC=clang-14 CXX=clang++-14 nice -n "$nice_level" cmake -S "$repo" -B "$build" -G Ninja \
    -DLVT_FUZZ=ON -DLVT_BUILD_TESTS=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    "-DCMAKE_C_FLAGS=$flags" "-DCMAKE_CXX_FLAGS=$flags" >/dev/null
fi
nice -n "$nice_level" cmake --build "$build" --target "fuzz_$target" -- -j2 | grep -v '^ninja: no work to do' || true
exe=$build/fuzz/fuzz_$target
[[ -x "$exe" ]] || { echo "run.sh: $exe was not built" >&2; exit 1; }

# Stop at the first sanitizer report of any kind (UBSan reports are recoverable by default).
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
dict=$here/dict/$target.dict
dict_flag=()
[[ -f "$dict" ]] && dict_flag=("-dict=$dict")

# ---- reproduce: run.sh TARGET FILE... ----
if [[ ! "$1" =~ ^[0-9]+$ ]]; then
  exec nice -n "$nice_level" "$exe" -rss_limit_mb=2048 -timeout=10 "$@"
fi
seconds=$1

# ---- fuzz ----
run=$build/fuzz-runs/$target-$(date +%Y%m%d-%H%M%S)
mkdir -p "$run/corpus" "$run/artifacts"
for seeds in "$here/corpus/$target" "$here/regressions/$target"; do
  if [[ -d "$seeds" ]]; then
    find "$seeds" -maxdepth 1 -type f ! -name 'README*' -exec cp {} "$run/corpus/" \;
  fi
done
seed_count=$(find "$run/corpus" -type f | wc -l)
echo "== fuzz_$target for ${seconds}s on a copy of $seed_count seed file(s): $run"
started=$(date +%s)
set +e
# shellcheck disable=SC2086
nice -n "$nice_level" "$exe" "$run/corpus" "${dict_flag[@]}" \
  -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 \
  -artifact_prefix="$run/artifacts/" ${LVT_FUZZ_ARGS:-} >"$run/fuzz.log" 2>&1
rc=$?
set -e
elapsed=$(($(date +%s) - started))

# ---- report ----
last_status=$(grep -E '^#[0-9]+.*cov: [0-9]+ ft: [0-9]+' "$run/fuzz.log" | tail -n 1 || true)
stat() { grep -E "^stat::$1:" "$run/fuzz.log" | tail -n 1 | awk '{print $2}'; }
cov=$(sed -nE 's/.*cov: ([0-9]+).*/\1/p' <<<"$last_status")
ft=$(sed -nE 's/.*ft: ([0-9]+).*/\1/p' <<<"$last_status")
corpus_units=$(sed -nE 's/.*corp: ([0-9]+\/[0-9]+[a-zA-Z]*).*/\1/p' <<<"$last_status")
echo "target:      fuzz_$target"
echo "seconds:     $elapsed of $seconds (less when it stopped at a finding)"
echo "executions:  $(stat number_of_executed_units)"
echo "exec/s:      $(stat average_exec_per_sec)"
echo "cov:         ${cov:-?}"
echo "ft:          ${ft:-?}"
echo "corpus:      ${corpus_units:-?} (units/bytes, in $run/corpus)"
echo "peak RSS:    $(stat peak_rss_mb) MB"
echo "last status: ${last_status:-none}"
mapfile -t found < <(find "$run/artifacts" -type f | sort)
if [[ ${#found[@]} -eq 0 ]]; then
  echo "crashes:     none"
else
  echo "crashes:     ${#found[@]} file(s):"
  printf '  %s\n' "${found[@]}"
  grep -E '^(==[0-9]+==ERROR|SUMMARY|.*runtime error)' "$run/fuzz.log" | head -n 5 | sed 's/^/  /'
fi
echo "log:         $run/fuzz.log"
# libFuzzer exits 0 when the time ran out without a finding.
exit "$rc"

#!/usr/bin/env bash
# make fuzz: runs every libFuzzer target of a CASCADE_FUZZ build for N seconds over its corpus
# (the seeds of fuzz_seeds, the regression inputs of fuzz/regressions, and what earlier runs
# found, kept under BUILD/corpus), prints executions and coverage per target, and exits non-zero
# when a target found a crash, a leak, undefined behaviour or an escaped exception. The input
# that did it is left under BUILD/findings/TARGET/.
#
#   fuzz/run.sh BUILD_DIR SECONDS [TARGET...]
#   FUZZ_RUNS=1000000 FUZZ_PARALLEL=2 fuzz/run.sh BUILD_DIR 0   (a number of executions instead)
set -uo pipefail
build=$1
seconds=$2
shift 2
here=$(cd "$(dirname "$0")" && pwd)
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  targets=(template_db config mesh bop_scene frame_folder results_csv models_info pyramid_db
    inspection_tree edgelet_codebook)
fi

rm -rf "$build/seeds"
"$build/fuzz/fuzz_seeds" "$build/seeds" || exit 1

export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:allocator_may_return_null=1
export LSAN_OPTIONS=suppressions=$here/lsan.supp:print_suppressions=0
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
export OMP_NUM_THREADS=1
# One target: FUZZ_RUNS executions when set (e.g. 1000000), else SECONDS of fuzzing.
fuzz_one() {
  local t=$1
  local corpus="$build/corpus/$t" findings="$build/findings/$t"
  mkdir -p "$corpus" "$findings"
  local dirs=("$corpus" "$build/seeds/$t")
  [ -d "$here/regressions/$t" ] && dirs+=("$here/regressions/$t")
  local limit=(-max_total_time="$seconds")
  [ -n "${FUZZ_RUNS:-}" ] && limit=(-runs="$FUZZ_RUNS")
  local max_len=262144
  [ "$t" = config ] && max_len=4096
  local log="$build/findings/$t.log"
  "$build/fuzz/fuzz_$t" "${limit[@]}" -print_final_stats=1 -rss_limit_mb=2560 -timeout=20 \
    -max_len=$max_len -artifact_prefix="$findings/" "${dirs[@]}" >"$log" 2>&1
  local rc=$?
  local execs rate cov time result
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
  rate=$(grep -o 'stat::average_exec_per_sec: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*')
  if [ $rc -eq 0 ]; then
    result=clean
  else
    result="FINDING (exit $rc; $log, input under $findings/)"
  fi
  printf '%-14s %12s %8s %8s %s\n' "$t" "${execs:-?}" "${rate:-?}" "${cov:-?}" "$result"
  return $rc
}
export -f fuzz_one
export build seconds here

# FUZZ_PARALLEL targets at a time (default 1), each on one core.
printf '%-14s %12s %8s %8s %s\n' target executions exec/s cov result
printf '%s\n' "${targets[@]}" | xargs -P "${FUZZ_PARALLEL:-1}" -I{} bash -c 'fuzz_one {}'

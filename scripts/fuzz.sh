#!/usr/bin/env bash
# Time-boxed fuzzing of every parser (issue 8 item 3; docs/robustness.md).
#
#   scripts/fuzz.sh [-t SECONDS] [-k] [TARGET...]
#
# Configures build-fuzz with clang (libFuzzer + ASan + UBSan), builds the fuzz targets, runs
# each for SECONDS (default 60, env FUZZ_SECONDS) starting from tests/fuzz/corpus/<name>/,
# and exits non-zero if any target crashed, leaked, timed out or ran out of memory.
# TARGET names are fuzz_nifti, fuzz_segy, ... (default: all; see build-fuzz/fuzz_targets.txt).
# -k: keep fuzzing past undefined behaviour (each distinct UBSan site is logged and still
# counts as a failure) instead of stopping at the first one with its input saved.
# New interesting inputs go to build-fuzz/fuzz-corpus/<name>/ (never into the repository);
# crashing inputs to build-fuzz/fuzz-artifacts/<name>/, with the command to reproduce.
set -euo pipefail

root=$(cd "$(dirname "$0")/.." && pwd)
build=${FUZZ_BUILD_DIR:-$root/build-fuzz}
seconds=${FUZZ_SECONDS:-60}
keep_going=0
while getopts "t:kh" opt; do
  case $opt in
    t) seconds=$OPTARG ;;
    k) keep_going=1 ;;
    h) sed -n '2,11p' "$0"; exit 0 ;;
    *) exit 2 ;;
  esac
done
shift $((OPTIND - 1))

command -v clang++ >/dev/null || { echo "fuzz.sh: clang++ not found (libFuzzer needs clang)" >&2; exit 2; }

# RelWithDebInfo: fast enough to fuzz, symbols for the sanitizer reports. GUI and benchmarks
# are not needed and cost minutes to build.
CC=clang CXX=clang++ cmake -S "$root" -B "$build" -G Ninja \
  -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DSURFWRAP_FUZZ=ON -DSURFWRAP_BUILD_GUI=OFF -DSURFWRAP_BUILD_BENCH=OFF -DSURFWRAP_SANITIZE=OFF >/dev/null
# -k 0: one target failing to build (a parser mid-edit) must not stop the others; a target
# that did not build counts as a failure below.
if ! cmake --build "$build" --target surfwrap_fuzzers -j "${FUZZ_BUILD_JOBS:-2}" -- -k 0; then
  echo "fuzz.sh: some fuzz targets failed to build; running the ones that did" >&2
fi

if [ $# -gt 0 ]; then
  targets=("$@")
else
  mapfile -t targets < "$build/fuzz_targets.txt"
fi

# Fuzz inputs bigger than this rarely find more and slow every execution down; SEG-Y and
# VDB seeds need more room (3600-byte file header, VDB tree masks).
max_len_for() {
  case $1 in
    fuzz_segy | fuzz_vdb) echo 32768 ;;
    *) echo 8192 ;;
  esac
}
# OpenVDB allocates whatever a (corrupt) 32-bit metadata length says before noticing the
# file is short, up to 4 GB; vdb.cpp turns the failure into a ResourceError, but under
# libFuzzer's default 2 GB limits it is reported as an out-of-memory crash.
limits_for() {
  case $1 in
    fuzz_vdb) echo "-rss_limit_mb=6144 -malloc_limit_mb=4200 -timeout=30" ;;
    *) echo "-rss_limit_mb=2048 -timeout=10" ;;
  esac
}

export ASAN_OPTIONS=${ASAN_OPTIONS:-abort_on_error=1:detect_leaks=1:allocator_may_return_null=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$root/tests/fuzz/lsan.supp:print_suppressions=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=$((1 - keep_going))}

failed=()
for t in "${targets[@]}"; do
  exe="$build/tests/fuzz/$t"
  [ -x "$exe" ] || { echo "fuzz.sh: $t was not built" >&2; failed+=("$t(not built)"); continue; }
  name=${t#fuzz_}
  corpus="$build/fuzz-corpus/$name"
  artifacts="$build/fuzz-artifacts/$name/"
  mkdir -p "$corpus" "$artifacts"
  seeds=()
  [ -d "$root/tests/fuzz/corpus/$name" ] && seeds=("$root/tests/fuzz/corpus/$name")
  log="$build/fuzz-artifacts/$name.log"
  echo "== $t: ${seconds}s (log $log)"
  # -timeout: one input taking 10 s is a hang; -rss_limit_mb: a parser needing 2 GB for a
  # few-KB input is a bug (headers must be checked before allocating).
  # VTK- and OpenVDB-internal leaks are suppressed by function name, which needs full malloc stacks.
  asan=$ASAN_OPTIONS
  case $t in fuzz_mesh_vtp | fuzz_vdb) asan="$asan:fast_unwind_on_malloc=0" ;; esac
  set +e
  # shellcheck disable=SC2046 # limits_for prints separate options
  ASAN_OPTIONS=$asan "$exe" "$corpus" "${seeds[@]}" -max_total_time="$seconds" $(limits_for "$t") \
    -max_len="$(max_len_for "$t")" -print_final_stats=1 \
    -artifact_prefix="$artifacts" >"$log" 2>&1
  rc=$?
  set -e
  ub=$(grep -c "runtime error:" "$log" || true)
  if [ $rc -eq 0 ] && [ "$ub" -gt 0 ]; then
    echo "   FAILED: $ub undefined-behaviour site(s):"
    grep "runtime error:" "$log" | sort -u | head -8 | sed 's/^/   /'
    failed+=("$t")
  elif [ $rc -ne 0 ]; then
    echo "   FAILED (exit $rc):"
    grep -E "ERROR: (AddressSanitizer|libFuzzer|LeakSanitizer)|runtime error|SUMMARY|untyped exception|Test unit written" "$log" | head -8 | sed 's/^/   /'
    echo "   reproduce: $exe <artifact>   (artifacts in $artifacts)"
    failed+=("$t")
  else
    grep -E "stat::number_of_executed_units|stat::new_units_added" "$log" | tr '\n' ' ' | sed 's/^/   /'
    echo
  fi
done

if [ ${#failed[@]} -gt 0 ]; then
  echo "fuzz.sh: crashes in: ${failed[*]}" >&2
  exit 1
fi
echo "fuzz.sh: ${#targets[@]} targets, ${seconds}s each, no crash"

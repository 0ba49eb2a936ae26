#!/usr/bin/env bash
# The WHOLE test suite under AddressSanitizer + UBSan (issue 8 item 5): configures the
# debug-asan preset with the GUI (build-asan/), builds everything, runs every label. The
# GUI suite runs under xvfb-run like scripts/test.sh. Exit status: non-zero if any test
# failed. Tests take about 20 min on this 2-core machine (13 Dec: io/cli/drape 13 min,
# gui 4 min, core/painter/deform 1-2 min), plus the build; see docs/robustness.md.
#
#   scripts/asan-all.sh            # configure, build, run all
#   scripts/asan-all.sh -n         # no build (reuse build-asan as it is)
#   ASAN_JOBS=1 scripts/asan-all.sh
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
build=build-asan
jobs=${ASAN_JOBS:-$(nproc)}
do_build=1
[[ ${1:-} == -n ]] && do_build=0

if ((do_build)); then
  t0=$SECONDS
  cmake --preset debug-asan -DSURFWRAP_BUILD_GUI=ON >/dev/null
  cmake --build "$build" -j"$jobs"  # all: libraries, surfwrap, surfwrap-gui, every *_tests
  echo "asan-all: build $((SECONDS - t0)) s"
fi

# LSAN_OPTIONS takes one suppression file: VTK's and OpenVDB's own leaks (the fuzz
# targets' list) plus the GUI's third-party ones (X11/Mesa via VTK, libdbus).
supp=$root/$build/lsan-all.supp
cat tests/fuzz/lsan.supp tests/asan/lsan-gui.supp >"$supp"
export LSAN_OPTIONS=suppressions=$supp:print_suppressions=0
export UBSAN_OPTIONS=print_stacktrace=1
status=0

# Non-GUI suites. Full malloc stacks (fast_unwind_on_malloc=0): Debian's VTK and OpenVDB
# have no frame pointers, and the suppressions name functions deep in their stacks.
# Under xvfb-run too: ctest lists gui_tests' tests (PRE_TEST discovery) whatever -L says.
t0=$SECONDS
xvfb-run -a -s "-screen 0 1600x1000x24" env ASAN_OPTIONS=fast_unwind_on_malloc=0 \
  ctest --test-dir "$build" -L "core|painter|deform|io|cli|drape" -j2 --timeout 900 --output-on-failure ||
  status=1
echo "asan-all: core painter deform io cli drape $((SECONDS - t0)) s"

# GUI suite, with ASan's default fast unwinder: the slow one deadlocks in Mesa's llvmpipe
# (LLVM's JIT allocates while holding libgcc's unwinder lock; ASan's unwind waits for it).
# Mesa's driver is preloaded so it stays mapped until exit: Qt closes the X display at
# exit, which dlclose()s the driver, and two blocks only its globals pointed to would be
# reported as leaks in a library that is gone (no name to suppress them by). libasan
# must stay first in the link order, so it is preloaded first (preloading the driver
# alone broke std::thread in the test processes); ctest carries the preload too (it exits
# clean under it). Xvfb itself starts without.
t0=$SECONDS
# (awk reads all of ldd's output: an early exit would SIGPIPE ldd, and pipefail would stop here)
asan=$(ldd "$build/tests/gui_tests" | awk '/libasan/ && !found {print $3; found = 1}')
dri=$(ls /usr/lib/*/dri/swrast_dri.so 2>/dev/null | head -n1 || true)
preload=
[[ -n $asan && -n $dri ]] && preload="$asan $dri"
xvfb-run -a -s "-screen 0 1600x1000x24" \
  env ${preload:+LD_PRELOAD="$preload"} \
  ctest --test-dir "$build" -L gui --timeout 900 --output-on-failure ||
  status=1
echo "asan-all: gui $((SECONDS - t0)) s"

((status == 0)) && echo "asan-all: every suite passed under ASan + UBSan" || echo "asan-all: FAILURES (see above)"
exit $status

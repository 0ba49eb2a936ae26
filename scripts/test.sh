#!/usr/bin/env bash
# Command 2 of the README: install what is missing, build, run every test with ctest.
# GUI tests need an X server: the whole run is under xvfb-run.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/deps.sh
scripts/build.sh
cd build
# deps.sh installed mricron-data and python3-segyio: tests needing them must run, not skip.
export SURFWRAP_REQUIRE_FIXTURES=1
xvfb-run -a -s "-screen 0 1600x1000x24" ctest --output-on-failure -j2 --timeout 900 "$@"

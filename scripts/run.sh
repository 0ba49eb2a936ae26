#!/usr/bin/env bash
# Command 1 of the README: install what is missing, build, start the app on its demo data.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/deps.sh
scripts/build.sh
if [ -z "${DISPLAY:-}" ] && [ -z "${WAYLAND_DISPLAY:-}" ]; then
  echo "no display found: starting under xvfb-run (pass --screenshot FILE to capture it)"
  exec xvfb-run -a -s "-screen 0 1600x1000x24" build/app/gui/surfwrap-gui "$@"
fi
exec build/app/gui/surfwrap-gui "$@"

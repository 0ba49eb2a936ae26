#!/usr/bin/env bash
# Command 1 of the README: install what is missing, build, start the app on its demo data.
#
# With a display the window opens on the demo (a synthetic seismic salt dome). Without one
# (a server, a container, CI) a window nobody can see would just hang, so the demo is
# opened under xvfb-run, wrapped once (--run), captured to build/demo-screenshot.png and
# the app exits; any arguments are passed on (e.g. --demo mr-phantom, --screenshot FILE).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/deps.sh
scripts/build.sh
gui=build/app/gui/surfwrap-gui
if [ -z "${DISPLAY:-}" ] && [ -z "${WAYLAND_DISPLAY:-}" ]; then
  args=("$@")
  shot=build/demo-screenshot.png
  case " $* " in
    *" --screenshot "* | *" --screenshot="*) shot="" ;;  # the caller chose a file
    *) args+=(--run --screenshot "$shot") ;;
  esac
  echo "no display found: running the demo under xvfb-run"
  xvfb-run -a -s "-screen 0 1600x1000x24" "$gui" "${args[@]}"
  [ -n "$shot" ] && echo "the demo, wrapped: $(pwd)/$shot"
  exit 0
fi
exec "$gui" "$@"

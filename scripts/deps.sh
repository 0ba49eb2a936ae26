#!/usr/bin/env bash
# Installs the Debian 12 packages Surface Wrapping needs, if any is missing.
set -euo pipefail
PKGS=(build-essential cmake ninja-build pkg-config ccache
      qt6-base-dev qt6-base-dev-tools libqt6opengl6-dev libxkbcommon-dev
      libvtk9-dev libopenvdb-dev libboost-iostreams-dev libglm-dev libtbb-dev zlib1g-dev
      libsegyio-dev python3-segyio libgdcm-dev
      libgtest-dev libgmock-dev libbenchmark-dev
      xvfb xauth mricron-data locales)
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "installing: ${missing[*]}"
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO=sudo
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

#!/usr/bin/env bash
# Install the Debian packages shapegrasp needs beyond Python wheels:
# Mesa's EGL and OSMesa for MuJoCo's offscreen rendering (no GPU needed),
# libusb for pyrealsense2, Xvfb and xdotool for the setup window's GUI test, and
# libfreenect (headers to build its Python binding; fakenect to test it).
# Does nothing when they are present; needs root (or sudo) otherwise.
set -euo pipefail
packages=(libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1 libosmesa6 libusb-1.0-0 xvfb xdotool libfreenect-dev libfreenect-bin)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
if ! command -v apt-get >/dev/null 2>&1; then
  echo "system-deps: not a Debian system; install EGL/OSMesa (Mesa) for offscreen rendering: ${missing[*]}" >&2
  exit 0
fi
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
echo "system-deps: installing ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"

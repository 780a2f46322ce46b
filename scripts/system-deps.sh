#!/usr/bin/env bash
# Debian libraries the PyPI wheels load at run time but do not ship.
# Installs only what is missing; needs root (or sudo) only when something is missing.
set -euo pipefail

# shared object the wheels need -> Debian package that provides it
declare -A NEEDED=(
  [libusb-1.0.so.0]=libusb-1.0-0   # open3d
)

missing=()
for lib in "${!NEEDED[@]}"; do
  if ! ldconfig -p | grep -q "$lib"; then
    missing+=("${NEEDED[$lib]}")
  fi
done
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

echo "setup: installing Debian packages: ${missing[*]}"
if [ "$(id -u)" -eq 0 ]; then
  SUDO=""
elif command -v sudo >/dev/null 2>&1; then
  SUDO="sudo"
else
  echo "setup: need root to install ${missing[*]}; run: apt-get install ${missing[*]}" >&2
  exit 1
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null

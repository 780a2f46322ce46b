#!/usr/bin/env bash
# Builds the interfaces package (interfaces/) with plain CMake into a Python venv prefix,
# the way colcon would on a ROS install: `scripts/build-interfaces.sh .venv`.
set -euo pipefail

venv=$(cd "$1" && pwd)
here=$(cd "$(dirname "$0")/.." && pwd)
build="$venv/build/pioneer_push_predictor_interfaces"
mkdir -p "$build"

export PATH="$venv/bin:$PATH"
log="$build/build.log"
{
  cmake -S "$here/interfaces" -B "$build" \
    -DCMAKE_BUILD_TYPE=Release \
    -DCMAKE_PREFIX_PATH="$venv" \
    -DCMAKE_INSTALL_PREFIX="$venv" \
    -DPython3_EXECUTABLE="$venv/bin/python" \
    -DBUILD_TESTING=OFF &&
  cmake --build "$build" -j "$(nproc)" &&
  cmake --install "$build"
} >"$log" 2>&1 || {
  tail -n 40 "$log" >&2
  echo "setup: building the interfaces failed; full log: $log" >&2
  exit 1
}
"$venv/bin/python" -c "from pioneer_push_predictor_interfaces.srv import PredictPush, ResetWorld" || {
  echo "setup: the interfaces built but do not import from $venv" >&2
  exit 1
}

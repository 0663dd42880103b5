#!/usr/bin/env bash
# Installs dsf's Debian packages (only those missing) and builds it with CMake
# into build/ (Release): every target, or only the targets named (and what
# they link). Idempotent: a second run only rebuilds what changed.
#
#   tools/setup.sh            # install + configure + build everything
#   tools/setup.sh dsf        # ... build only the dsf binary (the main job)
#   BUILD_DIR=out JOBS=1 tools/setup.sh
set -euo pipefail
cd "$(dirname "$0")/.."

# every dependency is a Debian package (docs/design.md §11); keep this list true
packages=(
  cmake g++ make pkg-config
  libtomlplusplus-dev libcli11-dev nlohmann-json3-dev
  libcdd-dev libglpk-dev
  libmujoco-dev libqhull-dev
  libtorch-dev libopenblas-dev
  libgtest-dev libbenchmark-dev
  python3-matplotlib
  libopenmpi-dev openmpi-bin
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" \
    || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  sudo_cmd=()
  [ "$(id -u)" -ne 0 ] && sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq "${missing[@]}"
fi

build_dir="${BUILD_DIR:-build}"
jobs="${JOBS:-$(nproc)}"
cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_EXPORT_COMPILE_COMMANDS=ON
targets=()
if (($#)); then targets=(--target "$@"); fi
cmake --build "$build_dir" -j "$jobs" "${targets[@]}"

#!/usr/bin/env bash
# Installs dsf's Debian packages (only those missing) and builds it with CMake
# into build/ (Release): every target, or only the targets named (and what
# they link). Idempotent: a second run only rebuilds what changed.
#
#   tools/setup.sh            # install + configure + build everything,
#                             # the Python package and its venv included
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

# The Python package (docs/design.md §12), when everything is built: a venv
# of the python3 on PATH (a pyenv Python here; Debian's /usr/bin/python3
# keeps drawing the figures with apt's matplotlib) in $build_dir/venv, with
# the pinned python/requirements.txt from PyPI (pip skips what is there).
python_args=()
if ((!$#)); then
  venv="$build_dir/venv"
  if ! "$venv/bin/python" -c "import sys" 2>/dev/null; then
    echo "setup: creating the Python venv $venv ($(command -v python3))"
    python3 -m venv --clear "$venv"
  fi
  "$venv/bin/python" -m pip install -q --disable-pip-version-check \
    -r python/requirements.txt
  python_args=(-DDSF_BUILD_PYTHON=ON
    "-DPython_EXECUTABLE=$(cd "$venv/bin" && pwd)/python"
    "-Dpybind11_DIR=$("$venv/bin/python" -m pybind11 --cmakedir)")
fi
cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_EXPORT_COMPILE_COMMANDS=ON "${python_args[@]}"
targets=()
if (($#)); then targets=(--target "$@"); fi
cmake --build "$build_dir" -j "$jobs" "${targets[@]}"

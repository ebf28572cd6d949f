#!/usr/bin/env bash
# Installs the Debian 12 packages numfrac builds and tests with, skipping those already installed.
# Needs root (or sudo) only when something is missing.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config
  libopenmpi-dev openmpi-bin
  libeigen3-dev libhdf5-openmpi-dev libmetis-dev
  libtrilinos-zoltan-dev  # the distributed repartitioner (partition/repartition.cpp)
  libptscotch-dev  # the second distributed repartitioner (partition/scotch_repartition.cpp)
  libtomlplusplus-dev libcli11-dev librandom123-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  python3 python3-numpy python3-h5py python3-matplotlib
  libgdal-dev gdal-bin python3-gdal  # raster geometry (io/raster_reader), its tests and scenes/data scripts
  clang-format  # tools/format-check.sh
  slurm-wlm munge  # tools/slurm-local.sh: the one-node Slurm the batch tests (tests/batch) submit to
)

# `install-deps.sh --fuzz` adds what the fuzz preset builds with (clang 14 with libFuzzer, LLVM's OpenMP).
if [ "${1:-}" = "--fuzz" ]; then
  packages+=(clang libomp-dev)
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "numfrac: all build dependencies are installed"
  exit 0
fi

echo "numfrac: installing ${missing[*]}"
sudo_cmd=()
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "numfrac: need root (or sudo) to install: ${missing[*]}" >&2; exit 1; }
  sudo_cmd=(sudo)
fi
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -q
"${sudo_cmd[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"

#!/usr/bin/env bash
# One command from a fresh Debian 12 machine to the full test suite: installs what is missing, builds every
# target (Release) and runs all tests with ctest.
set -euo pipefail
cd "$(dirname "$0")/.."

bash tools/install-deps.sh
cmake --preset release -G Ninja
cmake --build --preset release
# MPI tests (a later issue) run as root here; Open MPI refuses that unless told it is intended.
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
ctest --preset release --parallel 2 "$@"

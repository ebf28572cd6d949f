#!/usr/bin/env bash
# One command from a fresh Debian 12 machine to the full test suite: installs what is missing, builds every
# target (Release) and runs all tests with ctest.
# Under CI (which sets CI=true) it uses the ci preset: the same Release build in build/ci, with warnings as
# errors. Elsewhere it uses the release preset, so a compiler with a new warning does not stop a user.
set -euo pipefail
cd "$(dirname "$0")/.."

preset=release
if [ "${CI:-}" = "true" ]; then
  preset=ci
fi

bash tools/install-deps.sh
cmake --preset "$preset" -G Ninja
cmake --build --preset "$preset"
# MPI tests (a later issue) run as root here; Open MPI refuses that unless told it is intended.
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
ctest --preset "$preset" --parallel 2 "$@"

#!/usr/bin/env bash
# One command from a fresh Debian 12 machine to the full test suite: installs what is missing, builds every
# target (Release) and runs all tests with ctest.
# Under CI (which sets CI=true) it uses the ci preset: the same Release build in build/ci, with warnings as
# errors, and then runs the reader tests under the sanitizers (below). Elsewhere it uses the release preset, so
# a compiler with a new warning does not stop a user.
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

# Under CI, the fast part of the sanitizer build (docs/reliability.md): every reader test (scenes, bad scenes,
# particle files, snapshots, disk full) under AddressSanitizer + UndefinedBehaviorSanitizer. About 4 minutes
# of building on 2 cores and half a second of tests.
if [ "${CI:-}" = "true" ]; then
  cmake --preset asan -G Ninja
  cmake --build --preset asan --target numfrac_reader_tests
  ASAN_OPTIONS=halt_on_error=1:detect_leaks=1:detect_stack_use_after_return=1 \
    UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 build/asan/tests/numfrac_reader_tests
fi

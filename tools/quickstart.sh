#!/usr/bin/env bash
# One command from a fresh Debian 12 machine to a finished default run: installs what is missing, builds
# numfrac (Release) and runs scenes/default.toml, then says where the output is and how to open it.
set -euo pipefail
cd "$(dirname "$0")/.."

bash tools/install-deps.sh
cmake --preset release -G Ninja
cmake --build --preset release --target numfrac
./build/release/numfrac run scenes/default.toml --out out/default "$@"

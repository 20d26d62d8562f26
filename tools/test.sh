#!/usr/bin/env bash
# Builds mpsflow and runs every test suite (ctest labels cpu, gpu, mpi). GPU tests skip,
# visibly, where no GPU is found. Extra arguments go to ctest (e.g. -L cpu).
set -euo pipefail
cd "$(dirname "$0")/.."
[ -f build/CMakeCache.txt ] || cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build build -j "$(nproc)"
ctest --test-dir build --output-on-failure --timeout 1500 "$@"

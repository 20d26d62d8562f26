#!/usr/bin/env bash
# Builds mpsflow and runs every test suite (ctest labels cpu, gpu, mpi) with the "release"
# CMake presets (build/; output on failure, 1500 s per test: CMakePresets.json). GPU tests
# skip, visibly, where no GPU is found. Extra arguments go to ctest (e.g. -L cpu).
set -euo pipefail
cd "$(dirname "$0")/.."
[ -f build/CMakeCache.txt ] || cmake --preset release
cmake --build --preset release -j "$(nproc)"
ctest --preset release "$@"

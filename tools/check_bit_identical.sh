#!/usr/bin/env bash
# Checks that the CPU results of this tree are bit-identical to those of another commit:
# builds REF (default: the commit before the architecture refactor) in a scratch
# worktree without CUDA, runs `dambreak_small` for 200 steps on the CPU with both
# builds, and compares the step-200 snapshots dataset by dataset, byte for byte.
#   usage: tools/check_bit_identical.sh [REF] [STEPS]
set -euo pipefail
cd "$(dirname "$0")/.."
REF=${1:-de839b8}
STEPS=${2:-200}
WORK=${WORK:-/tmp/mpsflow-ref-$REF}
[ -d "$WORK" ] || git worktree add --detach "$WORK" "$REF" >/dev/null
cmake -S "$WORK" -B "$WORK/build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DMPS_ENABLE_CUDA=OFF \
  -DMPS_ENABLE_TESTS=OFF -DMPS_ENABLE_MPI=OFF >/dev/null
cmake --build "$WORK/build" -j "$(nproc)" --target mpsflow >/dev/null
[ -x build/mpsflow ] || { cmake --preset release >/dev/null && cmake --build build -j "$(nproc)" --target mpsflow >/dev/null; }
for side in ref now; do
  bin=build/mpsflow
  [ $side = ref ] && bin="$WORK/build/mpsflow"
  "$bin" run cases/dambreak_small.toml --backend cpu --threads 2 --steps "$STEPS" \
    --set output.interval=1 --out "/tmp/mpsflow-bits-$side" --overwrite --quiet
done
last=$(ls /tmp/mpsflow-bits-now/snap_*.h5 | tail -1)
PYTHON=${PYTHON:-$( [ -x /usr/bin/python3 ] && echo /usr/bin/python3 || echo python3)}  # Debian's h5py
"$PYTHON" tools/bit_identical.py "/tmp/mpsflow-bits-ref/$(basename "$last")" "$last"

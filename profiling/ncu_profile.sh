#!/usr/bin/env bash
# Nsight Compute on the neighbour kernels of the dam-break benchmark (clocks as found:
# --clock-control none). Writes OUT/ncu_*.txt.
#   usage: profiling/ncu_profile.sh [BUILD_DIR] [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
out=${2:-${OUT:-profiling}}
mkdir -p "$out"
for kernel in warp_kernel opt2_kernel; do
  ncu --clock-control none --kernel-name regex:"$kernel" --launch-skip 20 --launch-count 3 \
    --section SpeedOfLight --section LaunchStats --section Occupancy \
    --section WarpStateStats --section MemoryWorkloadAnalysis \
    "$build/profiling/mpsflow-bench" cases/dambreak.toml --steps 5 --cpu-steps 0 \
    > "$out/ncu_$kernel.txt" 2>&1 || echo "ncu failed for $kernel (see $out/ncu_$kernel.txt)"
  grep -E "Duration|Compute \(SM\) Throughput|Memory Throughput|Achieved Occupancy|Registers Per" \
    "$out/ncu_$kernel.txt" | head -20 || true
done

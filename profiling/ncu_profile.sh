#!/usr/bin/env bash
# Nsight Compute on the density kernels of the dam-break benchmark (clocks as found:
# --clock-control none): the bucket-row baseline, the Verlet-list passes, the list build,
# the tile engine and the tile cut. Writes OUT/ncu_*.txt.
#   usage: profiling/ncu_profile.sh [BUILD_DIR] [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
out=${2:-${OUT:-profiling}}
mkdir -p "$out"
for pair in "thread_density:thread_kernel<mps::NumberDensityTerm" \
  "list_density:list_kernel<.*NumberDensityTerm" "list_gradient:list_kernel<.*SumGradientTerm" \
  "list_viscosity:list_kernel<.*ViscosityTerm" "list_build:build_list_by_threads_kernel" \
  "lanes_density:list_lanes_kernel<.*NumberDensityTerm" "lanes_collision:list_lanes_kernel<.*CollisionTerm" \
  "lanes_gradient:list_lanes_kernel<.*MinimumGradientTerm" \
  "list_build_staged:build_list_by_threads_staged_kernel" \
  "tile_density:tile_kernel<.*NumberDensityTerm" "bucket_tiles:cut_rows_kernel"; do
  name=${pair%%:*}
  kernel=${pair#*:}
  skip=5
  case $kernel in build_list* | cut_rows_kernel) skip=0 ;; esac  # at the sorts only
  ncu --clock-control none --kernel-name-base demangled --kernel-name regex:"$kernel" \
    --launch-skip $skip --launch-count 2 \
    --section SpeedOfLight --section LaunchStats --section Occupancy \
    --section WarpStateStats --section MemoryWorkloadAnalysis --section ComputeWorkloadAnalysis \
    --section SchedulerStats --section SourceCounters \
    "$build/profiling/mpsflow-bench" cases/dambreak.toml --steps 10 --steps-only --cpu-steps 0 \
    > "$out/ncu_$name.txt" 2>&1 || echo "ncu failed for $kernel (see $out/ncu_$name.txt)"
  echo "== $kernel"
  grep -E "^  [a-z_:]|Duration|Compute \(SM\) Throughput|Memory Throughput|L1/TEX Hit|L2 Hit|Achieved Occupancy|Registers Per|Issue Slots Busy|No Eligible|Warp Cycles Per Issued|Block Size|Grid Size|Dynamic Shared" \
    "$out/ncu_$name.txt" | head -40 || true
done

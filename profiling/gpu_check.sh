#!/usr/bin/env bash
# One call on a GPU machine: build for sm_90 from source, GPU tests, compute-sanitizer
# memcheck + racecheck on small cases, the benchmark, the scale runs and Nsight Compute.
# Writes $OUT/gpu_check.log (OUT defaults to build-gpu/out) and each step's files beside.
# baseline: builds .baseline (an export of an older commit, `git archive C | tar -x -C
# .baseline`) into .baseline/build, for the same run's baseline; tts: time to solution
# (profiling/time_to_solution.sh; BUILDS, ENGINES, SKINS, CASES, TTS_REPEATS pass through).
# validate: the validation suite's GPU runs (validation/run.py --runs-only; the checks
# whose data are probes: the surge front and the P1 pressure), for each option set in
# VALIDATE_SETS (";"-separated, each a space-separated --set list; "default" for none),
# with their probes.csv and run.log packed into $OUT/validation.tar.gz for --reuse here.
# mpi: MPS=1 runs the ranks under the CUDA MPS daemon (started and stopped here).
#   usage: profiling/gpu_check.sh [all|build|baseline|test|validate|tts|mpi|sanitize|bench|scale|ncu]...
#   (default: all, every step)
set -uo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-build-gpu/out}
BUILD=${BUILD:-build-gpu}
mkdir -p "$OUT"
LOG="$OUT/gpu_check.log"
steps=("$@")
[ ${#steps[@]} -eq 0 ] && steps=(all)
want() { for s in "${steps[@]}"; do [ "$s" = all ] || [ "$s" = "$1" ] && return 0; done; return 1; }
status=0
run() { echo "+ $*"; "$@" || { echo "FAILED ($?): $*"; status=1; }; }

{
  date -u; echo "commit ${MPS_COMMIT:-$(git rev-parse --short HEAD 2>/dev/null)}"
  nvidia-smi --query-gpu=name,memory.total,driver_version,clocks.sm,clocks.max.sm --format=csv
  if want build || want all; then
    run cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_CUDA_ARCHITECTURES=90 \
      -DMPS_ENABLE_MPI="${MPS_ENABLE_MPI:-ON}"
    # TARGETS: e.g. "mpsflow mps_tests_gpu mpsflow-bench" for a quicker build
    run cmake --build "$BUILD" -j 16 ${TARGETS:+--target $TARGETS}
  fi
  if want baseline && [ -d .baseline ]; then
    run cmake -S .baseline -B .baseline/build -G Ninja -DCMAKE_BUILD_TYPE=Release \
      -DCMAKE_CUDA_ARCHITECTURES=90 -DMPS_ENABLE_MPI=OFF -DMPS_ENABLE_TESTS=OFF
    run cmake --build .baseline/build -j 16 --target mpsflow
  fi
  if want test; then
    run ctest --test-dir "$BUILD" -L gpu --output-on-failure -j 1
  fi
  if want validate; then
    IFS=';' read -r -a sets <<< "${VALIDATE_SETS:-default}"
    for set in "${sets[@]}"; do
      name=$(echo "$set" | tr -c 'A-Za-z0-9\n' '_' | cut -c1-60)
      args=()
      [ "$set" != default ] && for s in $set; do args+=(--set "$s"); done
      run env PYTHONUNBUFFERED=1 python3 validation/run.py --backend cuda --runs-only \
        --only surge_front wall_pressure_2d surge_front_2d_reference --mpsflow "$BUILD/mpsflow" \
        --work "$BUILD/validation/$name" "${args[@]}"
    done
    out_abs=$(cd "$OUT" && pwd)
    (cd "$BUILD" && find validation -name 'snap_*.h5' -delete && \
      tar czf "$out_abs/validation.tar.gz" validation) || status=1
  fi
  if want tts; then
    run env BUILDS="${BUILDS:-$BUILD}" profiling/time_to_solution.sh "${TTS_REPEATS:-1}"
  fi
  if want mpi; then
    # The MPI hooks over the CUDA backend: 2 ranks on one GPU against 1 rank. MPS=1: under
    # the CUDA MPS daemon, so that the ranks' kernels run side by side (docs/scaling.md).
    [ "${MPS:-0}" = 1 ] && run nvidia-cuda-mps-control -d
    for ranks in 1 2; do
      run mpirun --oversubscribe --allow-run-as-root -n $ranks "$BUILD/mpsflow" run \
        cases/dambreak_small.toml --backend cuda --steps 300 --out "$BUILD/mpi_$ranks" \
        --overwrite --quiet --set output.interval=0.04
    done
    run python3 tools/compare_snapshots.py "$BUILD/mpi_1/snap_000001.h5" \
      "$BUILD/mpi_2/snap_000001.h5" --l0 0.01
    tail -n 12 "$BUILD/mpi_2/run.log"
    [ "${MPS:-0}" = 1 ] && { echo quit | nvidia-cuda-mps-control; }
  fi
  if want bench; then
    run "$BUILD/profiling/mpsflow-bench" cases/dambreak.toml --steps 200 --cpu-steps ${CPU_STEPS:-200} \
      --markdown "$OUT/bench.md" --json "$OUT/bench.json"
  fi
  if want sanitize; then
    for tool in memcheck racecheck; do
      # racecheck cannot run the step loop's graphs (the process fails under it): host steps.
      host=(); [ "$tool" = racecheck ] && host=(--host-steps)
      run compute-sanitizer --tool "$tool" --error-exitcode 9 "$BUILD/tests/mps_tests_gpu" \
        --gtest_filter='CudaTest.CrowdedBuckets*'
      for engine in thread list tile list-staged list-fusedmin list-lanes4-fusedmin-collision-interleaved list-lanes4-fusedmin-densitycollision list-lanes4-runningmin-densitycollision list-lanes4-runningmin-densitycollision-fluidindex; do
        run compute-sanitizer --tool "$tool" --error-exitcode 9 "$BUILD/mpsflow" run \
          cases/dambreak_2d.toml --backend cuda --engine $engine --steps 20 \
          --out "$BUILD/san_$tool" --overwrite --quiet "${host[@]}"
      done
      # The default in 3D with few particles: its lists built by rows.
      run compute-sanitizer --tool "$tool" --error-exitcode 9 "$BUILD/mpsflow" run \
        cases/textbook_dambreak.toml --backend cuda --steps 8 --out "$BUILD/san_$tool" \
        --overwrite --quiet "${host[@]}"
    done
  fi
  if want scale; then
    run env BUILD="$BUILD" OUT="$OUT" profiling/scale.sh ${SCALE_SPACINGS:-}
  fi
  if want ncu; then
    run profiling/ncu_profile.sh "$BUILD" "$OUT"
  fi
  echo "gpu_check status: $status"
} 2>&1 | tee "$LOG"
exit $status

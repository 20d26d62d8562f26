#!/usr/bin/env bash
# A GPU call with binaries built elsewhere, so that it spends no GPU-machine time
# compiling: the GPU tests, the time to solution of the list engines, the stage profile,
# the rebuild bench, compute-sanitizer on the staged list build and (with VT seconds) the
# validation runs with the corrective matrix. Writes $OUT (default build-port/out).
# Build on the other machine (sm_90 machine code only, fatbins compressed so that the four
# binaries fit one call's 64 MiB carry, no -march=native so they run on any x86-64 host;
# MPI on for the MPI=1 part, off otherwise):
#   cmake -S . -B build-port -G Ninja -DCMAKE_BUILD_TYPE=Release -DMPS_NATIVE=OFF \
#     -DCMAKE_CUDA_ARCHITECTURES=90-real -DCMAKE_CUDA_FLAGS=-Xfatbin=-compress-all -DMPS_ENABLE_MPI=ON
#   cmake --build build-port --target mpsflow mps_tests_gpu mpsflow-bench mps_tests_mpi
# and carry build-port/{mpsflow,tests/mps_tests_gpu,tests/mpi/mps_tests_mpi,
# profiling/mpsflow-bench} (16 MB).
# The test binary reads the cases from its compiled-in source path (SOURCE_DIR, the
# build machine's tree): linked to this tree when absent.
# With MPI=1 (a build with MPS_ENABLE_MPI=ON, tests/mpi/mps_tests_mpi carried too): the
# GPU rank-equivalence tests under mpirun, and 300 steps of dambreak.toml on 1 rank and
# on 2 and 4 ranks sharing the GPU, the halo through the whole host state ("state", the
# earlier path) and slot by slot ("slots"); with SCALING=1 also the CPU's strong and
# weak scaling over this host's cores (profiling/mpi_bench.sh).
#   usage: profiling/prebuilt_check.sh      (env: B build folder, SOURCE_DIR, VT, VSETS,
#          VONLY, VNAME (the validation runs' seconds, overrides, checks, folder), ENGINES,
#          OLD (a folder holding an earlier build's mpsflow, timed beside this one),
#          MPI_OLD (the same for the MPI runs: an earlier MPI build's slots path),
#          TTS_OTHERS, TTS_CASES, TTS_REPEATS (more builds' mpsflow folders timed beside B,
#          the cases and repeats of time_to_solution.sh), NCU_BUILDS (folders whose passes
#          and list build Nsight Compute profiles), MPI_LONG_RANKS, MPI_LONG_STEPS, MPI_LONG_HALOS (longer MPI runs: ranks, steps, paths),
#          MPI_MPS (1: the MPI runs on the slots path under the CUDA MPS daemon too),
#          BIG_SPACING, BIG_ENGINE, BIG_STEPS, BIG_T, BIG_OPTS (obstacle3d at these spacings:
#          the largest runs; BIG_OPTS: more mpsflow options, e.g. --one-copy), MPI, SCALING, RUN_CASES: case names to run to their end, SKIP: parts to leave
#          out, of: tests tts skins profile bench sanitize wavemaker)
set -uo pipefail
cd "$(dirname "$0")/.."
B=${B:-build-port}
OUT=${OUT:-$B/out}
SOURCE_DIR=${SOURCE_DIR:-/work/main}
mkdir -p "$OUT"
export LD_LIBRARY_PATH=/usr/local/cuda/lib64:${LD_LIBRARY_PATH:-}
T0=$(date +%s)
el() { echo "[t=$(($(date +%s) - T0)) s] $*"; }
[ -e "$SOURCE_DIR" ] || { mkdir -p "$(dirname "$SOURCE_DIR")" && ln -s "$PWD" "$SOURCE_DIR"; }
nvidia-smi --query-gpu=name,driver_version,clocks.sm --format=csv,noheader
lscpu | grep "Model name"
if ! "$B/mpsflow" --help > /dev/null 2>&1; then  # exits 0 where it runs (no arguments: 1)
  echo "the prebuilt mpsflow does not run here:"; "$B/mpsflow" 2>&1 | head -3
  ldd "$B/mpsflow" | grep "not found"; exit 3
fi
skip() { [[ " ${SKIP:-} " == *" $1 "* ]]; }
if [ "${MPI:-0}" = 1 ]; then
  mpi=(mpirun --oversubscribe --allow-run-as-root)
  for np in ${MPI_NPS:-2 4}; do
    timeout 200 "${mpi[@]}" -np $np "$B/tests/mpi/mps_tests_mpi" --gtest_filter='*OnOneSharedGpu*' \
      > "$OUT/gtest_mpi_gpu_$np.txt" 2>&1
    echo "MPI GPU tests, $np ranks: rc=$?"
    grep -E "OK \]|FAILED|SKIPPED|step|after" "$OUT/gtest_mpi_gpu_$np.txt" | head -40
  done
  el mpi_tests
  # MPI_OLD: a folder with an earlier MPI build's mpsflow, its slots path run beside ("old").
  # MPI_MPS=1: the runs again with the ranks' kernels side by side under the CUDA MPS
  # daemon (user space; started and stopped here), "mps" in the halo column.
  if [ "${MPI_MPS:-0}" = 1 ] && command -v nvidia-cuda-mps-control > /dev/null; then
    export CUDA_MPS_PIPE_DIRECTORY=/tmp/mps_pipe CUDA_MPS_LOG_DIRECTORY=/tmp/mps_log
    mkdir -p "$CUDA_MPS_PIPE_DIRECTORY" "$CUDA_MPS_LOG_DIRECTORY"
    mpi+=(-x CUDA_MPS_PIPE_DIRECTORY -x CUDA_MPS_LOG_DIRECTORY)
  fi
  # MPI_HALOS: the halo paths to run (slots: each stage's sent slots first; after:
  # slots-after-stages; state; nog: slots with --no-graphs), old (MPI_OLD's slots path),
  # mps, mpsafter, mpsold and mpsnog (slots, after, old and nog under the MPS daemon). mpi_run RANKS HALO STEPS TAG: one run of dambreak.toml.
  mpi_run() {
    local r=$1 h=$2 steps=$3 tag=$4_$1_$2
    local bin=$B/mpsflow halo=$h extra=
    [ $h = after ] && halo=slots-after-stages
    [ $h = nog ] && { halo=slots extra=--no-graphs; }
    [ $h = mpsnog ] && { halo=slots extra=--no-graphs; nvidia-cuda-mps-control -d; }
    [ $h = old ] && bin=$MPI_OLD/mpsflow halo=slots
    [ $h = mps ] && { halo=slots; nvidia-cuda-mps-control -d; }
    [ $h = mpsafter ] && { halo=slots-after-stages; nvidia-cuda-mps-control -d; }
    [ $h = mpsold ] && { bin=$MPI_OLD/mpsflow halo=slots; nvidia-cuda-mps-control -d; }
    local s0=$EPOCHREALTIME
    timeout 60 "${mpi[@]}" -np $r -x OMP_NUM_THREADS=1 "$bin" run cases/dambreak.toml \
      --backend cuda --steps $steps --out /tmp/$tag --overwrite --quiet $extra \
      $( [ $r -gt 1 ] && echo --set "parallel.halo=\"$halo\"" ) > "$OUT/$tag.txt" 2>&1
    local rc=$? e0=$EPOCHREALTIME
    cp /tmp/$tag/run.log "$OUT/$tag.log" 2>/dev/null
    printf 'ranks %d halo %-8s steps %d rc %d wall %.3f s | %s | %s | %s | %s\n' $r $h $steps $rc \
      "$(python3 -c "print($e0 - $s0)")" "$(grep -E '^step ' /tmp/$tag/run.log | cut -c11-)" \
      "$(grep -E '^halo ' /tmp/$tag/run.log | cut -c11-)" \
      "$(grep -E '^rebuilds' /tmp/$tag/run.log | cut -c11-)" \
      "$(grep -E '^parts' /tmp/$tag/run.log | grep -o 'halo [a-z-]*:[^)]*')" | tee -a "$OUT/mpi_runs.txt"
    [[ $h = mps* ]] && { echo quit | nvidia-cuda-mps-control; sleep 1; }
  }
  for r in ${MPI_RUN_RANKS:-1 2 4}; do
    for h in ${MPI_HALOS:-slots state} ${MPI_OLD:+old} ${CUDA_MPS_PIPE_DIRECTORY:+mps}; do
      [ $r = 1 ] && [ $h != slots ] && continue
      mpi_run $r $h 300 mpi
    done
  done
  # past the calm start: the violent phase rebuilds often (MPI_LONG_HALOS: as MPI_HALOS)
  for r in ${MPI_LONG_RANKS:-}; do
    for h in ${MPI_LONG_HALOS:-slots}; do
      [ $r = 1 ] && [ $h != slots ] && continue
      mpi_run $r $h ${MPI_LONG_STEPS:-3000} mpil
    done
  done
  el mpi_runs
fi
if ! skip tests; then
  timeout 120 "$B/tests/mps_tests_gpu" --gtest_brief=1 --gtest_filter='-CudaWavemaker.*' \
    > "$OUT/gtest_gpu.txt" 2>&1
  echo "GPU tests rc=$?"; grep -E "PASSED|FAILED|SKIPPED" "$OUT/gtest_gpu.txt" | head -20; el tests
fi
if ! skip tts; then
mkdir -p "$OUT/tts"
ENGINES="${ENGINES:-list-lanes4-runningmin-densitycollision list-lanes4-runningmin-densitycollision-fluidindex list}" \
  CASES="${TTS_CASES:-output}" LOGS="$OUT/tts" BUILDS="$B ${TTS_OTHERS:-}" \
  timeout "${TTS_T:-45}" profiling/time_to_solution.sh "${TTS_REPEATS:-1}" > "$OUT/tts.txt" 2>&1
cat "$OUT/tts.txt"; el tts
fi
if [ -n "${OLD:-}" ]; then  # OLD: a folder with an earlier mpsflow, timed beside this one
  ENGINES=- CASES="output no_output" LOGS="$OUT/tts" BUILDS="$B $OLD" \
    timeout 80 profiling/time_to_solution.sh 1 > "$OUT/tts_old.txt" 2>&1
  cat "$OUT/tts_old.txt"
  for b in $B $OLD; do  # a case with probes: 13 sampled every 0.005 s over 1.15M particles
    s0=$EPOCHREALTIME
    timeout 60 "$b/mpsflow" run cases/obstacle3d.toml --backend cuda --end-time 0.1 \
      --out /tmp/obst_$(basename "$b") --overwrite --quiet > /dev/null 2>&1
    rc=$?; e0=$EPOCHREALTIME
    printf '%-16s obstacle3d to 0.1 s rc %d wall %.3f s | %s | %s | %s\n' "$b" $rc \
      "$(python3 -c "print($e0 - $s0)")" "$(grep -E '^step ' /tmp/obst_$(basename "$b")/run.log | cut -c11-)" \
      "$(grep -E '^output ' /tmp/obst_$(basename "$b")/run.log | cut -c11-)" \
      "$(grep -E '^solution ' /tmp/obst_$(basename "$b")/run.log | cut -c11-)" | tee -a "$OUT/tts_old.txt"
    cp /tmp/obst_$(basename "$b")/probes.csv "$OUT/obstacle_probes_$(basename "$b").csv" 2>/dev/null
  done
  el tts_old
fi
if ! skip skins; then  # the skin that gives the fewest microseconds with a cheaper list build
  ENGINES="${SKIN_ENGINES:-list-lanes4-fusedmin-densitycollision}" SKINS="${SKINS:-0.15 0.2 0.25}" CASES=no_output \
    LOGS="$OUT/tts" BUILDS="$B" timeout 60 profiling/time_to_solution.sh 1 > "$OUT/skins.txt" 2>&1
  cat "$OUT/skins.txt"; el skins
fi
if ! skip profile; then
for engine in ${PROFILE_ENGINES:-list-lanes4-fusedmin-densitycollision list}; do
  timeout 15 "$B/mpsflow" run cases/dambreak.toml --backend cuda --engine "$engine" --profile-stages \
    --out /tmp/prof --overwrite --quiet
  { echo "engine $engine:"; grep -E '^(step|rebuilds|wall) ' /tmp/prof/run.log; tail -n 12 /tmp/prof/run.log; } \
    >> "$OUT/profile_stages.txt"
done
cat "$OUT/profile_stages.txt"; el profile
fi
for b in ${NCU_BUILDS:-}; do  # the step's neighbour passes and the list build in Nsight Compute
  for k in ${NCU_KERNELS:-list_lanes_kernel build_list_by_threads}; do
    skipn=40; [ $k = build_list_by_threads ] && skipn=1
    timeout 120 ncu --clock-control none --kernel-name-base demangled --kernel-name regex:"$k" \
      --launch-skip $skipn --launch-count 5 --section SpeedOfLight --section LaunchStats \
      --section Occupancy --section WarpStateStats --section SchedulerStats \
      --section MemoryWorkloadAnalysis "$b/mpsflow" run cases/dambreak.toml --backend cuda \
      --steps 12 --host-steps --out /tmp/ncu --overwrite --quiet > "$OUT/ncu_$(basename "$b")_$k.txt" 2>&1
    echo "ncu $b $k rc=$?"
    grep -E "^  [a-zA-Z_:]|Duration|Registers Per|Achieved Occupancy|Issue Slots Busy|No Eligible|Warp Cycles Per Issued|L1/TEX Hit|Memory Throughput" \
      "$OUT/ncu_$(basename "$b")_$k.txt" | head -70
  done
done
[ -n "${NCU_BUILDS:-}" ] && el ncu
if ! skip bench; then
# the paper's protocol for every engine, each density pass with its share of the search
# at the full runs' rebuild rates (the time-to-solution logs above)
shares=()
for e in list-lanes4-fusedmin-densitycollision list-lanes4-runningmin-densitycollision \
  list-lanes4-runningmin-densitycollision-fluidindex list-lanes4-fusedmin-collision-interleaved \
  list; do
  log="$OUT/tts/$(basename "$B")_dambreak_output_$e.log"
  [ -f "$log" ] && shares+=(--rebuilds-from "$e=$log")
done
timeout 120 "$B/profiling/mpsflow-bench" cases/dambreak.toml --no-cpu --steps 200 --rebuild-reps 10 \
  "${shares[@]}" --markdown "$OUT/rebuild.md" > "$OUT/rebuild.txt" 2>&1
cat "$OUT/rebuild.md"; el bench
fi
if ! skip sanitize; then
for engine in ${SAN_ENGINES:-list-lanes4-runningmin-densitycollision list-lanes4-runningmin-densitycollision-fluidindex list}; do
  for tool in memcheck racecheck; do
    # racecheck cannot run the step loop's graphs (the process fails under it): host steps.
    host=(); [ $tool = racecheck ] && host=(--host-steps)
    timeout 30 compute-sanitizer --tool $tool --error-exitcode 9 "$B/mpsflow" run cases/dambreak_2d.toml \
      --backend cuda --engine "$engine" --steps 10 --out /tmp/san --overwrite --quiet "${host[@]}" \
      > "$OUT/san_${tool}_$engine.txt" 2>&1
    echo "$engine $tool rc=$?"; tail -n 2 "$OUT/san_${tool}_$engine.txt"
  done
done
el sanitizers
fi
if [ -n "${RUN_CASES:-}" ]; then  # shipped cases changed since their last GPU run
  CASES="$RUN_CASES" OUT="$OUT" timeout 120 profiling/run_cases.sh "$B" | tee "$OUT/cases.txt"
  el cases
fi
if [ "${SCALING:-0}" = 1 ]; then  # the CPU: strong and weak scaling on this host's cores
  MPSFLOW="$B/mpsflow" CONFIGS="1x1 2x1 4x1 8x1 16x1 1x16 2x8 4x4 8x2" \
    timeout 150 profiling/mpi_bench.sh 10 cases/dambreak.toml | tee "$OUT/cpu_strong.md"
  MPSFLOW="$B/mpsflow" CONFIGS="1x1 2x1 4x1 8x1 16x1" WEAK=1 \
    timeout 150 profiling/mpi_bench.sh 10 cases/dambreak.toml | tee "$OUT/cpu_weak.md"
  for engine in opt1 simd simd-kept; do  # issue 12's CPU step: scalar loops, SIMD passes, kept order
    for t in 2 16; do
      OMP_NUM_THREADS=$t timeout 60 "$B/mpsflow" run cases/dambreak.toml --backend cpu --threads $t \
        --engine $engine --steps 20 --out /tmp/cpu_$engine --overwrite --quiet > /dev/null 2>&1
      echo "cpu $engine $t threads: $(grep -E '^step ' /tmp/cpu_$engine/run.log | cut -c11-)" \
        | tee -a "$OUT/cpu_engines.txt"
    done
  done
  el cpu_scaling
fi
for s in ${BIG_SPACING:-}; do  # the largest runs: generation, upload, steps; peak GPU memory
  nvidia-smi --query-gpu=memory.used --format=csv,noheader,nounits -lms 250 > /tmp/big_mem.txt &
  smi=$!
  s0=$EPOCHREALTIME
  timeout "${BIG_T:-200}" "$B/mpsflow" run cases/obstacle3d.toml --backend cuda \
    --engine "${BIG_ENGINE:-list}" --steps "${BIG_STEPS:-20}" --set particles.spacing="$s" \
    --set output.interval=100 --out /tmp/big --overwrite --quiet ${BIG_OPTS:-} > "$OUT/big_$s.txt" 2>&1
  rc=$?; e0=$EPOCHREALTIME
  kill $smi; wait $smi 2>/dev/null
  printf 'obstacle3d l0 %s, %s, rc %d, wall %.1f s, peak GPU memory %s MiB | %s | %s | %s\n' "$s" \
    "${BIG_ENGINE:-list}" $rc "$(python3 -c "print($e0 - $s0)")" "$(sort -n /tmp/big_mem.txt | tail -1)" \
    "$(grep -E '^particles' /tmp/big/run.log | cut -c11-)" "$(grep -E '^setup ' /tmp/big/run.log | cut -c11-)" \
    "$(grep -E '^step ' /tmp/big/run.log | cut -c11-)" | tee -a "$OUT/big.txt"
  cp /tmp/big/run.log "$OUT/big_$s.log" 2>/dev/null; rm -rf /tmp/big
  el big
done
if ! skip wavemaker; then  # the long GPU test (5 and 2.5 mm flumes), on its own
  timeout 150 "$B/tests/mps_tests_gpu" --gtest_filter='CudaWavemaker.*' > "$OUT/gtest_wavemaker.txt" 2>&1
  echo "wave maker GPU test rc=$?"; grep -E "OK \]|FAILED|l0|gauge|theory" "$OUT/gtest_wavemaker.txt" | head -20
  el wavemaker
fi
if [ "${VT:-0}" -gt 0 ]; then  # VSETS: the runs' overrides, separated by ';'; VONLY: the checks
  sets=()
  IFS=';' read -ra vsets <<< "${VSETS:-physics.gradient_correction=\"matrix\"}"
  for v in "${vsets[@]}"; do [ -n "${v// /}" ] && sets+=(--set "$v"); done  # VSETS=" ": none
  # shellcheck disable=SC2086
  timeout "$VT" env PYTHONUNBUFFERED=1 python3 validation/run.py --backend cuda --runs-only \
    --only ${VONLY:-surge_front wall_pressure_2d surge_front_2d_reference} --mpsflow "$B/mpsflow" \
    --work "$B/validation/${VNAME:-matrix}" "${sets[@]}" > "$OUT/validate.txt" 2>&1
  out_abs=$(cd "$OUT" && pwd)
  (cd "$B" && find validation -name 'snap_*.h5' -delete; tar czf "$out_abs/validation.tar.gz" validation)
  el validation
fi

#!/usr/bin/env bash
# One GPU call for a session's closing measurements (profiling/RESULTS.md): build and
# the same call's baseline (.baseline), GPU tests, compute-sanitizer on the crowded
# buckets, time to solution (baseline vs this build; tile engine; profiled stages), the
# CPU step at 2 threads, every shipped case on the GPU, and the validation suite where
# the machine's Python has h5py and matplotlib. Everything lands in OUT/final.tgz; the
# summary is printed.
set -u
cd "$(dirname "$0")/.."
OUT=${OUT:-build-gpu/out}
mkdir -p "$OUT/final"
F=$OUT/final
[ -d .deps ] && [ -d .baseline ] && cp -r .deps .baseline/
TARGETS="mpsflow mps_tests_gpu mpsflow-bench" bash profiling/gpu_check.sh build baseline test > "$F/build_test.log" 2>&1
grep -E "tests passed|FAILED|Failure|engine, t =|moving|status" "$F/build_test.log" | head -20
for tool in memcheck racecheck; do
  compute-sanitizer --tool $tool --error-exitcode 9 build-gpu/tests/mps_tests_gpu \
    --gtest_filter='CudaTest.CrowdedBuckets*' > "$F/san_$tool.log" 2>&1
  echo "$tool: $(grep -E 'ERROR SUMMARY' "$F/san_$tool.log" | tail -1) rc $?"
done
{
  BUILDS=".baseline/build build-gpu" CASES="output no_output" bash profiling/time_to_solution.sh 1
  BUILDS=build-gpu ENGINES="tile" SKINS="0.2" CASES="no_output" bash profiling/time_to_solution.sh 1
  PROFILE=1 BUILDS=build-gpu CASES="no_output textbook" bash profiling/time_to_solution.sh 1
  PROFILE=1 BUILDS=build-gpu ENGINES="tile" SKINS="0.2" CASES="no_output" bash profiling/time_to_solution.sh 1
} > "$F/tts.log" 2>&1
cut -c1-330 "$F/tts.log"
for b in .baseline/build build-gpu; do
  for e in opt1 simd; do
    "$b/mpsflow" run cases/dambreak.toml --backend cpu --threads 2 --engine $e --steps 20 \
      --out /tmp/cpu_$e --overwrite --quiet
    echo "CPU 2 threads $b $e: $(grep -E '^step ' /tmp/cpu_$e/run.log)"
  done
done | tee "$F/cpu.log"
END_obstacle3d=0.5 OUT=$F bash profiling/run_cases.sh build-gpu > "$F/cases.log" 2>&1
cut -c1-260 "$F/cases.log"
if python3 -c "import h5py, matplotlib" 2>/dev/null; then
  timeout "${VALIDATION_SECONDS:-120}" python3 validation/run.py --backend cuda \
    --mpsflow build-gpu/mpsflow --work /tmp/validation > "$F/validation.log" 2>&1
  echo "validation rc $?"; tail -5 "$F/validation.log"
  cp -r docs/validation.md docs/images/validation "$F/" 2>/dev/null
else
  echo "validation: no h5py/matplotlib in this machine's python3"
fi
tar czf "$OUT/final.tgz" -C "$OUT" final

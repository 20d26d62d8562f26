#!/usr/bin/env bash
# Issue 12's tables in one GPU call, from binaries built elsewhere (prebuilt_check.sh says
# how to build and carry them): the GPU and MPI GPU tests, the time to solution of
# dambreak.toml (51 snapshots and none) and of textbook_dambreak.toml, the bench's passes
# with their share of the search, compute-sanitizer, 10M particles over their first 2,000
# steps and every kernel of 28 violent-phase steps, each for the default engine beside a
# baseline engine in the same call; the textbook case with lazy and eager kernel loading.
# About 3 minutes on an H100.
#   usage: [B=build-port] [OUT=dir] [ENGINE=default] [BASELINE=engine] profiling/issue12_tables.sh
set -uo pipefail
cd "$(dirname "$0")/.."
B=${B:-build-port}
OUT=${OUT:-$B/out}
ENGINE=${ENGINE:-list-lanes4-runningmin-densitycollision-fluidindex}
BASELINE=${BASELINE:-list-lanes4-runningmin-densitycollision}
mkdir -p "$OUT"
T0=$(date +%s)
B=$B OUT=$OUT MPI=1 MPI_NPS=2 MPI_RUN_RANKS=" " SKIP="skins profile wavemaker" \
  ENGINES="$ENGINE $BASELINE" SAN_ENGINES="$BASELINE $ENGINE list" \
  TTS_CASES="output no_output textbook" TTS_REPEATS=2 TTS_T=200 \
  timeout 420 bash profiling/prebuilt_check.sh > "$OUT/prebuilt.txt" 2>&1
echo "prebuilt_check rc=$? at $(($(date +%s) - T0)) s"
# The textbook case with its kernels loaded at their first launches (CUDA's default) and
# at set-up: what lazy loading costs its steps (the default's kernels sit in small modules,
# EngineSet in cuda/neighbour_engines.cuh)
for e in $ENGINE $BASELINE; do
  for loading in LAZY EAGER LAZY EAGER; do
    CUDA_MODULE_LOADING=$loading timeout 30 "$B/mpsflow" run cases/textbook_dambreak.toml \
      --backend cuda --engine "$e" --out /tmp/textbook_loading --overwrite --quiet > /dev/null 2>&1
    echo "textbook $e $loading: $(grep -E '^(step|setup|wall) ' /tmp/textbook_loading/run.log |
      tr '\n' ' ')"
  done
done
rm -rf /tmp/textbook_loading
# 10M particles (9,629,544), the first 2,000 steps, rebuilds included
for e in $ENGINE $BASELINE; do
  timeout 60 "$B/mpsflow" run cases/dambreak.toml --backend cuda --engine "$e" \
    --set particles.spacing=0.0012 --set output.interval=100 --steps 2000 --out /tmp/big_$e \
    --overwrite --quiet > "$OUT/big_$e.txt" 2>&1
  echo "10M $e rc=$?: $(grep -E '^step ' /tmp/big_$e/run.log | cut -c11-)"
  cp /tmp/big_$e/run.log "$OUT/big_run_$e.log" 2>/dev/null
  rm -rf /tmp/big_$e
done
# where a violent-phase step goes (Nsight Compute, every kernel of steps 10,000-10,028)
ENGINE=$ENGINE timeout 120 bash profiling/step_kernels.sh "$B" cases/dambreak.toml 10000 28 \
  "$OUT/step_kernels" > "$OUT/step_kernels.txt" 2>&1
rm -rf "$OUT/step_kernels/run"
tail -18 "$OUT/step_kernels.txt"
echo "done at $(($(date +%s) - T0)) s"

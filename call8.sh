#!/usr/bin/env bash
# scratch: the session's measurement call (not committed)
set -u
O=/tmp/o8; mkdir -p $O
B=build-w BASE=build-w/base3841
B=$B OUT=$O MPI=1 MPI_NPS=2 MPI_RUN_RANKS=" " SKIP="skins profile wavemaker bench" TTS_OTHERS=$BASE \
  TTS_CASES="output no_output textbook" TTS_REPEATS=2 TTS_T=150 ENGINES=- bash profiling/prebuilt_check.sh > $OUT/check.txt 2>&1
grep -v "^$" $OUT/check.txt | cut -c1-400 | tail -40
log=$(ls /tmp/tts_build-w_dambreak_output/run.log)
timeout 120 $B/profiling/mpsflow-bench cases/dambreak.toml --no-cpu --steps 200 --rebuild-reps 10 \
  --rebuilds-from list-lanes4-fusedmin-densitycollision=$log --markdown $OUT/bench.md > $O/bench.txt 2>&1
echo "bench rc=$?"; grep -E "density|rebuild \||memory|bytes" $OUT/bench.md | head -30
for b in $B $BASE; do
  s0=$EPOCHREALTIME
  $b/mpsflow run cases/dambreak.toml --backend cuda --set particles.spacing=0.0012 --steps 2000 --set output.interval=100 --out /tmp/big --overwrite --quiet
  e0=$EPOCHREALTIME
  echo "10M $b wall $(python3 -c "print(round($e0 - $s0, 3))") | $(grep -E '^(particles|step|rebuilds) ' /tmp/big/run.log | cut -c1-120 | tr '\n' '|')" | tee -a $OUT/big.txt
done
#bash profiling/step_kernels.sh $B cases/dambreak.toml 10000 28 /tmp/sk8 > $OUT/step_kernels.txt 2>&1; cut -c1-60,91- $OUT/step_kernels.txt | head -24
for m in EAGER; do for b in $B $BASE; do for c in dambreak textbook_dambreak; do
  s0=$EPOCHREALTIME
  CUDA_MODULE_LOADING=$m $b/mpsflow run cases/$c.toml --backend cuda --out /tmp/m --overwrite --quiet
  e0=$EPOCHREALTIME
  printf '%-17s %-5s %-18s exit %.3f s | %s | %s | %s | %s\n' $b $m $c "$(python3 -c "print($e0 - $s0)")" "$(grep -E '^setup ' /tmp/m/run.log | cut -c11-24)" "$(grep -E '^wall ' /tmp/m/run.log | cut -c11-22)" "$(grep -E '^step ' /tmp/m/run.log | cut -c11-50)" "$(grep -E '^rebuilds ' /tmp/m/run.log | cut -c11-30)"
done; done; done | tee -a $OUT/big.txt

#!/usr/bin/env bash
# Time to solution before and after a refactor, in one run on one GPU: builds the tree
# in .baseline/ (e.g. `git archive COMMIT | tar -x -C .baseline`) beside build-gpu/,
# then runs the full dambreak.toml and textbook_dambreak.toml with each, alternating,
# and compares the final snapshots particle by particle.
set -u
cmake -S .baseline -B .baseline/build -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_CUDA_ARCHITECTURES=90 -DMPS_ENABLE_TESTS=OFF -DMPS_ENABLE_MPI=OFF > /dev/null && cmake --build .baseline/build -j 16 --target mpsflow > /dev/null || echo BUILD-FAILED
nvidia-smi --query-gpu=name,driver_version,clocks.sm --format=csv,noheader
for rep in 1 2; do
  for v in old new; do
    B=build-gpu/mpsflow; [ $v = old ] && B=.baseline/build/mpsflow
    s=$EPOCHREALTIME; $B run cases/dambreak.toml --backend cuda --out /tmp/db_$v --overwrite --quiet; e=$EPOCHREALTIME
    echo "dambreak.toml $v rep $rep wall $(python3 -c "print(round($e - $s, 3))") s, $(grep -E '^steps' /tmp/db_$v/run.log | head -1)"
    s=$EPOCHREALTIME; $B run cases/textbook_dambreak.toml --backend cuda --out /tmp/tb_$v --overwrite --quiet; e=$EPOCHREALTIME
    echo "textbook_dambreak.toml $v rep $rep wall $(python3 -c "print(round($e - $s, 3))") s, $(grep -E '^steps' /tmp/tb_$v/run.log | head -1)"
  done
done
cp /tmp/db_new/run.log $OUT/db_new_run.log; cp /tmp/db_old/run.log $OUT/db_old_run.log
python3 tools/compare_snapshots.py /tmp/db_old/snap_000050.h5 /tmp/db_new/snap_000050.h5 --l0 0.005 || true

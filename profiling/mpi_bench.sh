#!/usr/bin/env bash
# Hybrid (ranks x OpenMP threads) vs flat (one rank per core) on the CPU backend, and
# the halo-exchange cost per step (the time inside the HaloExchange hooks, waiting on
# neighbours included, of the slowest rank).
#
# usage: profiling/mpi_bench.sh [STEPS] [CASE]    (MPSFLOW=path/to/mpsflow to override;
#        CONFIGS="1x2 2x1" ranks x threads, default "1x1 1x2 2x1")
set -euo pipefail
steps=${1:-300}
case_file=${2:-cases/dambreak_small.toml}
mpsflow=${MPSFLOW:-build/mpsflow}
mpirun_flags=(--oversubscribe --bind-to none)
[[ $(id -u) == 0 ]] && mpirun_flags+=(--allow-run-as-root)
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT

# ranks threads: prints the ms per step and the halo line of one run
run() {
  local ranks=$1 threads=$2 log="$out/log_$1x$2"
  local cmd=("$mpsflow" run "$case_file" --backend cpu --threads "$threads" --steps "$steps"
             --set output.interval=100 --out "$out/run_$1x$2" --overwrite)
  if ((ranks > 1)); then
    OMP_NUM_THREADS=$threads mpirun "${mpirun_flags[@]}" -n "$ranks" "${cmd[@]}" >"$log" 2>&1
  else
    OMP_NUM_THREADS=$threads "${cmd[@]}" >"$log" 2>&1
  fi
  local wall halo
  wall=$(sed -n 's/^done: .*, \([0-9.e+-]*\) s wall$/\1/p' "$log")
  halo=$(sed -n 's/^halo: \([0-9.e+-]*\) ms\/step.*/\1/p' "$log")
  printf "%-22s %8.2f ms/step   halo %s ms/step\n" "$ranks rank(s) x $threads thread(s)" \
    "$(awk -v w="$wall" -v s="$steps" 'BEGIN { print w * 1000 / s }')" "${halo:--}"
}

echo "$case_file, $steps steps, $(nproc) cores"
for c in ${CONFIGS:-1x1 1x2 2x1}; do run "${c%x*}" "${c#*x}"; done

#!/usr/bin/env bash
# Ranks x OpenMP threads on the CPU backend: the time per step (run.log's mean step,
# output excluded), the halo-exchange time per step (inside the HaloExchange hooks,
# waiting on neighbours included, slowest rank) and the wall clock, one table row per
# configuration. With WEAK=1 the case's tank and water grow along y with the ranks
# (dambreak.toml's 0.13 m depth times the rank count), so each rank keeps about the
# one-rank particle count: weak scaling. Strong scaling otherwise.
#
# usage: profiling/mpi_bench.sh [STEPS] [CASE]    (MPSFLOW=path/to/mpsflow to override;
#        CONFIGS="1x1 2x1 4x1" ranks x threads, default "1x1 1x2 2x1"; WEAK=1;
#        BACKEND=cuda for ranks sharing the GPU; EXTRA="--set ..." more options)
set -euo pipefail
steps=${1:-300}
case_file=${2:-cases/dambreak_small.toml}
mpsflow=${MPSFLOW:-build/mpsflow}
mpirun_flags=(--oversubscribe --bind-to none)
[[ $(id -u) == 0 ]] && mpirun_flags+=(--allow-run-as-root)
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT

# weak scaling's case options for `ranks` ranks (dambreak.toml's geometry)
grow() {
  local r=$1
  awk -v r="$r" 'BEGIN { d = 0.13 * r;
    printf "tank.interior=[0.75,%g,0.46] fluid.size=[0.225,%g,0.455] domain.max=[0.785,%g,0.785]",
      d, d, d + 0.0125 }'
}

# ranks threads: one table row
run() {
  local ranks=$1 threads=$2 log="$out/log_$1x$2" dir="$out/run_$1x$2"
  local sets=(--set output.interval=100)
  if [[ -n ${WEAK:-} ]]; then for s in $(grow "$ranks"); do sets+=(--set "$s"); done; fi
  # shellcheck disable=SC2206
  local cmd=("$mpsflow" run "$case_file" --backend "${BACKEND:-cpu}" --steps "$steps"
             "${sets[@]}" ${EXTRA:-} --out "$dir" --overwrite --quiet)
  [[ ${BACKEND:-cpu} == cpu ]] && cmd+=(--threads "$threads")
  local s=$EPOCHREALTIME
  if ((ranks > 1)); then
    OMP_NUM_THREADS=$threads mpirun "${mpirun_flags[@]}" -x OMP_NUM_THREADS -n "$ranks" \
      "${cmd[@]}" >"$log" 2>&1
  else
    OMP_NUM_THREADS=$threads "${cmd[@]}" >"$log" 2>&1
  fi
  local e=$EPOCHREALTIME
  local step halo particles
  step=$(sed -n 's/^step      mean \([0-9.e+-]*\) ms.*/\1/p' "$dir/run.log")
  halo=$(sed -n 's/^halo      \([0-9.e+-]*\) ms\/step.*/\1/p' "$dir/run.log")
  particles=$(sed -n 's/^particles *\([0-9]*\).*/\1/p' "$dir/run.log" | head -1)
  printf "| %d x %d | %s | %s ms | %s ms | %.2f s |\n" "$ranks" "$threads" "${particles:--}" \
    "$step" "${halo:--}" "$(awk -v s="$s" -v e="$e" 'BEGIN { print e - s }')"
}

echo "$case_file, $steps steps, $(nproc) cores, backend ${BACKEND:-cpu}${WEAK:+, weak scaling}"
echo "| ranks x threads | particles | mean step | halo | wall |"
echo "|---|---|---|---|---|"
for c in ${CONFIGS:-1x1 1x2 2x1}; do run "${c%x*}" "${c#*x}"; done

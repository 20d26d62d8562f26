#!/usr/bin/env bash
# Time to solution, as a user gets it: wall clock of `mpsflow run` from start to exit
# (set-up, every step with its rebuilds, every snapshot) for the full 1 s dam break with
# its 51 snapshots and with output off (first and last snapshot only), and for the
# textbook dam break; with each run's mean/median/p10-p90 step and rebuild count from
# its run.log. BUILDS: the build folders to compare in this run (default build-gpu, and
# .baseline/build when present).
#   usage: profiling/time_to_solution.sh [REPEATS]
set -u
cd "$(dirname "$0")/.."
REPEATS=${1:-2}
BUILDS=${BUILDS:-build-gpu $( [ -x .baseline/build/mpsflow ] && echo .baseline/build )}
nvidia-smi --query-gpu=name,driver_version,clocks.sm,clocks.max.sm --format=csv,noheader
run() {  # build label case extra...
  local build=$1 label=$2 case=$3; shift 3
  local out=/tmp/tts_$(basename "$build")_$label
  local s=$EPOCHREALTIME
  "$build/mpsflow" run "cases/$case" --backend cuda --out "$out" --overwrite --quiet "$@"
  local e=$EPOCHREALTIME
  printf '%-16s %-22s wall %7.3f s | %s | %s | %s\n' "$build" "$label" \
    "$(python3 -c "print($e - $s)")" "$(grep -E '^step ' "$out/run.log" | cut -c11-)" \
    "$(grep -E '^rebuilds' "$out/run.log" | cut -c11-)" "$(grep -E '^(solution|wall) ' "$out/run.log" | tr '\n' ' ')"
}
for rep in $(seq "$REPEATS"); do
  for b in $BUILDS; do
    run "$b" dambreak_output dambreak.toml
    run "$b" dambreak_no_output dambreak.toml --set output.interval=10
    run "$b" textbook textbook_dambreak.toml
  done
done

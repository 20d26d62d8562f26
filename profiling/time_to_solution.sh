#!/usr/bin/env bash
# Time to solution, as a user gets it: wall clock of `mpsflow run` from start to exit
# (set-up, every step with its rebuilds, every snapshot) for the full 1 s dam break with
# its 51 snapshots and with output off (first and last snapshot only), and for the
# textbook dam break; with each run's mean/median/p10-p90 step, rebuild count and the
# search's seconds (sort + list) from its run.log.
#   BUILDS   build folders to compare in this run (default build-gpu, and .baseline/build
#            when present)
#   ENGINES  engines to run (default: the default engine; "-" also means the default)
#   SKINS    bucket skins to run (default: the engine's; "-" also means the engine's)
#   STEPPING how the steps launch: "-" the build's default (up to 256 a launch on the GPU
#            where it can), "host" one launch a step (--host-steps); default "-"
#   CASES    which runs: output, no_output, textbook (default all three)
#   LOGS     a folder to copy each run's run.log into (default: none)
#   PROFILE  1: time the stages too (--profile-stages, where the build has it; the sort
#            column needs it)
#   usage: profiling/time_to_solution.sh [REPEATS]
set -u
cd "$(dirname "$0")/.."
REPEATS=${1:-2}
BUILDS=${BUILDS:-build-gpu $( [ -x .baseline/build/mpsflow ] && echo .baseline/build )}
ENGINES=${ENGINES:--}
SKINS=${SKINS:--}
STEPPING=${STEPPING:--}
CASES=${CASES:-output no_output textbook}
nvidia-smi --query-gpu=name,driver_version,clocks.sm,clocks.max.sm --format=csv,noheader
run() {  # build label case extra...
  local build=$1 label=$2 case=$3; shift 3
  local out=/tmp/tts_$(basename "$build")_$label
  local profile=()
  if [ -n "${PROFILE:-}" ] && "$build/mpsflow" --help 2>&1 | grep -q -- --profile-stages; then
    profile=(--profile-stages)
  fi
  local s=$EPOCHREALTIME
  "$build/mpsflow" run "cases/$case" --backend cuda --out "$out" --overwrite --quiet \
    "${profile[@]}" "$@"
  local e=$EPOCHREALTIME
  printf '%-16s %-34s wall %7.3f s | %s | %s | sort %s s | %s\n' "$build" "$label" \
    "$(python3 -c "print($e - $s)")" "$(grep -E '^step ' "$out/run.log" | cut -c11-)" \
    "$(grep -E '^rebuilds' "$out/run.log" | cut -c11-)" \
    "$(awk '$1 == "sort" {print $2}' "$out/run.log")" \
    "$(grep -E '^(solution|wall) ' "$out/run.log" | tr '\n' ' ')"
  if [ -n "${LOGS:-}" ]; then mkdir -p "$LOGS" && cp "$out/run.log" "$LOGS/$(basename "$build")_$label.log"; fi
}
for rep in $(seq "$REPEATS"); do
  for b in $BUILDS; do
    for engine in $ENGINES; do
      for skin in $SKINS; do
        for stepping in $STEPPING; do
          opts=() tag=""
          [ "$engine" != - ] && opts+=(--engine "$engine") && tag+="_$engine"
          [ "$skin" != - ] && opts+=(--set "time.bucket_skin=$skin") && tag+="_s$skin"
          [ "$stepping" = host ] && opts+=(--host-steps) && tag+="_host-steps"
          for c in $CASES; do
            case $c in
              output) run "$b" "dambreak_output$tag" dambreak.toml "${opts[@]}" ;;
              no_output) run "$b" "dambreak_no_output$tag" dambreak.toml --set output.interval=10 "${opts[@]}" ;;
              textbook) run "$b" "textbook$tag" textbook_dambreak.toml "${opts[@]}" ;;
            esac
          done
        done
      done
    done
  done
done

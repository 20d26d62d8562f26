#!/usr/bin/env bash
# Every shipped case on the GPU, as a user runs it: wall clock of `mpsflow run` start to
# exit, with run.log's step statistics and outcome. Long cases run to END_<name> seconds
# of physical time where set (e.g. END_obstacle3d=1.0). Logs go to OUT/cases/<name>.log.
#   usage: profiling/cases_on_gpu.sh [BUILD]    (OUT defaults to build-gpu/out; CASES: the
#          case names to run, default every file in cases/)
set -u
cd "$(dirname "$0")/.."
BUILD=${1:-build-gpu}
OUT=${OUT:-build-gpu/out}
mkdir -p "$OUT/cases"
nvidia-smi --query-gpu=name,driver_version,clocks.sm --format=csv,noheader
files=(cases/*.toml)
[ -n "${CASES:-}" ] && files=($(for c in $CASES; do echo "cases/$c.toml"; done))
for file in "${files[@]}"; do
  name=$(basename "$file" .toml)
  end_var="END_$name"
  extra=()
  [ -n "${!end_var:-}" ] && extra=(--end-time "${!end_var}")
  run=/tmp/cases_gpu/$name
  s=$EPOCHREALTIME
  "$BUILD/mpsflow" run "$file" --backend cuda --out "$run" --overwrite --quiet "${extra[@]}"
  rc=$?
  e=$EPOCHREALTIME
  cp "$run/run.log" "$OUT/cases/$name.log" 2>/dev/null
  printf '%-22s rc %d wall %8.3f s | %s | %s | %s\n' "$name" "$rc" "$(python3 -c "print($e - $s)")" \
    "$(grep -E '^particles' "$run/run.log" | head -1 | cut -c11-)" \
    "$(grep -E '^(time|outcome) ' "$run/run.log" | tr '\n' ' ')" \
    "$(grep -E '^step ' "$run/run.log" | cut -c11-)"
done

#!/usr/bin/env bash
# Every shipped case as a user runs it, on the GPU (BACKEND=cuda, the default) or the CPU
# (BACKEND=cpu, THREADS threads): wall clock of `mpsflow run` start to exit, with run.log's
# step statistics and outcome. Long cases run to END_<name> seconds of physical time
# where set (e.g. END_obstacle3d=1.0). Logs go to OUT/cases/<name>.log.
#   usage: profiling/run_cases.sh [BUILD]    (OUT defaults to BUILD/out; CASES: the case
#          names to run, default every file in cases/)
set -u
cd "$(dirname "$0")/.."
BUILD=${1:-build-gpu}
OUT=${OUT:-$BUILD/out}
BACKEND=${BACKEND:-cuda}
mkdir -p "$OUT/cases"
backend=(--backend "$BACKEND")
if [ "$BACKEND" = cuda ]; then
  nvidia-smi --query-gpu=name,driver_version,clocks.sm --format=csv,noheader
else
  backend+=(--threads "${THREADS:-$(nproc)}")
  lscpu | grep "Model name"
fi
files=(cases/*.toml)
[ -n "${CASES:-}" ] && files=($(for c in $CASES; do echo "cases/$c.toml"; done))
for file in "${files[@]}"; do
  name=$(basename "$file" .toml)
  end_var="END_$name"
  extra=()
  [ -n "${!end_var:-}" ] && extra=(--end-time "${!end_var}")
  run=/tmp/cases_$BACKEND/$name
  s=$EPOCHREALTIME
  "$BUILD/mpsflow" run "$file" "${backend[@]}" --out "$run" --overwrite --quiet "${extra[@]}"
  rc=$?
  e=$EPOCHREALTIME
  cp "$run/run.log" "$OUT/cases/$name.log" 2>/dev/null
  printf '%-22s rc %d wall %8.3f s | %s | %s | %s\n' "$name" "$rc" "$(python3 -c "print($e - $s)")" \
    "$(grep -E '^particles' "$run/run.log" | head -1 | cut -c11-)" \
    "$(grep -E '^(time|outcome) ' "$run/run.log" | tr '\n' ' ')" \
    "$(grep -E '^step ' "$run/run.log" | cut -c11-)"
done

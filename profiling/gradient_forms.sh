#!/usr/bin/env bash
# The two pressure-gradient forms (physics.pressure_gradient, docs/physics.md section 5)
# on the free-surface cases, on one backend: the sloshing tank, the piston wave maker
# (at SPACINGS) and the paper-size dam break's time to solution. Each run's probes.csv
# and run.log stay in $OUT/forms/<case>_<form>[_<l0>]; forms.txt lists the wall times.
#   usage: profiling/gradient_forms.sh [BUILD] [OUT]     (env: BACKEND, SPACINGS)
set -uo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-build}
OUT=${2:-out}
BACKEND=${BACKEND:-cuda}
dest="$OUT/forms"
mkdir -p "$dest"
# sum: the paper's printed scheme; minimum: the default (minimum form with collision)
declare -A FORM=([sum]="--set physics.pressure_gradient=\"sum\" --set physics.collision=false"
  [minimum]="--set physics.pressure_gradient=\"minimum\" --set physics.collision=true")
one() {  # label, case, extra arguments...
  local label=$1 case=$2; shift 2
  local t0 t1
  t0=$(date +%s.%N)
  "$BUILD/mpsflow" run "$case" --backend "$BACKEND" --out "$dest/$label" --overwrite --quiet "$@" \
    || echo "FAILED: $label"
  t1=$(date +%s.%N)
  awk -v l="$label" -v a="$t0" -v b="$t1" 'BEGIN { printf "%-36s %8.2f s wall\n", l, b - a }' |
    tee -a "$dest/forms.txt"
  find "$dest/$label" -name 'snap_*.h5' -delete
}
for form in sum minimum; do
  # shellcheck disable=SC2086  # FORM holds several arguments
  one "sloshing2d_$form" cases/sloshing2d.toml --set output.interval=6 ${FORM[$form]}
  for l0 in ${SPACINGS:-0.01 0.005}; do
    one "wavemaker2d_${form}_$l0" cases/wavemaker2d.toml --end-time 4.5 --set output.interval=4.5 \
      --set particles.spacing="$l0" --set fluid.size="[4.49,$(awk -v h="$l0" 'BEGIN { printf "%.5f", 0.2 - h / 2 }')]" \
      ${FORM[$form]}
  done
  one "dambreak_$form" cases/dambreak.toml ${FORM[$form]}
done

#!/usr/bin/env bash
# Dam break at growing sizes on one GPU (finer spacing, same tank): time per step,
# particle-steps per second, GPU bytes per particle. Writes $OUT/scale_*.md/json.
#   usage: profiling/scale.sh [SPACING...]   (default: 225k, 1M, 10M, 57M particles)
# Whole steps only (--steps-only), thread and list engines.
set -uo pipefail
cd "$(dirname "$0")/.."
BUILD=${BUILD:-build-gpu}
OUT=${OUT:-$BUILD/out}
mkdir -p "$OUT"
spacings=("$@")
[ ${#spacings[@]} -eq 0 ] && spacings=(0.005 0.0028 0.0012 0.00065)
for h in "${spacings[@]}"; do
  "$BUILD/profiling/mpsflow-bench" cases/dambreak.toml --set particles.spacing="$h" \
    --steps "${STEPS:-20}" --cpu-steps 0 --steps-only --markdown "$OUT/scale_$h.md" \
    --json "$OUT/scale_$h.json" | grep -E "^###|whole step" || echo "spacing $h failed"
done

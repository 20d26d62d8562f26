#!/usr/bin/env bash
# Every kernel of a stretch of steps in Nsight Compute, from a checkpoint of a run at
# step FROM (the dam break's violent phase by default): each kernel's duration, grid and
# registers, and their sums by name. Host-stepped (ncu profiles a graph's kernel nodes one
# by one, serialised: the gaps between kernels are not in these figures).
#   usage: [ENGINE=NAME] profiling/step_kernels.sh [BUILD_DIR] [CASE] [FROM] [STEPS] [OUT_DIR]
set -euo pipefail
build=${1:-build}
case_file=${2:-cases/dambreak.toml}
from=${3:-10000}
steps=${4:-28}
out=${5:-/tmp/step_kernels}
mkdir -p "$out"
engine=()
[ -n "${ENGINE:-}" ] && engine=(--engine "$ENGINE")
"$build/mpsflow" run "$case_file" --backend cuda "${engine[@]}" --steps "$from" --checkpoint-every "$from" \
  --set output.interval=100 --out "$out/run" --overwrite --quiet
checkpoint=$(ls -t "$out"/run/checkpoint_*.h5 | head -1)
ncu --clock-control none --metrics gpu__time_duration.sum,launch__grid_size,launch__registers_per_thread \
  --csv "$build/mpsflow" run --restart "$checkpoint" --backend cuda "${engine[@]}" --host-steps \
  --steps $((from + steps)) --out "$out/run" --quiet > "$out/kernels.csv" 2> "$out/ncu.err" || true
python3 - "$out/kernels.csv" "$steps" <<'PY'
import csv, sys, collections
rows = [r for r in csv.reader(l for l in open(sys.argv[1]) if l.startswith('"'))]
head, rows = rows[0], rows[1:]
ix = {k: head.index(k) for k in ("ID", "Kernel Name", "Metric Name", "Metric Value")}
kern = collections.OrderedDict()
for r in rows:
    k = kern.setdefault(r[ix["ID"]], {"name": r[ix["Kernel Name"]][:90]})
    k[r[ix["Metric Name"]]] = r[ix["Metric Value"]].replace(",", "")
steps = int(sys.argv[2])
total = collections.defaultdict(lambda: [0, 0.0])
for k in kern.values():
    t = float(k.get("gpu__time_duration.sum", 0))  # ns
    total[k["name"]][0] += 1
    total[k["name"]][1] += t
print("kernels profiled:", len(kern), " steps:", steps)
print("%-90s %6s %10s %10s" % ("kernel", "count", "sum us", "us/step"))
for name, (n, t) in sorted(total.items(), key=lambda a: -a[1][1]):
    print("%-90s %6d %10.1f %10.2f" % (name, n, t / 1e3, t / 1e3 / steps))
print("all: %.1f us a step" % (sum(t for _, t in total.values()) / 1e3 / steps))
PY
tail -3 "$out/ncu.err"

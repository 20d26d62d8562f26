#!/usr/bin/env bash
# Issue check on a GPU machine: cases/dambreak.toml (225k particles) runs 1 s of physical
# time on the GPU; the CPU path runs the same case to CPU_END (default 0.1 s: 1 s takes
# hours on the CPU); their surge fronts are compared at every common snapshot, and the
# GPU's against the experiment. Needs a build (BUILD, default build-gpu).
set -uo pipefail
cd "$(dirname "$0")/.."
BUILD=${BUILD:-build-gpu}
OUT=${OUT:-$BUILD/out}
CPU_END=${CPU_END:-0.1}
mkdir -p "$OUT"
py=python3
[ -x /usr/bin/python3 ] && /usr/bin/python3 -c "import h5py" 2>/dev/null && py=/usr/bin/python3
# dambreak.toml: a = 46 l0 = 0.23 m, back wall face at -0.5 l0, l0 = 5 mm, tank 150 l0 long
front() {
  $py tools/surge_front.py "$1" --a 0.23 --x0 -0.0025 --l0 0.005 --tank-length 3.26 \
    --csv "$2" ${3:+--experiment "$3"} ${4:+--plot "$4"}
}
t0=$(date +%s)
"$BUILD/mpsflow" run cases/dambreak.toml --backend cuda --out "$BUILD/db_gpu" --overwrite
t1=$(date +%s)
echo "GPU 1 s of dambreak.toml: $((t1 - t0)) s wall"
"$BUILD/mpsflow" run cases/dambreak.toml --backend cpu --end-time "$CPU_END" --out "$BUILD/db_cpu" \
  --overwrite --quiet
echo "CPU to $CPU_END s: $(( $(date +%s) - t1 )) s wall"
# The experiment's points (EXPERIMENT, default the copy in validation/data); without them
# only CPU and GPU are compared.
EXPERIMENT=${EXPERIMENT:-validation/data/martin_moyce_1952_surge_front.csv}
[ -f "$EXPERIMENT" ] || { echo "no $EXPERIMENT: GPU front not compared with the experiment"; EXPERIMENT=; }
front "$BUILD/db_gpu" "$OUT/front_gpu.csv" "$EXPERIMENT" "${EXPERIMENT:+$OUT/front_gpu.png}"
front "$BUILD/db_cpu" "$OUT/front_cpu.csv"
$py - "$OUT/front_cpu.csv" "$OUT/front_gpu.csv" <<'PY'
import csv, sys
def rows(p):
    with open(p) as f:
        return {round(float(r["time"]), 6): float(r["Z"]) for r in csv.DictReader(l for l in f if not l.startswith("#"))}
cpu, gpu = rows(sys.argv[1]), rows(sys.argv[2])
common = sorted(set(cpu) & set(gpu))
worst = max(abs(gpu[t] - cpu[t]) / cpu[t] for t in common)
for t in common:
    print(f"t={t:.3f}  Z cpu {cpu[t]:.4f}  gpu {gpu[t]:.4f}")
print(f"surge front, CPU vs GPU over {len(common)} snapshots: largest relative difference {worst:.2%}")
PY
cp "$BUILD/db_gpu/run.log" "$OUT/run_gpu.log"; cp "$BUILD/db_cpu/run.log" "$OUT/run_cpu.log"

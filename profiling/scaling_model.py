#!/usr/bin/env python3
"""Time per step of the dam break on N GPUs, from measured inputs (docs/scaling.md).

t_step = t_compute + t_halo without overlap, and max(t_compute, t_halo) at best with the
split stages (parallel.halo = "slots": each stage's rest computes while its values travel):
  t_compute = (particles / ranks) * imbalance / R
  t_halo    = exchanges * latency + halo_max * bytes_per_copy / bandwidth
Every input is printed with its source; run `profiling/scaling_model.py` to rebuild the
table of docs/scaling.md.
"""

# Measured on one GPU (profiling/RESULTS.md, seventeenth session, call 3, H100): the
# default engine over the first 2,000 steps of dambreak.toml at 9.6M particles, every
# rebuild included: 7.557 ms a step, 1.27e9 particle-steps/s.
RATE = 9.629544e6 / 7.557e-3  # particle-steps per second per GPU, rebuilds included

# Bytes of one halo copy per step on the slots path (parallel.halo = "slots", the
# default; docs/scaling.md): between rebuilds, position and velocity three times (after
# the prediction, the collision and the corrector) for the fluid copies alone (walls move
# only between steps), 6 single-precision reals each, and pressure, number density and
# compression once for every copy. At a rebuild the copy's whole record travels too
# (kParticleRecordBytes, include/mps/particles.hpp: position, velocity, pressure, number
# density, compression, type, body, id = 47 B).
# The fluid's share of the copies, from the busiest rank's bytes a step before and after
# the fluid-only refreshes (RESULTS.md, nineteenth session, H200, 2 ranks, 300 steps with
# 3 rebuilds): 684.1 kB = C (84 + 47 * 3 / 300), 537.6 kB = C (12 + 72 f + 47 * 3 / 300).
FLUID_SHARE = ((537.6 / 684.1) * (84 + 47 * 3 / 300) - 12 - 47 * 3 / 300) / 72
BYTES_REFRESH = 3 * 6 * 4 * FLUID_SHARE + 3 * 4
RECORD = 12 + 12 + 4 + 4 + 4 + 1 + 2 + 8
# The halo rebuilt every step (the CPU path's sort every step), and rebuilt with the
# lists (one rebuild every 7.30 steps in the full run, RESULTS.md seventeenth session).
BYTES_FULL = RECORD + BYTES_REFRESH
BYTES_KEPT = RECORD / 7.30 + BYTES_REFRESH
EXCHANGES = 4  # step begin, after prediction, after collision, after density

# Links (vendor figures, per GPU and direction): NVLink 4 on H100 SXM, 450 GB/s; one
# 400 Gb/s NDR InfiniBand port per GPU (DGX H100), 50 GB/s. Latency of one exchange
# round (non-blocking to all peers, CUDA-aware MPI): 5 us within a host, 10 us across
# hosts (typical published MPI GPU-to-GPU latencies; not measured here).
LINKS = {"8 GPUs, one host (NVLink)": (450e9, 5e-6), "64 GPUs, 8 hosts (InfiniBand)": (50e9, 10e-6)}

# Halo copies received by the busiest rank, bisection (each cut across the axis with the
# least work beside it), on the initial particles of cases/dambreak.toml
# (mpsflow-halo-volume, docs/scaling.md), at the finest spacing this machine holds
# (l0 = 1.25 mm, 8.64M particles): 8 ranks 82,860 (work imbalance 1.010), 64 ranks
# 48,219 (1.062). A halo is a surface: scaled by (l0_ref / l0)^2, with
# the fluid count (6.87M at 1.25 mm) scaling as (l0_ref / l0)^3.
HALO_REF = {8: (82860, 1.010), 64: (48219, 1.062)}
FLUID_REF, TOTAL_REF = 6.87076e6, 8.63842e6


def halo_at(total, ranks):
    scale = (total / TOTAL_REF) ** (1 / 3)  # l0_ref / l0
    copies, imbalance = HALO_REF[ranks]
    return copies * scale**2, imbalance


def main():
    print(f"R = {RATE:.3g} particle-steps/s per GPU; fluid share of the halo {FLUID_SHARE:.3f}; "
          f"{BYTES_FULL:.1f} B per halo copy per step "
          f"rebuilt every step, {BYTES_KEPT:.1f} B with the halo kept between rebuilds")
    print("| GPUs | particles | per GPU | compute | halo copies (busiest) | halo rebuilt "
          "every step | halo kept between rebuilds | step | step, halo kept | step, halo hidden | "
          "efficiency |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for (label, (bandwidth, latency)), ranks in zip(LINKS.items(), (8, 64)):
        for total in (225e6, 2e9):
            copies, imbalance = halo_at(total, ranks)
            compute = total / ranks * imbalance / RATE
            halo = [EXCHANGES * latency + copies * b / bandwidth for b in (BYTES_FULL, BYTES_KEPT)]
            ideal = total / ranks / RATE
            print(f"| {label} | {total:.3g} | {total / ranks:.3g} | {compute * 1e3:.1f} ms | "
                  f"{copies:.3g} | {halo[0] * 1e3:.2f} ms | {halo[1] * 1e3:.2f} ms | "
                  f"{(compute + halo[0]) * 1e3:.1f} ms | {(compute + halo[1]) * 1e3:.1f} ms | "
                  f"{max(compute, halo[1]) * 1e3:.1f} ms | {ideal / (compute + halo[0]):.0%} |")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""The water against a wall and the pressure at its foot, from an mpsflow output folder.

For the 2D dam break's P1 question (docs/physics.md, Open questions, "P1 pressure"):
in each snapshot, the fluid particles within WIDTH of a vertical wall at x = WALL (on its
low-x side) form a column; its weight per unit width, in p* = p / (rho g H), is what its
foot would carry at rest (N l0^2 / WIDTH / H), against the mean equation-of-state
pressure of its particles below 2 l0 (the pressure sensor's particles), the column's top
and the mean pressure of the wall particles beside that foot. The time means over a t*
window (t* = t sqrt(g / H)) compare the pressure with the water that stands there.

    tools/wall_column.py OUT --wall 3.22 --height 0.6 --widths 1 2 4 --window 3 5.5
"""
import argparse
import glob
import math
import os
import sys

import h5py
import numpy as np

FLUID, WALL = 0, 1


def snapshots(out):
    """(time, positions, types, pressures) of every snapshot of OUT, in order."""
    for path in sorted(glob.glob(os.path.join(out, "snap_*.h5"))):
        with h5py.File(path, "r") as f:
            yield (float(f.attrs["time"]), f["position"][:, :2].astype(np.float64), f["type"][:],
                   f["pressure"][:].astype(np.float64))


def column(x, y, kind, p, wall, width, l0, H, p_ref):
    """(weight p*, foot pressure p*, top / H, wall pressure p*) of the column of one
    snapshot; nan where it has no particle."""
    fluid = (kind == FLUID) & (x > wall - width) & (x < wall)
    foot = fluid & (y < 2 * l0)
    beside = (kind == WALL) & (x > wall) & (x < wall + l0) & (y > 0) & (y < 2 * l0)
    mean = lambda v: v.mean() if len(v) else math.nan
    top = (y[fluid].max() + 0.5 * l0) / H if fluid.any() else math.nan
    return (fluid.sum() * l0 * l0 / width / H, mean(p[foot]) / p_ref, top, mean(p[beside]) / p_ref)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out", help="mpsflow output folder (snap_*.h5)")
    ap.add_argument("--spacing", type=float, required=True, help="l0 [m]")
    ap.add_argument("--wall", type=float, default=3.22, help="x of the wall's face [m]")
    ap.add_argument("--height", type=float, default=0.6, help="H [m], the column's initial height")
    ap.add_argument("--widths", type=float, nargs="+", default=[1, 2, 4], help="in l0")
    ap.add_argument("--window", type=float, nargs=2, default=[3.0, 5.5], help="t* range")
    ap.add_argument("--rho", type=float, default=1000.0)
    ap.add_argument("--g", type=float, default=9.81)
    a = ap.parse_args()
    l0, H = a.spacing, a.height
    p_ref, scale = a.rho * a.g * H, math.sqrt(a.g / H)
    rows = []
    for t, r, kind, p in snapshots(a.out):
        if a.window[0] <= t * scale <= a.window[1]:
            rows.append([column(r[:, 0], r[:, 1], kind, p, a.wall, w * l0, l0, H, p_ref)
                         for w in a.widths])
    if not rows:
        sys.exit(f"{a.out}: no snapshot in t* {a.window}")
    mean = np.nanmean(np.array(rows), axis=0)
    print(f"{a.out}: {len(rows)} snapshots in t* {a.window[0]}-{a.window[1]}, means")
    print("width [l0]  weight p*  foot p*  foot/weight  top/H  wall beside foot p*")
    for w, (weight, foot, top, beside) in zip(a.widths, mean):
        print(f"{w:10g}  {weight:9.3f}  {foot:7.3f}  {foot / weight:11.3f}  {top:5.2f}  {beside:7.3f}")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Scatter plot of one mpsflow snapshot: fluid coloured by pressure or speed."""
import argparse
import glob
import os
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

FLUID, WALL, DUMMY = 0, 1, 2
AXES = {"x": 0, "y": 1, "z": 2}


def resolve(path):
    """A snapshot file, or the newest snapshot of a folder."""
    if not os.path.isdir(path):
        return path
    files = sorted(glob.glob(os.path.join(path, "snap_*.h5")))
    if not files:
        sys.exit(f"no snap_*.h5 in {path}")
    return files[-1]


def load(path):
    with h5py.File(path, "r") as f:
        data = {k: f[k][:] for k in ("position", "velocity", "pressure", "type")}
        data.update({k: f.attrs[k] for k in ("time", "step", "dim")})
    return data


def plane(view, dim):
    """Horizontal and vertical position columns; 2D runs live in the x-y plane."""
    if dim == 2:
        return 0, 1
    return AXES[view[0]], AXES[view[1]]


def select(data, view, slab):
    """Mask of particles to draw: active ones, optionally inside a slab of the hidden axis."""
    keep = data["type"] >= 0  # inactive particles (-1) are omitted
    if slab is not None and data["dim"] == 3:
        hidden = ({0, 1, 2} - set(plane(view, 3))).pop()
        keep &= (data["position"][:, hidden] >= slab[0]) & (data["position"][:, hidden] <= slab[1])
    return keep


def render(data, out, color, view, slab, size):
    h, v = plane(view, data["dim"])
    keep = select(data, view, slab)
    pos, kind = data["position"][keep], data["type"][keep]
    field = (data["pressure"][keep] if color == "pressure"
             else np.linalg.norm(data["velocity"][keep], axis=1))
    s = size if size else float(np.clip(2e4 / max(len(pos), 1), 0.05, 20))

    fig, ax = plt.subplots(figsize=(10, 6))
    for t, shade in ((DUMMY, "0.85"), (WALL, "0.5")):
        m = kind == t
        ax.scatter(pos[m, h], pos[m, v], s=s, c=shade, marker="s", linewidths=0)
    m = kind == FLUID
    sc = ax.scatter(pos[m, h], pos[m, v], s=s, c=field[m], cmap="viridis", linewidths=0)
    fig.colorbar(sc, ax=ax, label="pressure [Pa]" if color == "pressure" else "speed [m/s]")
    names = "xyz"
    ax.set(xlabel=f"{names[h]} [m]", ylabel=f"{names[v]} [m]", aspect="equal",
           title=f"t = {data['time']:.4f} s (step {data['step']})")
    fig.tight_layout()
    fig.savefig(out, dpi=150)


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("snapshot", help="snap_NNNNNN.h5, or a folder (renders the newest)")
    parser.add_argument("out", help="output PNG")
    parser.add_argument("--color", choices=("pressure", "speed"), default="pressure")
    parser.add_argument("--view", choices=("xz", "xy"), default="xz",
                        help="3D only: xz = side view (y projected away), xy = top view")
    parser.add_argument("--slab", type=float, nargs=2, metavar=("MIN", "MAX"),
                        help="3D only: draw particles whose hidden coordinate is in [MIN, MAX]")
    parser.add_argument("--size", type=float, help="marker size in points^2 (default from N)")
    args = parser.parse_args()
    path = resolve(args.snapshot)
    render(load(path), args.out, args.color, args.view, args.slab, args.size)
    print(f"{path} -> {args.out}")


if __name__ == "__main__":
    main()

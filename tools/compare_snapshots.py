#!/usr/bin/env python3
"""Compare two mpsflow snapshots particle by particle (matched by id).

usage: compare_snapshots.py A.h5 B.h5 --l0 L0
Prints both active counts, whether the ids agree, and the largest position difference
in units of l0. Exit code 1 when the ids or the active counts differ.
"""
import argparse
import sys

import h5py
import numpy as np


def load(path):
    with h5py.File(path, "r") as f:
        order = np.argsort(f["id"][:])
        return (f["id"][:][order], f["position"][:][order], f["type"][:][order],
                float(f.attrs["time"]))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--l0", type=float, required=True)
    args = ap.parse_args()
    ida, pa, ta, tia = load(args.a)
    idb, pb, tb, tib = load(args.b)
    same_ids = len(ida) == len(idb) and bool(np.all(ida == idb))
    active_a, active_b = int(np.sum(ta >= 0)), int(np.sum(tb >= 0))
    print(f"time {tia:.6f} / {tib:.6f}; active {active_a} / {active_b}; ids agree: {same_ids}")
    if not same_ids:
        return 1
    diff = np.linalg.norm(pa.astype(np.float64) - pb.astype(np.float64), axis=1) / args.l0
    print(f"largest position difference {diff.max():.3e} l0, mean {diff.mean():.3e} l0")
    return 0 if active_a == active_b else 1


if __name__ == "__main__":
    sys.exit(main())

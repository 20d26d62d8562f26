#!/usr/bin/env python3
"""Checks that two mpsflow snapshots or checkpoints hold bit-identical particle data.

usage: bit_identical.py A.h5 B.h5
Every dataset of A must exist in B with the same shape, type and bytes (in file order,
so the particle order must agree too), and the time, step and dt attributes must be
equal. Prints one line per dataset; exit code 1 on the first difference found.
"""
import sys

import h5py
import numpy as np


def main():
    if len(sys.argv) != 3:
        print(__doc__)
        return 2
    ok = True
    with h5py.File(sys.argv[1], "r") as a, h5py.File(sys.argv[2], "r") as b:
        for name in sorted(a.keys()):
            x = a[name][()]
            if name not in b:
                print(f"{name}: missing in {sys.argv[2]}")
                ok = False
                continue
            y = b[name][()]
            same = x.shape == y.shape and x.dtype == y.dtype and np.array_equal(
                np.frombuffer(np.ascontiguousarray(x).tobytes(), np.uint8),
                np.frombuffer(np.ascontiguousarray(y).tobytes(), np.uint8))
            print(f"{name}: {'identical' if same else 'DIFFERENT'} {x.shape} {x.dtype}")
            ok = ok and same
        for attr in ("time", "step", "dt"):
            if attr in a.attrs:
                same = attr in b.attrs and a.attrs[attr] == b.attrs[attr]
                print(f"@{attr}: {'identical' if same else 'DIFFERENT'} {a.attrs[attr]}")
                ok = ok and same
    print("bit-identical" if ok else "NOT bit-identical")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

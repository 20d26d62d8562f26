#!/usr/bin/env python3
"""Plot the probes of an mpsflow run (OUT/probes.csv) as time series, one panel each.

usage: plot_probes.py PROBES.csv OUT.png [--reference REF.csv] [--only NAME ...]
A reference CSV (e.g. an experiment) is drawn over the probe of the same column name;
its first column is time [s].
"""
import argparse
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read(path):
    with open(path, newline="") as f:
        rows = [r for r in csv.reader(line for line in f if not line.startswith("#"))]
    header, data = rows[0], rows[1:]
    columns = {name: [] for name in header}
    for row in data:
        for name, value in zip(header, row):
            columns[name].append(float(value) if value.strip() else float("nan"))
    return header, columns


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("probes")
    ap.add_argument("png")
    ap.add_argument("--reference")
    ap.add_argument("--only", nargs="*")
    args = ap.parse_args()
    header, cols = read(args.probes)
    names = [h for h in header[1:] if not args.only or h.split(" [")[0] in args.only]
    if not names:
        print("no probes to plot", file=sys.stderr)
        return 1
    ref = read(args.reference) if args.reference else None
    fig, axes = plt.subplots(len(names), 1, figsize=(7, 2.4 * len(names)), sharex=True,
                             squeeze=False)
    t = cols[header[0]]
    for ax, name in zip(axes[:, 0], names):
        ax.plot(t, cols[name], label="mpsflow")
        if ref and name in ref[1]:
            ax.plot(ref[1][ref[0][0]], ref[1][name], "k.", label="reference")
            ax.legend()
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel(header[0])
    fig.tight_layout()
    fig.savefig(args.png, dpi=120)
    print(f"wrote {args.png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

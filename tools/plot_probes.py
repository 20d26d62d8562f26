#!/usr/bin/env python3
"""Plot the probes of an mpsflow run (OUT/probes.csv) as time series, one panel each.

usage: plot_probes.py PROBES.csv OUT.png [--reference REF.csv] [--only NAME ...]
                      [--nondim H [--rho RHO] [--g G]] [--match NAME=REFCOLUMN ...]
                      [--window T0 T1] [--onset LEVEL] [--label TEXT]
                      [--also OTHER.csv=LABEL ...] [--ylim LO HI] [--xlim LO HI]
A reference CSV (e.g. an experiment) is drawn over the probe of the same column name
(or the column --match names); its first column is time.
--nondim H plots dam-break units: t* = t sqrt(g/H), and pressures [Pa] as
p* = p / (rho g H) (the reference must then be in t* and p*).
--window T0 T1 prints each plotted probe's mean over T0 <= t <= T1 (in the plotted
time unit) and, with a reference, the reference's mean (trapezoidal, linear between its
points); --onset LEVEL prints the first time each crosses LEVEL (linear interpolation).
--also draws other runs' probes of the same names beside (e.g. another resolution),
--ylim / --xlim fix the axes (an impact's spike otherwise sets the scale).
"""
import argparse
import csv
import math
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


def window_mean(t, v, t0, t1):
    """Trapezoidal mean of the piecewise-linear v(t) over [t0, t1] (NaN samples as 0)."""
    grid = [t0 + (t1 - t0) * k / 2000 for k in range(2001)]
    values = [interpolate(t, v, x) for x in grid]
    return sum(0.5 * (a + b) for a, b in zip(values, values[1:])) / 2000


def interpolate(t, v, x):
    for k in range(1, len(t)):
        if t[k] >= x:
            a, b = v[k - 1], v[k]
            a = 0.0 if math.isnan(a) else a
            b = 0.0 if math.isnan(b) else b
            f = (x - t[k - 1]) / (t[k] - t[k - 1]) if t[k] > t[k - 1] else 1.0
            return a + f * (b - a)
    return float("nan")


def onset(t, v, level):
    for k in range(1, len(t)):
        a = 0.0 if math.isnan(v[k - 1]) else v[k - 1]
        if not math.isnan(v[k]) and a < level <= v[k]:
            return t[k - 1] + (level - a) / (v[k] - a) * (t[k] - t[k - 1])
    return float("nan")


def scaled(args, t, values, name):
    """Time and values in the plotted units (t*, p* with --nondim)."""
    if not args.nondim:
        return t, values
    t = [x * math.sqrt(args.g / args.nondim) for x in t]
    if name.endswith("[Pa]"):
        values = [p / (args.rho * args.g * args.nondim) for p in values]
    return t, values


def summarise(args, name, t, values, ref, ref_name):
    """Prints the --window mean and the --onset time of one run's probe (and the
    reference's)."""
    have_ref = ref is not None and ref_name in ref[1]
    rt, rv = (ref[1][ref[0][0]], ref[1][ref_name]) if have_ref else (None, None)
    if args.window:
        t0, t1 = args.window
        line = f"{name}: mean over [{t0}, {t1}] {window_mean(t, values, t0, t1):.4g}"
        if have_ref:
            line += f", reference {window_mean(rt, rv, t0, t1):.4g}"
        print(line)
    if args.onset is not None:
        line = f"{name}: first crosses {args.onset} at {onset(t, values, args.onset):.4g}"
        if have_ref:
            line += f", reference at {onset(rt, rv, args.onset):.4g}"
        print(line)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("probes")
    ap.add_argument("png")
    ap.add_argument("--reference")
    ap.add_argument("--only", nargs="*")
    ap.add_argument("--nondim", type=float, metavar="H")
    ap.add_argument("--rho", type=float, default=1000.0)
    ap.add_argument("--g", type=float, default=9.81)
    ap.add_argument("--match", nargs="*", default=[], metavar="NAME=REFCOLUMN")
    ap.add_argument("--window", nargs=2, type=float, metavar=("T0", "T1"))
    ap.add_argument("--onset", type=float, metavar="LEVEL")
    ap.add_argument("--label", default="mpsflow")
    ap.add_argument("--also", nargs="*", default=[], metavar="OTHER.csv=LABEL")
    ap.add_argument("--ylim", nargs=2, type=float, metavar=("LO", "HI"))
    ap.add_argument("--xlim", nargs=2, type=float, metavar=("LO", "HI"))
    args = ap.parse_args()
    header, cols = read(args.probes)
    names = [h for h in header[1:] if not args.only or h.split(" [")[0] in args.only]
    if not names:
        print("no probes to plot", file=sys.stderr)
        return 1
    ref = read(args.reference) if args.reference else None
    match = dict(m.split("=", 1) for m in args.match)
    time_label = "t sqrt(g/H)" if args.nondim else header[0]
    runs = [(args.label, header, cols)]
    for other in args.also:
        path, _, other_label = other.partition("=")
        runs.append((other_label or path,) + read(path))
    fig, axes = plt.subplots(len(names), 1, figsize=(7, 2.4 * len(names)), sharex=True,
                             squeeze=False)
    for ax, name in zip(axes[:, 0], names):
        short = name.split(" [")[0]
        label = short + " p/(rho g H)" if args.nondim and name.endswith("[Pa]") else name
        for run_label, run_header, run_cols in runs:
            if name not in run_cols:
                continue
            t, values = scaled(args, run_cols[run_header[0]], run_cols[name], name)
            ax.plot(t, values, lw=0.8, label=run_label)
            summarise(args, f"{short} ({run_label})", t, values, ref, match.get(short, name))
        ref_name = match.get(short, name)
        if ref is not None and ref_name in ref[1]:
            ax.plot(ref[1][ref[0][0]], ref[1][ref_name], "k.-", lw=0.8, label="reference")
        if len(runs) > 1 or (ref is not None and ref_name in ref[1]):
            ax.legend()
        if args.ylim:
            ax.set_ylim(*args.ylim)
        if args.xlim:
            ax.set_xlim(*args.xlim)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel(time_label)
    fig.tight_layout()
    fig.savefig(args.png, dpi=120)
    print(f"wrote {args.png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

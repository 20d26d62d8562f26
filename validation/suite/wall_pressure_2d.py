"""2D dam break: pressure at sensor P1 on the far wall against De Courcy et al. (2024).

The case is `cases/dambreak2d_pressure.toml` (Marrone et al. 2011 set-up: column H high
and 2H wide, P1 on the far wall near the floor), from the geometry branch; its probe
whose name starts with "P1" is compared with the reference in t* = t sqrt(g/H),
p* = p/(rho g H): the arrival time of the first impact (p* first above 0.5) and the mean
relative error over t* 3-5.5, after the noisy impact peak (validation/data/README.md), of
the simulated P1 averaged over t* +-0.125 about each reference time (a time mean: the
particle pressure at a wall is noisy; the reference is a smooth envelope).
Until that case is in the tree the check is listed as pending. The case as shipped (c =
48.5 m/s = 20 sqrt(g H), as the reference) at l0 = H/60, H/120 and H/240; the quick
subset at H/30. The flow after the impact is chaotic (with the sum form of the gradient
and the walls' own pressure, four starts that differ by 1e-4 l0 read mean p* 0.56-1.01
at H/60; with the extrapolated wall pressure 1.18-1.22; with the case's minimum form
0.87-1.00), so at each spacing of the full suite the lattice
start has an ensemble beside it: ENSEMBLE_SEEDS starts with the fluid moved by up to
JITTER l0 (`particles.jitter`), whose mean trace is the check's figure and whose members'
spread is its uncertainty.
"""
import csv
import math
import os

from . import common
from .common import np

CASE = "cases/dambreak2d_pressure.toml"
WINDOW = (3.0, 5.5)  # t*: after the impact peak, before the second impact
HALF_WINDOW = 0.125  # t*: the simulated P1 is averaged over +-0.125 around each reference time
TARGET = 0.10  # mean relative error of p* in the window (the reference is digitised)
JITTER = 1e-4  # l0: the ensemble's starts differ at the rounding's scale, not the flow's
ENSEMBLE_SEEDS = (1, 2, 3)  # with the lattice start, four members at each spacing


def probe_series(run):
    """Time [s] and the P1 probe's pressure [Pa] from probes.csv."""
    with open(os.path.join(run.out, "probes.csv")) as f:
        rows = list(csv.reader(f))
    header = rows[0]
    column = next((k for k, h in enumerate(header) if h.strip().upper().startswith("P1")), None)
    if column is None:
        raise RuntimeError(f"{CASE}: no probe named P1... in probes.csv ({header})")
    data = [(float(r[0]), float(r[column])) for r in rows[1:] if r[column].strip()]
    return np.array(data).T


def column_height(run):
    """H: the [[fluid]] box's height (particles at (i + 1/2) l0 fill it exactly)."""
    fluid = run.physics["fluid"]
    block = fluid[0] if isinstance(fluid, list) else fluid
    return block["size"][run.dim - 1]


def spacings(quick):
    """The case's l0 = 0.01 (H/60), 0.005 (H/120) and 0.0025 (H/240); the CPU-size subset
    0.02 (H/30)."""
    return [0.02] if quick else [0.01, 0.005, 0.0025]


def spacing_run(l0):
    """(label, overrides) of the case at spacing l0 (shared with the surge-front check)."""
    return f"dambreak2d_pressure_{l0 * 1e3:g}mm", [f"particles.spacing={l0!r}"]


def ensemble(l0, quick):
    """(label, overrides) of the ensemble's members at spacing l0, the lattice start
    first (the quick subset: that one only)."""
    label, overrides = spacing_run(l0)
    seeds = () if quick else ENSEMBLE_SEEDS
    return [(label, overrides)] + [
        (f"{label}_seed{k}", overrides + [f"particles.jitter={JITTER!r}",
                                          f"particles.jitter_seed={k}"]) for k in seeds]


def variants(quick):
    """(label, overrides): every spacing's ensemble; the coarsest lattice start also with
    the smoothed output pressure."""
    runs = [member for l0 in spacings(quick) for member in ensemble(l0, quick)]
    first = spacing_run(spacings(quick)[0])
    runs.append((first[0] + "_smoothed", first[1] + ['output.pressure="smoothed"']))
    return runs


def planned(quick):
    """(label, case, overrides, end time) of every run of the check."""
    return [(label, CASE, overrides, None) for label, overrides in variants(quick)]


def window_mean(t, p, at, half):
    """Mean of p over |t - at| <= half, for each time in at."""
    return np.array([p[np.abs(t - a) <= half].mean() for a in at])


def run(ctx):
    if not os.path.exists(os.path.join(common.ROOT, CASE)):
        row = common.Row("2D wall pressure P1", "p* at P1 vs De Courcy et al. 2024", "-",
                         "pending", f"mean error <= {TARGET:.0%}", "pending")
        return common.Section("2D dam break: wall pressure at P1",
                              __doc__.split("\n", 2)[2].strip() +
                              f"\n\n**Pending**: `{CASE}` is not in this tree yet (geometry "
                              "branch).", [row], [])
    ref = common.read_csv(f"{common.DATA}/dambreak2d_pressure_P1_decourcy2024.csv")
    keep = (ref["t_star"] >= WINDOW[0]) & (ref["t_star"] <= WINDOW[1])
    plt = common.plt()
    fig, ax = plt.subplots(figsize=(6, 4))
    rows, lines = [], []
    members = {}  # spacing -> window means of its ensemble's members
    for label, overrides in variants(ctx.quick):
        run_ = ctx.run(label, CASE, overrides)
        l0 = run_.l0
        t, p = probe_series(run_)
        H = column_height(run_)
        rho = run_.physics["physics"].get("density", 1000.0)
        g = -run_.physics["physics"]["gravity"][1]
        t_star, p_star = t * math.sqrt(g / H), p / (rho * g * H)
        above = np.flatnonzero(p_star > 0.5)
        arrival = t_star[above[0]] if len(above) else float("nan")
        sim = window_mean(t_star, p_star, ref["t_star"][keep], HALF_WINDOW)
        err = np.abs(sim - ref["p_star"][keep]) / ref["p_star"][keep]
        if not label.endswith("_smoothed"):
            members.setdefault(l0, []).append(sim)
        if "_seed" in label:  # the ensemble's members enter its row, not a row each
            continue
        ax.plot(t_star, p_star, "-", lw=0.5, alpha=0.6, label=f"{label}")
        rows += [common.Row("2D wall pressure P1", f"p* mean relative error, t* {WINDOW}",
                            run_.label, f"{err.mean():.1%}", f"<= {TARGET:.0%}",
                            "pass" if err.mean() <= TARGET else "FAIL"),
                 common.Row("2D wall pressure P1", "first impact t* (p* > 0.5)", run_.label,
                            f"{arrival:.2f}", "reference 2.36-2.45", "info")]
        lines.append(f"- `{label}` (H/{H / l0:.0f}): mean relative error "
                     f"{err.mean():.1%} over {int(keep.sum())} points; first impact at "
                     f"t* = {arrival:.2f}.")
    for l0, sims in members.items():
        if len(sims) < 2:
            continue
        errs = [np.mean(np.abs(m - ref["p_star"][keep]) / ref["p_star"][keep]) for m in sims]
        mean = np.mean(sims, axis=0)
        err = np.mean(np.abs(mean - ref["p_star"][keep]) / ref["p_star"][keep])
        label = spacing_run(l0)[0] + f"_ensemble{len(sims)}"
        rows.append(common.Row("2D wall pressure P1",
                               f"p* mean relative error of the {len(sims)} starts' mean trace",
                               label, f"{err:.1%} (members {min(errs):.1%}-{max(errs):.1%})",
                               f"<= {TARGET:.0%}", "pass" if err <= TARGET else "FAIL"))
        lines.append(f"- `{label}` (l0 = {l0 * 1e3:g} mm): the mean of {len(sims)} starts "
                     f"(the lattice and {len(sims) - 1} moved by up to {JITTER:g} l0): "
                     f"mean relative error {err:.1%}; the members' own "
                     f"{min(errs):.1%}-{max(errs):.1%}; window-mean p* "
                     f"{np.mean(mean):.3f} against the reference's "
                     f"{np.mean(ref['p_star'][keep]):.3f}.")
    ax.plot(ref["t_star"], ref["p_star"], "ko", mfc="none", label="De Courcy et al. 2024")
    ax.set(xlabel=r"$t\sqrt{g/H}$", ylabel=r"$p/(\rho g H)$", xlim=(0, 7))
    ax.grid(alpha=0.3)
    ax.legend()
    image = f"{ctx.images}/wall_pressure_P1.png"
    fig.savefig(image, dpi=130)
    plt.close(fig)
    text = (__doc__.split("\n", 2)[2].strip() + "\n\n" + "\n".join(lines) +
            f"\n\n![P1]({common.relative_image(ctx, image)})")
    return common.Section("2D dam break: wall pressure at P1", text, rows, [image])

"""Hydrostatic pressure: a tank at rest against the weight of the water above, every layer.

Reference: in water at rest the pressure at a point is the weight per unit area of the
water above it, p = rho g h, whatever the compressibility (vertical walls, level
surface). Each fluid particle carries the mass rho l0^dim; ranking the particles by
height, the water above particle i weighs g m (N_above + 1/2) over the tank's cross
section, i.e. h_i = (N_above + 1/2) l0 / (particles per layer). On the initial lattice
this is rho g (H - z) with H the surface (top particle centre + l0/2); it stays exact
when the particles rearrange or the surface settles. The layers are one l0 thick (by
height), the pressures averaged over the snapshots after the start-up transient.
"""
from . import common
from .common import np

TARGET = 0.03  # issue 14: every layer within 3 % of rho g H, the bottom layer within 3 %
SETTLE = 0.1  # [s] start-up transient: sound crosses H = 0.2 m in 0.013 s at c = 15 m/s
END = 0.4  # [s]


# The accuracy options against the cases as shipped (extrapolated wall pressure).
VARIANTS = [("", []), ("_wall_density", ['physics.wall_pressure="density"']),
            ("_smoothed", ['output.pressure="smoothed"'])]


def resolutions(quick):
    """(label, case, overrides) of the runs: 3D and 2D tanks at two spacings each (the
    CPU-size subset: 3D at one), the options compared at the coarser spacing."""
    ship3, ship2 = "cases/hydrostatic.toml", "validation/cases/hydrostatic_2d.toml"
    every = ["output.interval=0.01"]
    runs = [(f"hydrostatic_3d_10mm{v}", ship3, every + o) for v, o in VARIANTS[:2 if quick else 3]]
    if not quick:
        runs.append(("hydrostatic_3d_5mm", ship3,
                     every + ["particles.spacing=0.005", "fluid.size=[0.1,0.1,0.1975]"]))
    runs += [(f"hydrostatic_2d_5mm{v}", ship2, every + o) for v, o in VARIANTS]
    runs.append(("hydrostatic_2d_2.5mm", ship2,
                 every + ["particles.spacing=0.0025", "fluid.size=[0.1,0.19875]"]))
    return runs


def planned(quick):
    """(label, case, overrides, end time) of every run of the check."""
    return [(label, case, overrides, END) for label, case, overrides in resolutions(quick)]


def weight_depth(z, per_layer, l0):
    """h_i = (N_above + 1/2) l0 / particles per layer, N_above ranked by height."""
    order = np.argsort(-z, kind="stable")
    rank = np.empty(len(z))
    rank[order] = np.arange(len(z))
    return (rank + 0.5) * l0 / per_layer


def layer_profile(run, settle):
    """Per layer (bottom first): mean height, measured and reference pressure [Pa]."""
    dim, l0 = run.dim, run.l0
    rho = run.physics["physics"].get("density", 1000.0)
    g = -run.physics["physics"]["gravity"][dim - 1]
    vertical = dim - 1
    sums = {}
    per_layer = None
    samples = 0
    scatter = []
    for snap in common.snapshots(run.out, settle):
        fluid = snap["type"] == common.FLUID
        z = snap["position"][fluid, vertical]
        if per_layer is None:
            per_layer = round(run.physics["tank"]["interior"][0] / l0)
            if dim == 3:
                per_layer *= round(run.physics["tank"]["interior"][1] / l0)
        reference = rho * g * weight_depth(z, per_layer, l0)
        layer = np.rint(z / l0).astype(int)
        pressure = snap["pressure"][fluid]
        for k, zz, p, ref in zip(layer, z, pressure, reference):
            s = sums.setdefault(k, np.zeros(4))
            s += (zz, p, ref, 1)
        # noise: the scatter of the particle pressures about rho g h_i, the mean bias removed
        scatter.append(np.sqrt(np.mean((pressure - reference) ** 2 -
                                       np.mean(pressure - reference) ** 2)))
        samples += 1
    if samples == 0:
        raise RuntimeError(f"{run.label}: no snapshot after t = {settle} s")
    layers = sorted(sums)
    table = np.array([sums[k][:3] / sums[k][3] for k in layers])
    total_depth = len(z) / per_layer * l0  # H of the water at the reference density
    return {"z": table[:, 0], "p": table[:, 1], "ref": table[:, 2], "samples": samples,
            "pressure_scale": rho * g * total_depth, "scatter": float(np.mean(scatter))}


def errors(profile):
    """Bottom layer relative error, worst and mean layer error against rho g H."""
    scaled = (profile["p"] - profile["ref"]) / profile["pressure_scale"]
    return {"bottom": profile["p"][0] / profile["ref"][0] - 1, "worst": np.max(np.abs(scaled)),
            "mean": np.mean(np.abs(scaled)), "worst_layer": int(np.argmax(np.abs(scaled)))}


def plot(ctx, runs, profiles):
    plt = common.plt()
    fig, axes = plt.subplots(1, len(runs), figsize=(3.6 * len(runs), 4.2), squeeze=False)
    for ax, run, prof in zip(axes[0], runs, profiles):
        scale = prof["pressure_scale"]
        ax.plot(prof["ref"] / scale, prof["z"], "-", color="k",
                label=r"$\rho g h$ (weight above)")
        ax.plot(prof["p"] / scale, prof["z"], "o", mfc="none", ms=4, label="mpsflow (time mean)")
        ax.fill_betweenx(prof["z"], prof["ref"] / scale - TARGET, prof["ref"] / scale + TARGET,
                         color="0.85", label=r"$\pm$3 % of $\rho g H$")
        ax.set(xlabel=r"$p / (\rho g H)$", ylabel="height [m]", title=run.label)
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    path = f"{ctx.images}/hydrostatic.png"
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def run(ctx):
    runs = [ctx.run(label, case, overrides, end_time=END)
            for label, case, overrides in resolutions(ctx.quick)]
    profiles = [layer_profile(r, SETTLE) for r in runs]
    rows, lines = [], []
    for r, prof in zip(runs, profiles):
        e = errors(prof)
        ok = abs(e["bottom"]) <= TARGET and e["worst"] <= TARGET
        rows.append(common.Row("hydrostatic", "bottom layer p / (rho g h) - 1", r.label,
                               f"{e['bottom']:+.1%}", "within 3 %",
                               "pass" if abs(e["bottom"]) <= TARGET else "FAIL"))
        rows.append(common.Row("hydrostatic", "worst layer |p - rho g h| / (rho g H)", r.label,
                               f"{e['worst']:.1%} (layer {e['worst_layer']})", "<= 3 %",
                               "pass" if e["worst"] <= TARGET else "FAIL"))
        rows.append(common.Row("hydrostatic", "particle scatter about rho g h / (rho g H)",
                               r.label, f"{prof['scatter'] / prof['pressure_scale']:.1%}",
                               "info", "info"))
        per_layer = ", ".join(f"{p / ref:.3f}" for p, ref in zip(prof["p"], prof["ref"]))
        lines.append(f"- `{r.label}` ({prof['samples']} snapshots, mean layer error "
                     f"{e['mean']:.1%} of rho g H; {'pass' if ok else 'FAIL'}): p / (rho g h) "
                     f"per layer, bottom first: {per_layer}")
    image = plot(ctx, runs, profiles)
    text = (__doc__.split("\n", 2)[2].strip() + "\n\n"
            f"Runs on the CPU (the extrapolated wall pressure of the shipped cases is CPU-only "
            f"for now), to t = {END} s, snapshots every 0.01 s; averaged from t = {SETTLE} s (the "
            "water keeps ringing acoustically: nothing damps the start from zero pressure, so "
            "the mean over several periods 4H/c is compared). Error of a layer: its mean "
            "pressure minus the reference, over rho g H (H the depth of the water, the bottom "
            "pressure).\n\n" + "\n".join(lines) + "\n\n"
            f"![hydrostatic profiles]({common.relative_image(ctx, image)})")
    return common.Section("Hydrostatic pressure", text, rows, [image])

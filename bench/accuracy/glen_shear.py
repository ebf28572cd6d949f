#!/usr/bin/env python3
"""Glen's flow law from melting and freezing bonds (docs/models/melting-freezing.md, docs/validation.md).

Runs scenes/glen_shear_2d.toml (or _3d) for several shear stresses tau and lattice spacings, measures the steady
shear rate of the layer from the top particles' mean displacement (probes.csv) over a window, and fits
D = a tau^b with D = (d gamma / dt) / 2 the strain-rate component D_xy. Writes glen_shear_DIM.csv (one row per
run) and glen_shear_DIM.png (log D against log tau, the fit and Glen's line D = A tau^3).

    python3 bench/accuracy/glen_shear.py [--dim 2|3] [--binary build/release/numfrac] [--out DIR]
"""
import argparse
import csv
import math
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "python"))

A = 2.4e-24        # Pa^-3 s^-1, the scenes' A
A_SCALE = 4.0e5    # the scenes' A_scale
YOUNG = 1.0e9      # Pa
STRESSES = [1.0e5, 1.78e5, 3.16e5, 5.62e5, 1.0e6]  # Pa, a decade
LENGTH = 0.08      # m, the periodic length along x in 2D
LENGTH_3D = 0.03 * math.sqrt(2.0)  # m, along x and z in 3D: 3 FCC cells at spacing 0.01 m, 4 at 0.0075 m
HEIGHT = 0.026     # m, about the layer's thickness
REACH = 1.0e3      # m, how far the held groups' regions reach along the periodic axes: past any cell


def geometry(dim, spacing):
    """Shape and group overrides for a layer of about HEIGHT at this spacing; returns (sets, h, area)."""
    if dim == 2:
        row = spacing * math.sqrt(3.0) / 2.0
        gaps = round(HEIGHT / row)
        top = gaps * row
        sets = [f"lattice.spacing={spacing}", f"lattice.thickness={spacing}",
                f"geometry.shape.max=[{LENGTH}, {top + 0.3 * row}]"]
        area = LENGTH * spacing
    else:
        # FCC with cubic cell edge spacing * sqrt(2); layers of the (001) planes half a cell apart.
        row = spacing * math.sqrt(2.0) / 2.0
        gaps = round(HEIGHT / row)
        top = gaps * row
        sets = [f"lattice.spacing={spacing}",
                f"geometry.shape.max=[{LENGTH_3D}, {top + 0.3 * row}, {LENGTH_3D}]"]
        area = LENGTH_3D * LENGTH_3D
    low = top - 0.3 * row
    for name in ("groups.top.region", "probes.top.region"):
        if dim == 2:
            sets.append(f"{name}={{type=\"box\", min=[-{REACH}, {low}], max=[{REACH}, 1.0]}}")
        else:
            sets.append(f"{name}={{type=\"box\", min=[-{REACH}, {low}, -{REACH}], max=[{REACH}, 1.0, {REACH}]}}")
    sets.append(f"groups.base.region.max=[{REACH}, {0.3 * row}" + (f", {REACH}]" if dim == 3 else "]"))
    return sets, top, area


def run_one(binary, scene, dim, spacing, tau, workdir, lattice_factor, extra=()):
    sets, h, area = geometry(dim, spacing)
    sets += list(extra)
    force = tau * area
    # The melting rate at tau (the paper's estimate with c = 1): the run lasts 12 of its periods, the window
    # is the last 8; the force rises over the first.
    rate = A * A_SCALE * tau * tau * YOUNG * lattice_factor
    end = 12.0 / rate
    sets += [f"groups.top.x.force.to={force}", f"groups.top.x.force.end={1.0 / rate}",
             f"time.end_time={end}", "probes.top.every=50", "output.diagnostics_every=100000"]
    out = os.path.join(workdir, f"run_{dim}d_{spacing}_{tau:.3g}")
    cmd = [binary, "run", scene, "--out", out, "--quiet"]
    for s in sets:
        cmd += ["--set", s]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    rows = list(csv.DictReader(open(os.path.join(out, "probes.csv"))))
    t = [float(r["time"]) for r in rows]
    u = [float(r["top.displacement_x"]) for r in rows]
    # Least-squares slope of u(t) over the window [4, 12] / rate.
    pts = [(ti, ui) for ti, ui in zip(t, u) if ti >= 4.0 / rate]
    n = len(pts)
    mt = sum(p[0] for p in pts) / n
    mu = sum(p[1] for p in pts) / n
    slope = sum((p[0] - mt) * (p[1] - mu) for p in pts) / sum((p[0] - mt) ** 2 for p in pts)
    gamma_rate = slope / h
    return {"dim": dim, "spacing": spacing, "tau": tau, "height": h, "shear_rate": gamma_rate,
            "D": 0.5 * gamma_rate, "glen_D": A * A_SCALE * tau ** 3, "strain_end": u[-1] / h}


def fit(points):
    xs = [math.log(p["tau"]) for p in points]
    ys = [math.log(p["D"]) for p in points]
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    b = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)
    # a at b = 3 (the prefactor the test compares with A): the mean of D / tau^3.
    a3 = math.exp(sum(y - 3.0 * x for x, y in zip(xs, ys)) / n)
    return math.exp(my - b * mx), b, a3


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dim", type=int, default=2, choices=(2, 3))
    ap.add_argument("--binary", default=os.path.join(ROOT, "build/release/numfrac"))
    ap.add_argument("--out", default=os.path.join(ROOT, "bench/accuracy/results"))
    ap.add_argument("--spacings", default=None, help="comma-separated, m (default 0.01,0.005 in 2D)")
    ap.add_argument("--height", type=float, default=HEIGHT, help="layer thickness, m")
    ap.add_argument("--a-scale", type=float, default=A_SCALE, help="A_scale of the runs")
    ap.add_argument("--stresses", default=None, help="comma-separated, Pa (default: 5 over the decade 0.1-1 MPa)")
    ap.add_argument("--set", action="append", default=[], help="more numfrac --set overrides")
    args = ap.parse_args()
    globals()["HEIGHT"] = args.height
    globals()["A_SCALE"] = args.a_scale
    stresses = [float(t) for t in args.stresses.split(",")] if args.stresses else STRESSES
    args.set.append(f"materials.ice.rheology.A_scale={args.a_scale}")
    scene = os.path.join(ROOT, "scenes", f"glen_shear_{args.dim}d.toml")
    spacings = [float(s) for s in args.spacings.split(",")] if args.spacings else (
        [0.01, 0.005] if args.dim == 2 else [0.01, 0.0075])
    os.makedirs(args.out, exist_ok=True)
    results = []
    with tempfile.TemporaryDirectory() as work:
        for spacing in spacings:
            for tau in stresses:
                r = run_one(args.binary, scene, args.dim, spacing, tau, work, 1.0, args.set)
                results.append(r)
                print(f"{args.dim}D a = {spacing} m  tau = {tau:.3g} Pa  D = {r['D']:.4g} 1/s  "
                      f"D / (A tau^3) = {r['D'] / r['glen_D']:.4f}  strain {r['strain_end']:.3g}", flush=True)
    base = os.path.join(args.out, f"glen_shear_{args.dim}d")
    with open(base + ".csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(results[0].keys()))
        w.writeheader()
        w.writerows(results)
    fits = {}
    if len(stresses) < 2:
        return
    for spacing in spacings:
        a, b, a3 = fit([r for r in results if r["spacing"] == spacing])
        fits[spacing] = (a, b, a3)
        print(f"{args.dim}D a = {spacing} m: D = {a:.4g} tau^{b:.4f};  at b = 3: a = {a3:.4g} = "
              f"{a3 / (A * A_SCALE):.4f} A", flush=True)
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib missing: no PNG", file=sys.stderr)
        return
    fig, ax = plt.subplots(figsize=(5.5, 4.2))
    taus = [stresses[0] * 0.8, stresses[-1] * 1.25]
    for spacing, marker in zip(spacings, "os^"):
        pts = [r for r in results if r["spacing"] == spacing]
        a, b, _ = fits[spacing]
        ax.loglog([p["tau"] for p in pts], [p["D"] for p in pts], marker, mfc="none",
                  label=f"spacing {spacing * 100:.3g} cm: fit D = {a:.3g} tau^{b:.3f}")
        ax.loglog(taus, [a * t ** b for t in taus], "-", lw=0.8)
    ax.loglog(taus, [A * A_SCALE * t ** 3 for t in taus], "k--", lw=1.0, label="Glen: D = A tau^3")
    ax.set_xlabel("shear stress tau (Pa)")
    ax.set_ylabel("strain rate D_xy (1/s)")
    ax.set_title(f"Glen test, {args.dim}D (A = {A:.2g} x A_scale {A_SCALE:.0e})")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(base + ".png", dpi=120)
    print("wrote", base + ".png", base + ".csv")


if __name__ == "__main__":
    main()

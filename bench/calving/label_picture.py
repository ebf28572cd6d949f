"""Draws a calving run's snapshots with each particle coloured by its cluster (the snapshots' calving_label):
grey the glacier, a colour per iceberg, black the debris; one panel per snapshot, side by side or stacked.

Usage: /usr/bin/python3 bench/calving/label_picture.py RUN_DIR/snapshots.h5 OUT.png [--snapshots 0 3 ...]
       [--view side|plan] [--sea-level Z] [--window XMIN XMAX YMIN YMAX] [--stack]
side: x against the vertical (2D runs: x, y; 3D: x, z); plan: x against y seen from above (3D). The window is
in the snapshot's coordinates; --origin shifts the axes (e.g. to a map window's corner).
Needs numpy, h5py and matplotlib (tools/install-deps.sh)."""
import argparse
import sys

import h5py
import numpy as np

sys.path.insert(0, __file__.rsplit("/bench/", 1)[0] + "/python")
from numfrac_plot import core  # noqa: E402,F401  (sets matplotlib's file-only backend)
from matplotlib import colormaps  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("snapshots_h5")
    parser.add_argument("out")
    parser.add_argument("--snapshots", type=int, nargs="+", default=[0, -1])
    parser.add_argument("--view", choices=("side", "plan"), default="side")
    parser.add_argument("--sea-level", type=float)
    parser.add_argument("--window", type=float, nargs=4)
    parser.add_argument("--stack", action="store_true", help="panels one above the other")
    parser.add_argument("--origin", type=float, nargs=2, default=(0.0, 0.0),
                        help="subtracted from x and from y (plan) before drawing, e.g. a map window's corner")
    args = parser.parse_args()
    with h5py.File(args.snapshots_h5, "r") as f:
        names = sorted(k for k in f.keys() if k.startswith("snapshot_"))
        chosen = [names[i] for i in args.snapshots]
        n = len(chosen)
        shape = (n, 1) if args.stack else (1, n)
        fig = Figure(figsize=(6.0 if args.stack else 3.2 * n, (2.2 if args.stack else 4.0) * (n if args.stack else 1)),
                     layout="constrained")
        axes = fig.subplots(*shape, squeeze=False).ravel()
        cmap = colormaps["tab20"]
        for ax, name in zip(axes, chosen):
            g = f[name]
            p = g["position"][:]
            p[:, 0] -= args.origin[0]
            if args.view == "plan":
                p[:, 1] -= args.origin[1]
            label = g["calving_label"][:]
            vertical = 2 if p[:, 2].any() else 1
            a, b = (0, vertical) if args.view == "side" else (0, 1)
            order = np.argsort(p[:, vertical]) if args.view == "plan" else np.arange(len(p))
            colours = np.empty((len(p), 4))
            colours[label == 0] = (0.72, 0.72, 0.72, 1.0)
            colours[label < 0] = (0.0, 0.0, 0.0, 1.0)
            for k, ident in enumerate(np.unique(label[label > 0])):
                colours[label == ident] = cmap(k % 20)
            size = 2.0 if len(p) > 20000 else 6.0
            ax.scatter(p[order, a], p[order, b], s=size, c=colours[order], linewidths=0, rasterized=True)
            if args.sea_level is not None and args.view == "side":
                ax.axhline(args.sea_level, color="C0", linewidth=0.8)
            if args.window:
                ax.set_xlim(args.window[0] - args.origin[0], args.window[1] - args.origin[0])
                shift = args.origin[1] if args.view == "plan" else 0.0
                ax.set_ylim(args.window[2] - shift, args.window[3] - shift)
            ax.set_aspect("equal")
            ax.grid(False)
            bergs = len(np.unique(label[label > 0]))
            ax.set_title("t = %.2f s, %d iceberg%s" % (g.attrs["time"], bergs, "" if bergs == 1 else "s"))
            ax.set_xlabel("x (m)")
            ax.set_ylabel(("z" if vertical == 2 else "y") + " (m)" if args.view == "side" else "y (m)")
        fig.savefig(args.out)
    print("wrote", args.out)


if __name__ == "__main__":
    main()

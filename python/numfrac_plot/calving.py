"""The figures of `numfrac calving`: the iceberg size distribution with its fits (calving_sizes.png) and the
front position and calved volume against time (calving_history.png)."""
import math
import os

from . import core

SIZES_COLUMNS = ("volume_low", "volume_high", "count", "density")
FIT_COLUMNS = ("model", "samples", "v_min", "exponent", "exponent_uncertainty", "cutoff", "cutoff_uncertainty",
               "log_likelihood")
HISTORY_COLUMNS = ("step", "time", "glacier_particles", "icebergs", "icebergs_calved", "calved_volume",
                   "iceberg_volume", "debris_volume", "calving_rate", "front")


def _cutoff_density(v, tau, v_min, v_c):
    """The normalised density of the cut-off power law above v_min (Simpson's rule in ln v, as numfrac fits)."""
    lam = v_min / v_c
    upper = max(math.log(60.0 / lam), 0.0) + 1.0
    steps = 2 * int(math.ceil(upper / 0.004))
    h = upper / steps
    z = sum((1 if k in (0, steps) else (4 if k % 2 else 2)) * math.exp((1.0 - tau) * k * h - lam * math.exp(k * h))
            for k in range(steps + 1)) * h / 3.0
    y = v / v_min
    return y ** -tau * math.exp(-lam * y) / (z * v_min)


@core.figure("calving_sizes",
             "iceberg volume distribution n(v) on log-log axes with its maximum-likelihood fits "
             "(RUN_DIR/calving_sizes.png)")
def calving_sizes(directory, out=None):
    """Reads DIR/calving_sizes.csv and DIR/calving_fit.csv (written by `numfrac calving DIR`)."""
    bins = core.read_csv(os.path.join(directory, "calving_sizes.csv"), SIZES_COLUMNS)
    fits = core.read_csv(os.path.join(directory, "calving_fit.csv"), FIT_COLUMNS, text=("model", "cutoff"))
    shown = [b for b in bins if b["count"] > 0]
    if not shown:
        raise core.InputError(os.path.join(directory, "calving_sizes.csv") + ": no bin holds an iceberg")
    out = out or os.path.join(directory, "calving_sizes.png")
    total = sum(b["count"] for b in bins)
    fig, ax = core.new_axes()
    core.log_axis(ax.xaxis)
    core.log_axis(ax.yaxis)
    centres = [math.sqrt(b["volume_low"] * b["volume_high"]) for b in shown]
    ax.plot(centres, [b["density"] for b in shown], "o", color="C0", label="icebergs (%d)" % total, zorder=3)
    low, high = shown[0]["volume_low"], shown[-1]["volume_high"]
    grid = [low * (high / low) ** (k / 60.0) for k in range(61)]
    for f in fits:
        tau, v_min, n = f["exponent"], f["v_min"], f["samples"]
        vs = [v for v in grid if v >= v_min]
        if f["model"] == "power_law":
            ax.plot(vs, [n * (tau - 1.0) / v_min * (v / v_min) ** -tau for v in vs], "-", color="C3",
                    label=r"power law: $\tau$ = %.2f $\pm$ %.2f" % (tau, f["exponent_uncertainty"]))
        elif f["model"] == "cutoff":
            v_c = float(f["cutoff"])
            ax.plot(vs, [n * _cutoff_density(v, tau, v_min, v_c) for v in vs], "--", color="k",
                    label=r"with cut-off: $\tau$ = %.2f $\pm$ %.2f, $v_c$ = %.3g m$^3$"
                    % (tau, f["exponent_uncertainty"], v_c))
    ax.set_xlabel(r"iceberg volume $v$ (m$^3$)")
    ax.set_ylabel(r"icebergs per unit volume $n(v)$ (m$^{-3}$)")
    ax.set_title("%d icebergs" % total)
    ax.legend(loc="lower left")
    core.save(fig, out)
    return out, "%d icebergs, %d fits" % (total, len(fits))


@core.figure("calving_history",
             "front position and calved volume against time (RUN_DIR/calving_history.png)")
def calving_history(directory, out=None):
    """Reads DIR/calving.csv (written by a run with [calving])."""
    rows = core.read_csv(os.path.join(directory, "calving.csv"), HISTORY_COLUMNS)
    if not rows:
        raise core.InputError(os.path.join(directory, "calving.csv") + ": holds no detection")
    out = out or os.path.join(directory, "calving_history.png")
    fig, ax = core.new_axes()
    t = [r["time"] for r in rows]
    ax.plot(t, [r["front"] for r in rows], "-", color="C0", label="front position")
    ax.set_xlabel(r"time $t$ (s)")
    ax.set_ylabel("front position (m)", color="C0")
    right = ax.twinx()
    right.plot(t, [r["calved_volume"] for r in rows], "-", color="C3", label="calved volume")
    right.plot(t, [r["iceberg_volume"] for r in rows], ":", color="C3", label="of which icebergs")
    right.set_ylabel(r"calved volume (m$^3$)", color="C3")
    lines = ax.get_lines() + right.get_lines()
    ax.legend(lines, [l.get_label() for l in lines], loc="center left")
    ax.set_title("%d detections, %d icebergs" % (len(rows), int(rows[-1]["icebergs_calved"])))
    core.save(fig, out)
    return out, "%d detections, %d icebergs" % (len(rows), int(rows[-1]["icebergs_calved"]))

"""Error against cost of the beam validation cases (bench/accuracy): DIR/accuracy.png."""
import os
from collections import defaultdict

from . import core

COLUMNS = ("case", "law", "particles", "dt_fraction", "relative_error", "wall_seconds")


@core.figure("accuracy", "relative error against wall time of numfrac_accuracy's cases (DIR/accuracy.png)")
def accuracy(directory, out=None):
    """Reads DIR/accuracy.csv (written by `numfrac_accuracy --out DIR`)."""
    series = defaultdict(list)
    for row in core.read_csv(os.path.join(directory, "accuracy.csv"), COLUMNS, text=("case", "law")):
        label = "%s, %s" % (row["case"], row["law"])
        if row["case"] == "frequency_1":
            label += r", $\Delta t$ = %g $\Delta t_c$" % row["dt_fraction"]
        # An error at round-off (zero) still needs a place on a log axis.
        series[label].append((row["wall_seconds"], max(row["relative_error"], 1e-17), int(row["particles"])))
    out = out or os.path.join(directory, "accuracy.png")
    fig, ax = core.new_axes()
    fig.set_size_inches(7.0, 5.0)
    core.log_axis(ax.xaxis)
    core.log_axis(ax.yaxis)
    for label, points in sorted(series.items()):
        points.sort(key=lambda p: p[2])
        ax.plot([p[0] for p in points], [p[1] for p in points], "o-", ms=4, label=label)
        for wall, error, n in points:
            ax.annotate(str(n), (wall, error), textcoords="offset points", xytext=(3, 3), fontsize=6.5)
    ax.set_xlabel("wall time per case (s), 1 thread")
    ax.set_ylabel("relative error")
    ax.set_title("Beam validation: error against cost (labels: particles)")
    ax.legend(fontsize=7, loc="best")
    core.save(fig, out)
    return out, "%d series" % len(series)

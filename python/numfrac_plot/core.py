"""The shared style, the figure registry and the helpers every figure uses."""
import csv
import functools
import math
import os

import matplotlib

matplotlib.use("Agg")  # files only: never a display
from matplotlib import ticker  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

# One look for every figure: sans-serif text in the same font as the mathtext, ticks inside on all four
# sides, a light grid at the major ticks, no legend frame, 200 dpi.
STYLE = {
    "figure.figsize": (6.0, 4.3),
    "savefig.dpi": 200,
    "savefig.bbox": "tight",
    "savefig.pad_inches": 0.05,
    "font.size": 10,
    "axes.titlesize": 10,
    "axes.labelsize": 10,
    "legend.fontsize": 8.5,
    "legend.frameon": False,
    "mathtext.fontset": "dejavusans",
    "axes.linewidth": 0.8,
    "axes.grid": True,
    "grid.linewidth": 0.5,
    "grid.alpha": 0.3,
    "xtick.direction": "in",
    "ytick.direction": "in",
    "xtick.top": True,
    "ytick.right": True,
    "xtick.minor.visible": True,
    "ytick.minor.visible": True,
    "lines.linewidth": 1.5,
    "lines.markersize": 5,
}


class InputError(Exception):
    """A CSV file that is missing or not what numfrac writes: the message names the file and line."""


FIGURES = {}


def figure(name, help_text, *options):
    """Registers a figure: `options` are (flags, argparse keyword arguments) pairs beyond DIR and --out."""

    def register(draw):
        @functools.wraps(draw)
        def styled(*args, **kwargs):
            with matplotlib.rc_context(STYLE):
                return draw(*args, **kwargs)

        FIGURES[name] = (help_text, options, styled, draw.__doc__)
        return styled

    return register


def new_axes():
    fig = Figure()
    return fig, fig.add_subplot()


def log_axis(axis):
    """A logarithmic axis (ax.xaxis or ax.yaxis) labelled 10^k at every decade, unlabelled minor ticks."""
    axis.axes.set_xscale("log") if axis.axis_name == "x" else axis.axes.set_yscale("log")
    axis.set_major_locator(ticker.LogLocator(base=10.0, numticks=30))
    axis.set_major_formatter(ticker.LogFormatterMathtext(base=10.0))
    axis.set_minor_locator(ticker.LogLocator(base=10.0, subs=tuple(range(2, 10)), numticks=30))
    axis.set_minor_formatter(ticker.NullFormatter())


def save(fig, out):
    """Writes the PNG to out + '.tmp', then renames it to out: the file is complete or absent."""
    tmp = out + ".tmp"
    try:
        fig.savefig(tmp, format="png", metadata={"Software": "numfrac_plot (matplotlib %s)" % matplotlib.__version__})
        os.replace(tmp, out)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
    return out


def read_csv(path, columns, text=()):
    """The rows of a CSV file whose header starts with `columns`, as dicts: floats, except the `text` columns."""
    try:
        f = open(path, newline="")
    except OSError as e:
        raise InputError("%s: cannot read: %s" % (path, e.strerror)) from None
    with f:
        reader = csv.reader(f)
        header = next(reader, None)
        if header is None or tuple(header[: len(columns)]) != tuple(columns):
            raise InputError("%s: line 1: expected the header %s, found %s"
                             % (path, ",".join(columns), ",".join(header) if header else "an empty file"))
        rows = []
        for line, values in enumerate(reader, start=2):
            if len(values) != len(header):
                raise InputError("%s: line %d: expected %d values, found %d" % (path, line, len(header), len(values)))
            row = dict(zip(header, values))
            try:
                for name in columns:
                    if name not in text:
                        row[name] = float(row[name])
                        if not math.isfinite(row[name]):
                            raise ValueError
            except ValueError:
                raise InputError("%s: line %d: column %s: expected a finite number, found '%s'"
                                 % (path, line, name, values[header.index(name)])) from None
            rows.append(row)
        return rows

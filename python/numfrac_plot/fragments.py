"""The fragment mass distribution of `numfrac fragments`: RUN_DIR/fragment_sizes.png."""
import math
import os
from fractions import Fraction

from matplotlib import ticker

from . import core

SIZES_COLUMNS = ("mass_low", "mass_high", "count", "density", "in_fit")
FRAGMENTS_COLUMNS = ("rank", "particles", "mass", "x", "y", "z", "smallest_global_id")


class PowerLaw:
    def __init__(self, exponent, prefactor, low, high, bins):
        self.exponent, self.prefactor, self.low, self.high, self.bins = exponent, prefactor, low, high, bins
        self.decades = math.log10(high / low)

    def __call__(self, mass):
        return self.prefactor * mass ** -self.exponent


def bin_centres(bins, masses):
    """Each bin's mean log10 mass over its fragments (None for an empty bin), as numfrac assigns them."""
    # The bins are B per decade from the particle mass up; the last also takes anything heavier.
    ratio = 10.0 ** (1.0 / round(1.0 / math.log10(bins[0]["mass_high"] / bins[0]["mass_low"])))
    sums, counts = [0.0] * len(bins), [0] * len(bins)
    for mass in masses:
        k = min(max(math.floor(math.log(mass / bins[0]["mass_low"]) / math.log(ratio)), 0), len(bins) - 1)
        sums[k] += math.log10(mass)
        counts[k] += 1
    return [s / c if c else None for s, c in zip(sums, counts)]


def fit_power_law(bins, centres):
    """The fit `numfrac fragments` prints: least squares of log10 n against the bins' mean log10 mass, over
    the bins fragment_sizes.csv marks in_fit (summed in the same order, so tau agrees to the last digits)."""
    sx = sy = sxx = sxy = 0.0
    used = [k for k, b in enumerate(bins) if b["in_fit"]]
    for k in used:
        x, y = centres[k] if centres[k] is not None else 0.0, math.log10(bins[k]["density"])
        sx += x
        sy += y
        sxx += x * x
        sxy += x * y
    n = len(used)
    if n < 3:
        return None
    slope = (n * sxy - sx * sy) / (n * sxx - sx * sx)
    return PowerLaw(-slope, 10.0 ** ((sy - slope * sx) / n), bins[used[0]]["mass_low"], bins[used[-1]]["mass_high"], n)


@core.figure(
    "fragments",
    "fragment mass distribution n(m) on log-log axes with its power-law fit (RUN_DIR/fragment_sizes.png)",
    (("--time",), dict(type=float, help="simulated time of the snapshot, s (for the title)")),
    (("--step",), dict(type=int, help="step of the snapshot (for the title)")),
    (("--dimension",), dict(type=int, choices=(2, 3), help="draw the brittle-fragmentation slope (2D-1)/D too")),
)
def fragments(directory, out=None, time=None, step=None, dimension=None):
    """Reads DIR/fragment_sizes.csv and DIR/fragments.csv (written by `numfrac fragments DIR`)."""
    bins = core.read_csv(os.path.join(directory, "fragment_sizes.csv"), SIZES_COLUMNS)
    listed = core.read_csv(os.path.join(directory, "fragments.csv"), FRAGMENTS_COLUMNS)
    if not bins:
        raise core.InputError(os.path.join(directory, "fragment_sizes.csv") + ": holds no bins")
    out = out or os.path.join(directory, "fragment_sizes.png")
    centres = bin_centres(bins, [f["mass"] for f in listed])
    fit = fit_power_law(bins, centres)

    fig, ax = core.new_axes()
    core.log_axis(ax.xaxis)
    core.log_axis(ax.yaxis)
    shown = [(10.0 ** centres[k], b["density"], b["in_fit"]) for k, b in enumerate(bins) if b["count"] > 0]
    if not shown or not listed:
        raise core.InputError(os.path.join(directory, "fragment_sizes.csv") + ": no bin holds a fragment")
    fitted = [(m, n) for m, n, in_fit in shown if in_fit]
    others = [(m, n) for m, n, in_fit in shown if not in_fit]
    if fitted:
        ax.plot(*zip(*fitted), "o", color="C0", label="bins in the fit (%d)" % len(fitted), zorder=3)
    if others:
        ax.plot(*zip(*others), "o", mfc="none", color="0.45", label="bins outside the fit" if fit else "bins", zorder=3)
    if fit:
        masses = (fit.low, fit.high)
        ax.plot(masses, [fit(m) for m in masses], "-", color="C3", zorder=2,
                label=r"fit $n \propto m^{-\tau}$: $\tau$ = %.3f over %.2f decades" % (fit.exponent, fit.decades))
        if dimension:
            brittle = Fraction(2 * dimension - 1, dimension)
            middle = math.sqrt(fit.low * fit.high)
            label = r"brittle fragmentation, $\tau = (2D-1)/D$ = %s in %dD" % (brittle, dimension)
            ax.plot(masses, [fit(middle) * (m / middle) ** -float(brittle) for m in masses], "--", color="k",
                    lw=1.0, zorder=2, label=label)
    else:
        ax.plot([], [], " ", label="no power-law fit: under 3 bins of ≥ 3 fragments")
    ax.set_xlabel(r"fragment mass $m$ (kg)")
    ax.set_ylabel(r"fragments per unit mass $n(m)$ (kg$^{-1}$)")
    xs = [m for m, _, _ in shown] + [bins[0]["mass_low"], bins[-1]["mass_high"]]
    ax.set_xlim(min(xs) / 10 ** 0.2, max(xs) * 10 ** 0.2)
    ys = [n for _, n, _ in shown]
    ax.set_ylim(min(ys) / 10 ** 0.4, max(ys) * 10 ** 0.4)

    # The same axis in particles: fragments of a lattice come in whole particles.
    particle_mass = bins[0]["mass_low"] * math.sqrt(bins[0]["mass_high"] / bins[0]["mass_low"])
    ax.tick_params(axis="x", which="both", top=False)
    top = ax.secondary_xaxis("top", functions=(lambda m: m / particle_mass, lambda s: s * particle_mass))
    top.set_xlabel("particles per fragment")
    top.xaxis.set_major_formatter(ticker.LogFormatterMathtext(base=10.0))
    top.tick_params(which="both", direction="in")

    title = "%d fragments" % len(listed)
    if time is not None:
        title += r", $t$ = %.4g s" % time
    if step is not None:
        title += " (step %d)" % step
    ax.set_title(title)
    ax.legend(loc="lower left")
    core.save(fig, out)
    if fit:
        return out, "%d fragments, tau = %.6f over %.2f decades (%d bins)" % (
            len(listed), fit.exponent, fit.decades, fit.bins)
    return out, "%d fragments, no power-law fit" % len(listed)

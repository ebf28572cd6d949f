"""The figures of `numfrac fretting`: the fretting loops overlaid (RUN_DIR/fretting_loops.png) and the
per-cycle figures against cycle number (RUN_DIR/fretting_cycles.png)."""
import os

from matplotlib.figure import Figure

from . import core

CYCLE_COLUMNS = ("cycle", "time", "normal_load", "tangential_force_amplitude", "displacement_amplitude",
                 "slip_amplitude", "dissipated_energy", "broken_bonds", "broken_in_cycle", "crack_depth")
LOOP_COLUMNS = ("cycle", "step", "time", "displacement", "tangential_force", "normal_load")


@core.figure("fretting_loops", "fretting loops: tangential force against the pad's displacement, recorded cycles "
             "overlaid (RUN_DIR/fretting_loops.png)")
def fretting_loops(directory, out=None):
    """Reads DIR/fretting_loops.csv (written by numfrac run for a scene with [fretting])."""
    path = os.path.join(directory, "fretting_loops.csv")
    rows = core.read_csv(path, LOOP_COLUMNS)
    if not rows:
        raise core.InputError(path + ": holds no rows (no recorded cycle has run)")
    out = out or os.path.join(directory, "fretting_loops.png")
    fig, ax = core.new_axes()
    cycles = sorted({int(r["cycle"]) for r in rows})
    for k, cycle in enumerate(cycles):
        mine = [r for r in rows if int(r["cycle"]) == cycle]
        ax.plot([1e6 * r["displacement"] for r in mine], [r["tangential_force"] for r in mine], "-",
                color="C%d" % (k % 10), lw=1.0, label="cycle %d" % cycle)
    ax.set_xlabel(r"pad displacement $X$ ($\mu$m)")
    ax.set_ylabel(r"tangential force $Q$ (N)")
    ax.set_title("fretting loops (%d cycles recorded)" % len(cycles))
    ax.legend(loc="upper left")
    core.save(fig, out)
    return out, "%d loops, %d rows" % (len(cycles), len(rows))


@core.figure("fretting_cycles", "per-cycle fretting figures against cycle number: force and slip amplitudes, "
             "dissipated energy, broken bonds and crack depth (RUN_DIR/fretting_cycles.png)")
def fretting_cycles(directory, out=None):
    """Reads DIR/fretting.csv (written by numfrac run for a scene with [fretting])."""
    path = os.path.join(directory, "fretting.csv")
    rows = core.read_csv(path, CYCLE_COLUMNS)
    if not rows:
        raise core.InputError(path + ": holds no rows (no cycle has ended)")
    out = out or os.path.join(directory, "fretting_cycles.png")
    fig = Figure(figsize=(6.0, 7.5))
    axes = fig.subplots(3, 1, sharex=True)
    n = [r["cycle"] for r in rows]
    force = axes[0]
    force.plot(n, [r["tangential_force_amplitude"] for r in rows], "o-", color="C0", label=r"$Q^*$ (N)")
    force.plot(n, [r["normal_load"] for r in rows], "--", color="0.4",
               label=r"normal load $P$ (N)")
    force.set_ylabel("force (N)")
    slip = force.twinx()
    slip.plot(n, [1e6 * r["slip_amplitude"] for r in rows], "s-", color="C1", label=r"slip amplitude ($\mu$m)")
    slip.set_ylabel(r"slip amplitude ($\mu$m)", color="C1")
    force.legend(loc="lower right")
    energy = axes[1]
    energy.plot(n, [r["dissipated_energy"] for r in rows], "o-", color="C2")
    energy.set_ylabel("dissipated energy per cycle (J)")
    damage = axes[2]
    damage.plot(n, [r["broken_bonds"] for r in rows], "o-", color="C3", label="broken bonds")
    damage.set_ylabel("broken bonds")
    depth = damage.twinx()
    depth.plot(n, [1e6 * r["crack_depth"] for r in rows], "s-", color="C4")
    depth.set_ylabel(r"deepest broken bond ($\mu$m)", color="C4")
    damage.set_xlabel("cycle")
    axes[0].set_title("fretting, %d cycles" % len(rows))
    core.save(fig, out)
    last = rows[-1]
    return out, "%d cycles; last: Q* = %.4g N, slip %.4g m, %.4g J, %d broken bonds" % (
        len(rows), last["tangential_force_amplitude"], last["slip_amplitude"], last["dissipated_energy"],
        int(last["broken_bonds"]))

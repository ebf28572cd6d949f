"""The figures of `numfrac fretting`: the fretting loops overlaid (RUN_DIR/fretting_loops.png), the
per-cycle figures against cycle number (RUN_DIR/fretting_cycles.png) and the damage under the pad, broken bonds
and platelets in cross-section (RUN_DIR/fretting_damage.png)."""
import math
import os

from matplotlib.figure import Figure

from . import core

CYCLE_COLUMNS = ("cycle", "time", "normal_load", "tangential_force_amplitude", "displacement_amplitude",
                 "slip_amplitude", "dissipated_energy", "broken_bonds", "broken_in_cycle", "crack_depth")
# Written after CYCLE_COLUMNS by runs that measure the damage (docs/fretting.md, "Damage").
DAMAGE_CYCLE_COLUMNS = ("cracks", "crack_length", "crack_angle", "crack_bend", "platelets", "platelet_volume",
                        "wear_volume")
LOOP_COLUMNS = ("cycle", "step", "time", "displacement", "tangential_force", "normal_load")
DAMAGE_COLUMNS = ("cycle", "kind", "x", "y", "z")
DAMAGE_KINDS = {1: ("broken bond", "C3", 6), 2: ("platelet particle", "C0", 14), 3: ("detached particle", "C1", 14)}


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
    damaged = all(name in rows[0] for name in DAMAGE_CYCLE_COLUMNS)
    for r in rows:
        for name in DAMAGE_CYCLE_COLUMNS if damaged else ():
            r[name] = float(r[name])
    fig = Figure(figsize=(6.0, 12.0 if damaged else 7.5))
    axes = fig.subplots(5 if damaged else 3, 1, sharex=True)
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
    if damaged:
        cracks = axes[3]
        cracks.plot(n, [r["cracks"] for r in rows], "o-", color="C5")
        cracks.set_ylabel("cracks", color="C5")
        length = cracks.twinx()
        length.plot(n, [1e6 * r["crack_length"] for r in rows], "s-", color="C6", label=r"longest crack ($\mu$m)")
        length.plot(n, [r["crack_angle"] for r in rows], "^--", color="C7", label="its angle (deg)")
        length.set_ylabel(r"longest: $\mu$m, deg")
        length.legend(loc="upper left")
        wear = axes[4]
        wear.plot(n, [r["platelets"] for r in rows], "o-", color="C0")
        wear.set_ylabel("platelets", color="C0")
        volume = wear.twinx()
        volume.plot(n, [1e18 * r["wear_volume"] for r in rows], "s-", color="C1", label="wear")
        volume.plot(n, [1e18 * r["platelet_volume"] for r in rows], "^--", color="C2", label="platelets")
        volume.set_ylabel(r"volume ($\mu$m$^3$)")
        volume.legend(loc="upper left")
        damage = wear
    damage.set_xlabel("cycle")
    axes[0].set_title("fretting, %d cycles" % len(rows))
    core.save(fig, out)
    last = rows[-1]
    return out, "%d cycles; last: Q* = %.4g N, slip %.4g m, %.4g J, %d broken bonds" % (
        len(rows), last["tangential_force_amplitude"], last["slip_amplitude"], last["dissipated_energy"],
        int(last["broken_bonds"]))


@core.figure("fretting_damage", "the damage under the pad of the last recorded cycle: broken bonds, platelets "
             "and detached particles in cross-section (3D: a slab through the damage's centre, and seen from "
             "above) (RUN_DIR/fretting_damage.png)",
             (("--cycle",), dict(type=int, default=None, help="the recorded cycle to draw (default: the last)")))
def fretting_damage(directory, out=None, cycle=None):
    """Reads DIR/fretting_damage.csv (written by numfrac run for the cycles [fretting] record_cycles names)."""
    path = os.path.join(directory, "fretting_damage.csv")
    rows = core.read_csv(path, DAMAGE_COLUMNS)
    if not rows:
        raise core.InputError(path + ": holds no rows (no recorded cycle has ended)")
    cycles = sorted({int(r["cycle"]) for r in rows})
    cycle = cycles[-1] if cycle is None else cycle
    if cycle not in cycles:
        raise core.InputError("%s: cycle %d is not recorded (recorded: %s)" % (path, cycle,
                                                                              ", ".join(map(str, cycles))))
    mine = [r for r in rows if int(r["cycle"]) == cycle]
    three_d = any(r["z"] != 0.0 for r in mine)
    out = out or os.path.join(directory, "fretting_damage.png")
    up = "z" if three_d else "y"
    broken = [r for r in mine if int(r["kind"]) == 1]
    # The cross-section: in 3D the slab of one spacing each side of the broken bonds' mean y (the spacing: the
    # median distance of a broken bond's midpoint to its nearest other one, doubled).
    slab = None
    if three_d and broken:
        centre = sum(r["y"] for r in broken) / len(broken)
        sample = broken[:: max(1, len(broken) // 400)]
        nearest = sorted(min(math.dist((a["x"], a["y"], a["z"]), (b["x"], b["y"], b["z"]))
                             for b in broken if b is not a) for a in sample) if len(broken) > 1 else [0.0]
        half = max(2.0 * nearest[len(nearest) // 2], 1e-300)
        slab = (centre - half, centre + half)
    fig = Figure(figsize=(7.0, 6.5 if three_d else 3.8), constrained_layout=True)
    panels = fig.subplots(2, 1) if three_d else [fig.subplots(1, 1)]
    side = panels[0]
    top_of = max((r[up] for r in mine), default=0.0)
    for kind, (label, colour, size) in DAMAGE_KINDS.items():
        these = [r for r in mine if int(r["kind"]) == kind and (slab is None or slab[0] <= r["y"] <= slab[1])]
        if these:
            side.scatter([1e6 * r["x"] for r in these], [1e6 * r[up] for r in these], s=size, color=colour,
                         label="%s (%d)" % (label, len(these)), edgecolors="none")
    side.set_aspect("equal", adjustable="datalim")
    side.set_xlabel(r"$x$ ($\mu$m)")
    side.set_ylabel(r"$%s$ ($\mu$m)" % up)
    title = "damage after cycle %d" % cycle
    if slab:
        title += r": slab %.1f $\mu$m < y < %.1f $\mu$m" % (1e6 * slab[0], 1e6 * slab[1])
    side.set_title(title)
    side.legend(loc="lower right", fontsize="small")
    if three_d:
        plan = panels[1]
        for kind, (label, colour, size) in DAMAGE_KINDS.items():
            these = [r for r in mine if int(r["kind"]) == kind]
            if these:
                plan.scatter([1e6 * r["x"] for r in these], [1e6 * r["y"] for r in these], s=size, color=colour,
                             edgecolors="none", alpha=0.6)
        plan.set_aspect("equal", adjustable="datalim")
        plan.set_xlabel(r"$x$ ($\mu$m)")
        plan.set_ylabel(r"$y$ ($\mu$m)")
        plan.set_title("seen from above, all depths")
    core.save(fig, out)
    counts = {kind: sum(1 for r in mine if int(r["kind"]) == kind) for kind in DAMAGE_KINDS}
    return out, "cycle %d: %d broken bonds, %d platelet particles, %d detached; the highest point at %.4g m" % (
        cycle, counts[1], counts[2], counts[3], top_of)

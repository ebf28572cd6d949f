#!/usr/bin/env python3
"""Collect the scaling runs of bench/scaling/run.sh into one CSV and draw the plots.

    collect.py DIR        reads DIR/<study>/r<R>_t<T>/{summary.json,meta.json,partition.txt}
                          writes DIR/scaling.csv, DIR/scaling_time.png, DIR/scaling_efficiency.png,
                          DIR/scaling_phases.png, DIR/scaling_phases_per_rank.png

Per run: the loop's wall-clock time per step, and per phase the slowest rank's seconds per step
(summary.json "timings_seconds": bonds, contacts, fracture, integrate, halo = waiting for ghost messages,
reduce = collective sums, ...); the ghost-update bytes sent per step over all ranks (summary.json "halo",
measured); from every rank's phase times (summary.json "timings_per_rank_seconds") each
phase's mean over the ranks and its imbalance max/mean over the ranks; from `numfrac partition` for the same R: the load imbalance (max/mean owned
particles), the bond ghosts and halo bytes received per step (mean and max over ranks), the edge cut.
Efficiency against the study's smallest rank count R0 (with T threads):
  strong: E = (t0 R0) / (t R)      ideal 1: time per step falls as 1/R
  weak:   E = t0 / t               ideal 1: time per step stays the same
where t is the loop time per step. Oversubscribed points (more ranks x threads than cores) are marked.
"""
import csv
import json
import os
import re
import sys

PHASES = ["bonds", "contacts", "fracture", "integrate", "halo", "reduce", "migrate", "diagnostics", "output"]


def partition_figures(path):
    """Imbalance, edge-cut share, halo bytes per rank and step (mean, max), bond ghosts (mean, max)."""
    text = open(path).read() if os.path.exists(path) else ""
    figures = {}
    m = re.search(r"imbalance max/mean ([0-9.]+)", text)
    figures["imbalance"] = float(m.group(1)) if m else 1.0
    m = re.search(r"edge cut\s+\d+ bonds \(([0-9.]+) %", text)
    figures["edge_cut_percent"] = float(m.group(1)) if m else 0.0
    m = re.search(r"halo\s+bytes received per rank per step min \S+, median \S+, mean ([0-9.e+]+), max ([0-9.e+]+)", text)
    figures["halo_bytes_mean"], figures["halo_bytes_max"] = (float(m.group(1)), float(m.group(2))) if m else (0.0, 0.0)
    m = re.search(r"bond ghosts\s+per rank min \S+, median \S+, mean ([0-9.e+]+), max ([0-9.e+]+)", text)
    figures["bond_ghosts_mean"], figures["bond_ghosts_max"] = (float(m.group(1)), float(m.group(2))) if m else (0.0, 0.0)
    return figures


def read_runs(root):
    rows = []
    for study in ("strong", "weak"):
        base = os.path.join(root, study)
        if not os.path.isdir(base):
            continue
        for name in sorted(os.listdir(base)):
            d = os.path.join(base, name)
            if not os.path.exists(os.path.join(d, "summary.json")):
                continue
            s = json.load(open(os.path.join(d, "summary.json")))
            meta = json.load(open(os.path.join(d, "meta.json")))
            t = s["timings_seconds"]
            steps = s["steps"]
            row = {
                "study": study, "ranks": s["ranks"], "threads": s["threads"], "cores": meta["cores"],
                "oversubscribed": meta["oversubscribed"], "spacing_m": meta["spacing"], "particles": s["particles"],
                "particles_per_rank": s["particles"] / s["ranks"], "bonds": s["bonds"], "steps": steps,
                "loop_s": t["loop"], "time_per_step_s": t["loop"] / steps,
                "ns_per_particle_step": s["ns_per_particle_step"], "bytes_largest_rank": s["bytes_largest_rank"],
                "launcher": meta["launcher"], "load": meta["load"],
            }
            for p in PHASES:
                row[f"{p}_s_per_step"] = t.get(p, 0.0) / steps
            row["halo_share"] = t.get("halo", 0.0) / t["loop"] if t["loop"] > 0 else 0.0
            # Measured: the bytes of the ghost updates over the run, summed over the ranks (summary.json "halo").
            row["ghost_update_bytes_per_step"] = s.get("halo", {}).get("ghost_update_bytes", 0.0) / steps
            # Every rank's phase times (absent from summaries written before numfrac recorded them).
            per_rank = s.get("timings_per_rank_seconds", {})
            row["_per_rank"] = per_rank
            for p in PHASES + ["loop"]:
                values = per_rank.get(p)
                mean = sum(values) / len(values) if values else None
                row[f"{p}_mean_s_per_step"] = mean / steps if mean is not None else ""
                row[f"{p}_max_over_mean"] = max(values) / mean if mean else ""
            row.update(partition_figures(os.path.join(d, "partition.txt")))
            rows.append(row)
    for study in ("strong", "weak"):
        points = sorted((r for r in rows if r["study"] == study), key=lambda r: r["ranks"])
        if not points:
            continue
        base = points[0]
        for r in points:
            if study == "strong":
                r["efficiency"] = base["time_per_step_s"] * base["ranks"] / (r["time_per_step_s"] * r["ranks"])
            else:
                r["efficiency"] = base["time_per_step_s"] / r["time_per_step_s"]
    return rows


def write_csv(rows, path):
    fields = [k for k in rows[0].keys() if not k.startswith("_")]
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        for r in sorted(rows, key=lambda r: (r["study"], r["ranks"])):
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items() if k in fields})


def plot(rows, root):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    title_host = f"{rows[0]['cores']} cores, measured (load {rows[0]['load']})"
    studies = [s for s in ("strong", "weak") if any(r["study"] == s for r in rows)]

    fig, axes = plt.subplots(1, len(studies), figsize=(5.5 * len(studies), 4.2), squeeze=False)
    for ax, study in zip(axes[0], studies):
        pts = sorted((r for r in rows if r["study"] == study), key=lambda r: r["ranks"])
        x = [r["ranks"] for r in pts]
        y = [r["time_per_step_s"] * 1e3 for r in pts]
        ax.plot(x, y, "o-", color="C0", label="measured")
        for r, yy in zip(pts, y):
            if r["oversubscribed"]:
                ax.plot(r["ranks"], yy, "s", mfc="none", mec="C3", ms=12, label="oversubscribed")
        ideal = [y[0] * (x[0] / xx if study == "strong" else 1.0) for xx in x]
        ax.plot(x, ideal, "--", color="k", label="ideal")
        ax.set_xscale("log", base=2)
        ax.set_xticks(x, [str(v) for v in x])
        ax.set_xlabel(f"ranks (x {pts[0]['threads']} thread)")
        ax.set_ylabel("wall time per step (ms)")
        per_rank = f"{pts[0]['particles']} particles" if study == "strong" else f"~{pts[0]['particles_per_rank']:.0f} particles/rank"
        ax.set_title(f"{study} scaling, {per_rank}")
        handles, labels = ax.get_legend_handles_labels()
        uniq = dict(zip(labels, handles))
        ax.legend(uniq.values(), uniq.keys())
    fig.suptitle(title_host, fontsize=9)
    fig.tight_layout()
    fig.savefig(os.path.join(root, "scaling_time.png"), dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(5.5, 4.2))
    for i, study in enumerate(studies):
        pts = sorted((r for r in rows if r["study"] == study), key=lambda r: r["ranks"])
        x = [r["ranks"] for r in pts]
        ax.plot(x, [r["efficiency"] for r in pts], "o-", color=f"C{i}", label=f"{study}, measured")
        for r in pts:
            if r["oversubscribed"]:
                ax.plot(r["ranks"], r["efficiency"], "s", mfc="none", mec="C3", ms=12)
    xs = sorted({r["ranks"] for r in rows})
    ax.plot(xs, [1.0] * len(xs), "--", color="k", label="ideal")
    ax.plot([], [], "s", mfc="none", mec="C3", ms=12, label="oversubscribed")
    ax.set_xscale("log", base=2)
    ax.set_xticks(xs, [str(v) for v in xs])
    ax.set_ylim(0, 1.2)
    ax.set_xlabel("ranks")
    ax.set_ylabel("parallel efficiency")
    ax.set_title(title_host, fontsize=9)
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(root, "scaling_efficiency.png"), dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(1.2 * len(rows) + 3, 4.2))
    pts = sorted(rows, key=lambda r: (r["study"], r["ranks"]))
    labels = [f"{r['study']}\n{r['ranks']}x{r['threads']}{' (over)' if r['oversubscribed'] else ''}" for r in pts]
    bottom = [0.0] * len(pts)
    for i, p in enumerate(PHASES):
        h = [r[f"{p}_s_per_step"] * 1e3 for r in pts]
        if not any(h):
            continue
        ax.bar(labels, h, bottom=bottom, color=f"C{i}", label=p)
        bottom = [b + v for b, v in zip(bottom, h)]
    ax.plot(labels, [r["time_per_step_s"] * 1e3 for r in pts], "k_", ms=30, label="loop (wall)")
    ax.set_ylabel("ms per step (slowest rank per phase)")
    ax.set_title(f"phase breakdown, {title_host}", fontsize=9)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    fig.savefig(os.path.join(root, "scaling_phases.png"), dpi=120)
    plt.close(fig)

    # Per rank: each configuration's ranks side by side, each rank's phases stacked, so that a phase in which
    # one rank waits for the others (halo, reduce) or works longer (bonds, contacts) shows as unequal bars.
    bars = [(r, k) for r in pts for k in range(r["ranks"]) if r["_per_rank"]]
    fig, ax = plt.subplots(figsize=(max(0.35 * len(bars) + 3, 6), 4.2))
    x = list(range(len(bars)))
    bottom = [0.0] * len(bars)
    for i, p in enumerate(PHASES):
        h = [r["_per_rank"].get(p, [0.0] * r["ranks"])[k] / r["steps"] * 1e3 for r, k in bars]
        if not any(h):
            continue
        ax.bar(x, h, bottom=bottom, color=f"C{i}", label=p, width=0.8)
        bottom = [b + v for b, v in zip(bottom, h)]
    ax.plot(x, [r["_per_rank"]["loop"][k] / r["steps"] * 1e3 for r, k in bars], "k_", ms=12, label="loop (wall)")
    ax.set_xticks(x, [str(k) for _, k in bars], fontsize=7)
    start = 0
    for r in pts:
        if not r["_per_rank"]:
            continue
        mid = start + (r["ranks"] - 1) / 2
        over = " (over)" if r["oversubscribed"] else ""
        ax.annotate(f"{r['study']}\n{r['ranks']}x{r['threads']}{over}", (mid, 0), xytext=(0, -16),
                    textcoords="offset points", ha="center", va="top", fontsize=7, annotation_clip=False)
        if start > 0:
            ax.axvline(start - 0.5, color="0.7", lw=0.8)
        start += r["ranks"]
    ax.set_xlabel("rank, per configuration", labelpad=26)
    ax.set_ylabel("ms per step, each rank's own phases")
    ax.set_title(f"phase breakdown per rank, {title_host}", fontsize=9)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    fig.savefig(os.path.join(root, "scaling_phases_per_rank.png"), dpi=120)
    plt.close(fig)


def main():
    root = sys.argv[1] if len(sys.argv) > 1 else "bench/scaling/results"
    rows = read_runs(root)
    if not rows:
        sys.exit(f"collect.py: no runs under {root}/strong or {root}/weak (run bench/scaling/run.sh first)")
    write_csv(rows, os.path.join(root, "scaling.csv"))
    print(f"collect.py: {len(rows)} runs -> {root}/scaling.csv")
    for r in sorted(rows, key=lambda r: (r["study"], r["ranks"])):
        print(f"  {r['study']:6} {r['ranks']:3d} x {r['threads']} {'(oversubscribed) ' if r['oversubscribed'] else ''}"
              f"{r['particles']:7d} particles: {r['time_per_step_s'] * 1e3:8.2f} ms/step, efficiency {r['efficiency']:.2f}, "
              f"halo wait {r['halo_share'] * 100:.1f} %, imbalance {r['imbalance']:.3f}, "
              f"halo {r['halo_bytes_max'] / 1e3:.0f} kB/step (max rank)")
    plot(rows, root)
    print(f"collect.py: plots -> {root}/scaling_time.png, scaling_efficiency.png, scaling_phases.png, "
          "scaling_phases_per_rank.png")


if __name__ == "__main__":
    main()

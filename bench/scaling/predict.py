#!/usr/bin/env python3
"""Predicted strong-scaling efficiency to 1e4 ranks from `numfrac partition` and a network model.

    predict.py DIR [--spacing 0.00178] [--ranks "1 2 ... 10000"] [--ranks-per-node 8] [--jobs N] [--numfrac EXE]

Needs DIR/scaling.csv (bench/scaling/run.sh: the measured 1-rank time per step and bond count) and runs
`numfrac partition` on scenes/bench/notched_bar.toml at --spacing (0.00178 m: 1.0e6 spheres, 6.0e6 bonds) for
each R, N at a time (default: the cores), keeping the outputs in DIR/predict/partition_r<R>.txt (reused when
present: delete them after a change to the partitioner). Writes
DIR/prediction.csv and DIR/scaling_prediction.png (predicted curves beside the measured points).

The model, per step on R ranks (every figure per step, the slowest rank's):
  compute  t_c(R) = c x (bonds of the rank with the most bonds)   c = measured 1-rank loop seconds per step per
                                                                     bond (all phases: bonds, contacts, ...)
  halo     t_h(R) = m x neighbours_max x alpha + halo_bytes_max / (beta_node / ranks_per_node)
  reduce   t_r(R) = n x ceil(log2 R) x alpha                       (tree all-reduce of a few doubles)
  E(R)     = t_c(1) / (R x (t_c(R) + t_h(R) + t_r(R)))
with m = 1 halo exchange per neighbour and step, n = 2 all-reductions per step (the ledger's and the stability
guard's sums), and no overlap of communication with computation (numfrac overlaps the halo with interior
bonds when a rank has several threads, so this is pessimistic there). Networks (alpha: MPI latency, beta: a
node's injection bandwidth per direction, shared by its ranks):
  Cray Aries:     alpha 1.3 us, beta 10 GB/s  (Alverson, Froese, Kaplan, Roweth: Cray XC Series Network,
                                               Cray Inc. white paper WP-Aries01-1112, 2012)
  HPE Slingshot:  alpha 2.0 us, beta 25 GB/s  (200 Gb/s endpoints; De Sensi, Di Girolamo, McMahon, Roweth,
                                               Hoefler: An In-Depth Analysis of the Slingshot Interconnect,
                                               SC20, 2020)
The latencies are round figures of the order those sources give for MPI between nodes; they are model
inputs, not measurements of numfrac.
"""
import concurrent.futures
import csv
import math
import os
import re
import subprocess
import sys

NETWORKS = {"Cray Aries (1.3 us, 10 GB/s per node)": (1.3e-6, 10e9),
            "HPE Slingshot (2 us, 25 GB/s per node)": (2.0e-6, 25e9)}
HALO_EXCHANGES_PER_STEP = 1
REDUCTIONS_PER_STEP = 2


def arg(name, default):
    if name in sys.argv:
        return sys.argv[sys.argv.index(name) + 1]
    return default


def partition(root, numfrac, scene, spacing, ranks):
    path = os.path.join(root, "predict", f"partition_r{ranks}.txt")
    if not os.path.exists(path):
        os.makedirs(os.path.dirname(path), exist_ok=True)
        out = subprocess.run([numfrac, "partition", scene, "--ranks", str(ranks), "--set", f"lattice.spacing={spacing}"],
                             capture_output=True, text=True, check=True).stdout
        # The per-rank table (one line per rank) is not needed here.
        open(path, "w").write(out.split("\nrank ")[0] + "\n")
    text = open(path).read()

    def number(pattern):
        m = re.search(pattern, text)
        if not m:
            sys.exit(f"predict.py: {path}: no match for {pattern}")
        return float(m.group(1))

    return {
        "ranks": ranks,
        "particles": number(r"\): (\d+) particles"),
        "bonds_total": number(r"particles, (\d+) bonds"),
        "bonds_max": number(r"bonds\s+per rank min \S+, median \S+, mean \S+, max ([0-9.e+]+)") if ranks > 1 else None,
        "neighbours_max": number(r"neighbours\s+per rank min \S+, median \S+, mean \S+, max ([0-9.e+]+)") if ranks > 1 else 0,
        "halo_bytes_max": number(r"halo\s+bytes received per rank per step min \S+, median \S+, mean \S+, max ([0-9.e+]+)") if ranks > 1 else 0,
        "imbalance": number(r"imbalance max/mean ([0-9.]+)") if ranks > 1 else 1.0,
    }


def main():
    root = sys.argv[1]
    here = os.path.dirname(os.path.abspath(__file__))
    source = os.path.dirname(os.path.dirname(here))
    numfrac = arg("--numfrac", os.path.join(source, "build", "release", "numfrac"))
    scene = os.path.join(source, "scenes", "bench", "notched_bar.toml")
    spacing = float(arg("--spacing", "0.00178"))
    ranks_list = [int(r) for r in arg("--ranks", "1 2 4 8 16 32 64 128 256 512 1000 2000 5000 10000").split()]
    ranks_per_node = int(arg("--ranks-per-node", "8"))

    measured = [r for r in csv.DictReader(open(os.path.join(root, "scaling.csv"))) if r["study"] == "strong"]
    base = min(measured, key=lambda r: int(r["ranks"]))
    seconds_per_bond_step = float(base["time_per_step_s"]) / float(base["bonds"])

    # The partitions first, as many at a time as there are cores (each builds the whole 1e6-sphere body, most
    # of its time, and needs about 1 GB); partition() then reads the files.
    jobs = int(arg("--jobs", str(os.cpu_count() or 1)))
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(jobs, 1)) as pool:
        list(pool.map(lambda r: partition(root, numfrac, scene, spacing, r), ranks_list))
    rows = []
    for ranks in ranks_list:
        p = partition(root, numfrac, scene, spacing, ranks)
        bonds_max = p["bonds_max"] if p["bonds_max"] is not None else p["bonds_total"]
        t_c = seconds_per_bond_step * bonds_max
        t_c1 = seconds_per_bond_step * p["bonds_total"]
        row = {"ranks": ranks, "particles": int(p["particles"]), "bonds_max_rank": int(bonds_max),
               "imbalance": p["imbalance"], "neighbours_max": int(p["neighbours_max"]),
               "halo_bytes_max": int(p["halo_bytes_max"]), "compute_s": t_c}
        for label, (alpha, beta_node) in NETWORKS.items():
            key = label.split(" (")[0].split()[-1].lower()
            t_h = (HALO_EXCHANGES_PER_STEP * p["neighbours_max"] * alpha +
                   p["halo_bytes_max"] / (beta_node / ranks_per_node)) if ranks > 1 else 0.0
            t_r = REDUCTIONS_PER_STEP * math.ceil(math.log2(ranks)) * alpha if ranks > 1 else 0.0
            row[f"{key}_halo_s"] = t_h
            row[f"{key}_reduce_s"] = t_r
            row[f"{key}_efficiency"] = t_c1 / (ranks * (t_c + t_h + t_r))
        rows.append(row)

    with open(os.path.join(root, "prediction.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    print(f"predict.py: c = {seconds_per_bond_step * 1e9:.1f} ns per bond-step (measured, 1 rank, {base['bonds']} bonds); "
          f"{rows[0]['particles']} particles predicted; {ranks_per_node} ranks per node")
    for r in rows:
        print(f"  R={r['ranks']:6d}: bonds max {r['bonds_max_rank']:8d}, neighbours max {r['neighbours_max']:3d}, "
              f"halo max {r['halo_bytes_max'] / 1e3:7.1f} kB, compute {r['compute_s'] * 1e3:9.3f} ms, "
              f"E aries {r['aries_efficiency']:.2f}, slingshot {r['slingshot_efficiency']:.2f}")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    x = [r["ranks"] for r in rows]
    ax.plot(x, [r["aries_efficiency"] for r in rows], "--", color="C1", label=f"predicted, {list(NETWORKS)[0]}")
    ax.plot(x, [r["slingshot_efficiency"] for r in rows], "--", color="C2", label=f"predicted, {list(NETWORKS)[1]}")
    mx = [int(r["ranks"]) for r in measured]
    my = [float(r["efficiency"]) for r in measured]
    ax.plot(mx, my, "o", color="C0", label=f"measured here ({base['particles']} spheres, shared memory)")
    for r in measured:
        if r["oversubscribed"] == "True":
            ax.plot(int(r["ranks"]), float(r["efficiency"]), "s", mfc="none", mec="C3", ms=12)
    ax.plot([], [], "s", mfc="none", mec="C3", ms=12, label="oversubscribed")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xscale("log")
    ax.set_ylim(0, 1.1)
    ax.set_xlabel("ranks")
    ax.set_ylabel("strong-scaling efficiency")
    ax.set_title(f"notched bar, {rows[0]['particles']:.2g} spheres: predicted (lines) and measured (points)", fontsize=9)
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    fig.savefig(os.path.join(root, "scaling_prediction.png"), dpi=120)
    print(f"predict.py: {root}/prediction.csv, {root}/scaling_prediction.png")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Check what bench/scaling/run.sh and collect.py left in a results directory.

    check_scaling.py DIR LAUNCHER CORES RANKS...

Expected: DIR/scaling.csv with one row per study (strong, weak) and rank count, each from LAUNCHER, with the
points above CORES ranks (1 thread each) marked oversubscribed and the others not; a strong-scaling particle
count the same for every R and a weak one growing with R; efficiency 1 at the smallest R; every phase's
slowest-rank time at least its mean over the ranks (summary.json's timings_per_rank_seconds); and the four
plots (scaling_time, scaling_efficiency, scaling_phases, scaling_phases_per_rank) as PNG images of at least
400 x 300 pixels. Prints each problem; exit 1 if there is one.
"""
import csv
import os
import struct
import sys

PLOTS = ["scaling_time.png", "scaling_efficiency.png", "scaling_phases.png", "scaling_phases_per_rank.png"]


def png_size(path):
    with open(path, "rb") as f:
        head = f.read(24)
    if len(head) < 24 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        return None
    return struct.unpack(">II", head[16:24])


def main():
    root, launcher, cores = sys.argv[1], sys.argv[2], int(sys.argv[3])
    ranks = sorted(int(r) for r in sys.argv[4:])
    problems = []
    path = os.path.join(root, "scaling.csv")
    if not os.path.exists(path):
        sys.exit(f"check_scaling: {path} is missing")
    rows = list(csv.DictReader(open(path)))
    found = sorted((r["study"], int(r["ranks"])) for r in rows)
    wanted = sorted((s, r) for s in ("strong", "weak") for r in ranks)
    if found != wanted:
        problems.append(f"scaling.csv has the points {found}, expected {wanted}")
    for r in rows:
        name = f"{r['study']} {r['ranks']} ranks"
        if r["launcher"] != launcher:
            problems.append(f"{name}: launcher {r['launcher']}, expected {launcher}")
        over = int(r["ranks"]) * int(r["threads"]) > cores
        if r["oversubscribed"] != str(over):
            problems.append(f"{name}: oversubscribed {r['oversubscribed']}, expected {over} ({cores} cores)")
        if not float(r["time_per_step_s"]) > 0:
            problems.append(f"{name}: time per step {r['time_per_step_s']}")
        for key in r:
            if key.endswith("_max_over_mean") and r[key] and float(r[key]) < 1.0 - 1e-9:
                problems.append(f"{name}: {key} = {r[key]} below 1 (slowest rank below the mean)")
        if "loop_max_over_mean" not in r:
            problems.append(f"{name}: no per-rank columns (loop_max_over_mean)")
    for study in ("strong", "weak"):
        pts = sorted((r for r in rows if r["study"] == study), key=lambda r: int(r["ranks"]))
        if not pts:
            continue
        if abs(float(pts[0]["efficiency"]) - 1.0) > 1e-9:
            problems.append(f"{study}: efficiency {pts[0]['efficiency']} at the smallest rank count, expected 1")
        counts = [int(r["particles"]) for r in pts]
        if study == "strong" and len(set(counts)) != 1:
            problems.append(f"strong: particle counts {counts} differ")
        if study == "weak" and counts != sorted(set(counts)):
            problems.append(f"weak: particle counts {counts} do not grow with the ranks")
    for plot in PLOTS:
        p = os.path.join(root, plot)
        size = png_size(p) if os.path.exists(p) else None
        if size is None or size[0] < 400 or size[1] < 300:
            problems.append(f"{plot}: {'missing' if not os.path.exists(p) else f'not a PNG of 400 x 300 or more ({size})'}")
    for p in problems:
        print(f"check_scaling: {p}")
    if problems:
        return 1
    print(f"check_scaling: {root}: {len(rows)} points ({launcher}), {len(PLOTS)} plots")
    return 0


if __name__ == "__main__":
    sys.exit(main())

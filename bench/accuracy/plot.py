#!/usr/bin/python3
"""Plots DIR/accuracy.csv (written by numfrac_accuracy) as relative error against wall time: DIR/accuracy.png.

usage: /usr/bin/python3 bench/accuracy/plot.py DIR
"""
import csv
import sys
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(directory):
    series = defaultdict(list)
    with open(f"{directory}/accuracy.csv", newline="") as f:
        for row in csv.DictReader(f):
            label = f"{row['case']} {row['law']}"
            if row["case"] == "frequency_1":
                label += f" dt={float(row['dt_fraction']):g} dt_c"
            series[label].append((float(row["wall_seconds"]), max(float(row["relative_error"]), 1e-17),
                                  int(row["particles"])))
    fig, ax = plt.subplots(figsize=(8, 5.5))
    for label, points in sorted(series.items()):
        points.sort(key=lambda p: p[2])
        ax.loglog([p[0] for p in points], [p[1] for p in points], marker="o", label=label)
        for wall, error, n in points:
            ax.annotate(str(n), (wall, error), textcoords="offset points", xytext=(3, 3), fontsize=7)
    ax.set_xlabel("wall time per case (s), 1 thread")
    ax.set_ylabel("relative error")
    ax.set_title("numfrac beam validation: error against cost (labels: particles)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(f"{directory}/accuracy.png", dpi=120)
    print(f"written: {directory}/accuracy.png")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])

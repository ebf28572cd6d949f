"""The resolution table of bench/calving/resolution.sh: one row per spacing from each run's icebergs.csv,
calving.csv, calving_fit.csv and wall time. A 2D run's volumes are areas times the lattice's thickness, which is
its spacing, so the table gives areas (volume / spacing) to compare spacings. Usage:
resolution_table.py OUT_DIR SPACING ..."""
import csv
import json
import statistics
import sys


def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def main(out, spacings):
    print("| spacing (m) | particles | first calving t (s) | icebergs | calved area (m²) | "
          "largest iceberg (m²) | median iceberg (m²) | fitted τ | wall (s) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for s in spacings:
        run = f"{out}/spacing_{s}"
        bergs = rows(f"{run}/icebergs.csv")
        history = rows(f"{run}/calving.csv")
        with open(f"{run}/summary.json") as f:
            particles = json.load(f)["particles"]
        first = f"{float(bergs[0]['time']):.2f}" if bergs else "none"
        thickness = float(s)
        volumes = [float(b["volume"]) / thickness for b in bergs]
        calved = max((float(h["calved_volume"]) for h in history), default=0.0) / thickness
        tau = "–"
        try:
            for fit in rows(f"{run}/calving_fit.csv"):
                if fit["model"] == "power_law":
                    tau = f"{float(fit['exponent']):.1f} ± {float(fit['exponent_uncertainty']):.1f}"
        except (OSError, KeyError, ValueError):
            pass
        with open(f"{run}.wall") as f:
            wall = float(f.read().split()[1])
        largest = f"{max(volumes):.3g}" if volumes else "–"
        median = f"{statistics.median(volumes):.3g}" if volumes else "–"
        print(f"| {s} | {particles} | {first} | {len(bergs)} | {calved:.3g} | {largest} | {median} | {tau} | "
              f"{wall:.0f} |")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2:])

#!/usr/bin/env python3
"""Compare two numfrac run directories for the same bits: the chained run against the run never stopped.

    compare_runs.py REFERENCE_DIR RUN_DIR

Compared exactly: every dataset and attribute of every snapshot in snapshots.h5 (positions, velocities,
orientations, broken bonds, ...), events.csv, diagnostics.csv without its wall-clock columns and the two
columns a restart may change (contact_list_builds: a restart builds the contact list once more;
contact_elastic: a sum in the contact list's order; docs/checkpoint-restart.md), and summary.json without
its timings, memory figures and the process's halo and rebalancing counts (a restarted process counts from its
own start). Prints each difference; exit 1 if there is one.
"""
import csv
import json
import sys

import h5py

REPORT_ONLY_DIAGNOSTICS = {"wall_seconds", "contact_list_builds", "contact_elastic"}
REPORT_ONLY_SUMMARY = {"wall_seconds", "ns_per_particle_step", "ns_per_particle_step_compute",
                       "bytes_per_particle", "bytes_largest_rank", "timings_seconds",
                       "timings_per_rank_seconds", "halo", "rebalance", "setup_memory"}


def compare_snapshots(ref_path, run_path, differences):
    with h5py.File(ref_path, "r") as ref, h5py.File(run_path, "r") as run:
        if sorted(ref.keys()) != sorted(run.keys()):
            differences.append(f"snapshots: {sorted(ref.keys())} against {sorted(run.keys())}")
            return 0
        for name in ref.keys():
            a, b = ref[name], run[name]
            if dict(a.attrs) != dict(b.attrs):
                differences.append(f"{name} attributes: {dict(a.attrs)} against {dict(b.attrs)}")
            if sorted(a.keys()) != sorted(b.keys()):
                differences.append(f"{name}: datasets {sorted(a.keys())} against {sorted(b.keys())}")
                continue
            for field in a.keys():
                x, y = a[field][()], b[field][()]
                # Bytes, not values: the same bits, NaN included.
                if x.shape != y.shape or x.dtype != y.dtype or x.tobytes() != y.tobytes():
                    differences.append(f"{name}/{field} differs")
        return len(ref.keys())


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.reader(f))


def compare_diagnostics(ref_path, run_path, differences):
    ref, run = read_csv(ref_path), read_csv(run_path)
    if ref[0] != run[0]:
        differences.append(f"diagnostics.csv: header {ref[0]} against {run[0]}")
        return
    keep = [i for i, c in enumerate(ref[0]) if c not in REPORT_ONLY_DIAGNOSTICS and not c.startswith("seconds_")]
    if len(ref) != len(run):
        differences.append(f"diagnostics.csv: {len(ref)} rows against {len(run)}")
    for r, (x, y) in enumerate(zip(ref[1:], run[1:]), start=2):
        cols = [ref[0][i] for i in keep if x[i] != y[i]]
        if cols:
            differences.append(f"diagnostics.csv line {r} (step {x[0]}): {', '.join(cols)} differ")
            break


def main():
    ref_dir, run_dir = sys.argv[1], sys.argv[2]
    differences = []
    snapshots = compare_snapshots(f"{ref_dir}/snapshots.h5", f"{run_dir}/snapshots.h5", differences)
    with open(f"{ref_dir}/events.csv") as a, open(f"{run_dir}/events.csv") as b:
        ref_events, run_events = a.read(), b.read()
    if ref_events != run_events:
        differences.append("events.csv differs")
    compare_diagnostics(f"{ref_dir}/diagnostics.csv", f"{run_dir}/diagnostics.csv", differences)
    ref_summary = json.load(open(f"{ref_dir}/summary.json"))
    run_summary = json.load(open(f"{run_dir}/summary.json"))
    for key in sorted(set(ref_summary) | set(run_summary)):
        if key in REPORT_ONLY_SUMMARY or key == "scene":
            continue
        if ref_summary.get(key) != run_summary.get(key):
            differences.append(f"summary.json {key}: {ref_summary.get(key)} against {run_summary.get(key)}")
    for d in differences:
        print(f"compare_runs: {d}")
    if differences:
        return 1
    events = ref_events.count("\n") - 1
    print(f"compare_runs: identical: {snapshots} snapshots, {events} events, "
          f"{len(read_csv(f'{ref_dir}/diagnostics.csv')) - 1} diagnostics rows, summary.json "
          f"(step {ref_summary.get('steps')}, {ref_summary.get('bonds_broken')} bonds broken)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

// Fragments: connected components of the live bond graph (union-find), and their size distribution with a
// fitted power law n(m) ~ m^-tau (NUMFRAC paper, section on fragmentation: tau = (2D - 1)/D for brittle
// fragmentation, 1.5 in 2D and 5/3 in 3D).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "io/snapshot_writer.hpp"

namespace numfrac {

struct Fragment {
  std::int64_t particles = 0;
  double mass = 0.0;                    // kg
  std::array<double, 3> centre{};       // m, centre of mass
  std::int64_t smallest_global_id = 0;  // names the fragment independently of the order of rows
};

// Components of the graph (n vertices, edges as pairs of rows), largest first (ties: smallest global id).
std::vector<Fragment> find_fragments(const SnapshotData& snapshot);

struct SizeBin {
  double low = 0.0, high = 0.0;  // kg, [low, high)
  std::int64_t count = 0;
  double density = 0.0;  // fragments per kg, count / (high - low)
  bool in_fit = false;
};

struct PowerLawFit {
  std::vector<SizeBin> bins;
  double exponent = 0.0;                 // tau of n(m) ~ m^-tau
  double decades = 0.0;                  // log10(high / low) of the fitted range
  double fit_low = 0.0, fit_high = 0.0;  // kg
  int fitted_bins = 0;
  double prefactor = 0.0;  // n(m) = prefactor * m^-tau
};

// Logarithmic bins (bins_per_decade), from the particle mass up. Fitted: least squares of log n against log m
// over the bins from min_particles particles up to the last bin before the first one with fewer than
// min_count fragments (the tail of a few large fragments is not a power law).
PowerLawFit fit_size_distribution(const std::vector<Fragment>& fragments, double particle_mass, int bins_per_decade = 5,
                                  double min_particles = 2.0, int min_count = 3);

// DIR/fragments.csv (one row per fragment, in the order given) and DIR/fragment_sizes.csv (one row per bin),
// each through a temporary name and a rename: complete or absent.
void write_fragment_csvs(const std::string& directory, const std::vector<Fragment>& fragments, const PowerLawFit& fit);

// DIR/fragment_sizes.png from the two CSV files (the figure "fragments"; time, step and dimension label it).
// When it cannot be drawn, one warning line on stderr says why and what was written; returns whether it was.
bool draw_fragment_sizes(const std::string& directory, double time, std::int64_t step, int dimension);

// `numfrac fragments RUN_DIR [--snapshot K]`: reads RUN_DIR/snapshots.h5 (the last snapshot by default; K < 0
// counts from the end), writes RUN_DIR/fragments.csv, fragment_sizes.csv and fragment_sizes.png, prints a
// summary. Returns the exit status: a figure that cannot be drawn (no python3 or matplotlib) is a warning.
int fragments_command(const std::string& run_dir, long long snapshot, int bins_per_decade);

}  // namespace numfrac

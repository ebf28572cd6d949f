#include "analysis/fragments.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <numeric>

#include "io/figure.hpp"
#include "io/text_output.hpp"
#include "model/errors.hpp"

namespace numfrac {
namespace {

struct UnionFind {
  std::vector<std::int64_t> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  std::int64_t find(std::int64_t a) {
    while (parent[static_cast<std::size_t>(a)] != a) {
      parent[static_cast<std::size_t>(a)] = parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(a)])];
      a = parent[static_cast<std::size_t>(a)];
    }
    return a;
  }
  void unite(std::int64_t a, std::int64_t b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[static_cast<std::size_t>(std::max(a, b))] = std::min(a, b);
  }
};

}  // namespace

std::vector<Fragment> find_fragments(const SnapshotData& s) {
  const std::vector<std::int64_t>& global_id = s.global_id();
  const std::vector<double>& position = s.position();
  const std::vector<double>& mass = s.real("mass");
  const std::size_t n = global_id.size();
  UnionFind sets(n);
  for (std::size_t k = 0; k + 1 < s.bonds.size(); k += 2) sets.unite(s.bonds[k], s.bonds[k + 1]);
  std::map<std::int64_t, Fragment> by_root;
  for (std::size_t a = 0; a < n; ++a) {
    Fragment& f = by_root[sets.find(static_cast<std::int64_t>(a))];
    const double m = mass.empty() ? 1.0 : mass[a];
    if (f.particles == 0 || global_id[a] < f.smallest_global_id) f.smallest_global_id = global_id[a];
    ++f.particles;
    f.mass += m;
    for (int c = 0; c < 3; ++c) f.centre[c] += m * position[3 * a + c];
  }
  std::vector<Fragment> out;
  out.reserve(by_root.size());
  for (auto& [root, f] : by_root) {
    for (double& c : f.centre) c /= f.mass;
    out.push_back(f);
  }
  std::sort(out.begin(), out.end(), [](const Fragment& a, const Fragment& b) {
    return a.mass != b.mass ? a.mass > b.mass : a.smallest_global_id < b.smallest_global_id;
  });
  return out;
}

PowerLawFit fit_size_distribution(const std::vector<Fragment>& fragments, double m0, int bins_per_decade,
                                  double min_particles, int min_count) {
  PowerLawFit fit;
  if (fragments.empty() || !(m0 > 0.0)) return fit;
  const double largest = fragments.front().mass;
  const double ratio = std::pow(10.0, 1.0 / bins_per_decade);
  // Edges at m0 10^(k/b - 1/(2b)): bin k is centred (in log) on m0 10^(k/b), so the first holds single particles.
  std::vector<double> sum_log;
  for (double low = m0 / std::sqrt(ratio); low <= largest * 1.000001; low *= ratio) {
    SizeBin bin;
    bin.low = low;
    bin.high = low * ratio;
    fit.bins.push_back(bin);
    sum_log.push_back(0.0);
  }
  for (const Fragment& f : fragments) {
    const auto k = static_cast<std::size_t>(std::floor(std::log(f.mass / fit.bins[0].low) / std::log(ratio)));
    const std::size_t at = std::min(k, fit.bins.size() - 1);
    ++fit.bins[at].count;
    sum_log[at] += std::log10(f.mass);
  }
  // Width: the number of whole-particle sizes s m0 in the bin (fragments of a lattice come in those), in kg.
  std::vector<double> centre(fit.bins.size(), 0.0);
  for (std::size_t k = 0; k < fit.bins.size(); ++k) {
    SizeBin& b = fit.bins[k];
    const double sizes = std::ceil(b.high / m0 - 1e-9) - std::ceil(b.low / m0 - 1e-9);
    const double width = sizes >= 1.0 ? sizes * m0 : b.high - b.low;
    b.density = double(b.count) / width;
    centre[k] = b.count ? sum_log[k] / double(b.count) : 0.0;
  }
  std::size_t first = 0;
  while (first < fit.bins.size() && fit.bins[first].high <= min_particles * m0 * 1.000001) ++first;
  std::size_t last = first;
  while (last < fit.bins.size() && fit.bins[last].count >= min_count) ++last;
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  int used = 0;
  for (std::size_t k = first; k < last; ++k) {
    const double x = centre[k], y = std::log10(fit.bins[k].density);
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
    ++used;
    fit.bins[k].in_fit = true;
  }
  fit.fitted_bins = used;
  if (used >= 3) {
    const double slope = (used * sxy - sx * sy) / (used * sxx - sx * sx);
    fit.exponent = -slope;
    fit.prefactor = std::pow(10.0, (sy - slope * sx) / used);
    fit.fit_low = fit.bins[first].low;
    fit.fit_high = fit.bins[last - 1].high;
    fit.decades = std::log10(fit.fit_high / fit.fit_low);
  } else {
    for (SizeBin& b : fit.bins) b.in_fit = false;
    fit.fitted_bins = 0;
  }
  return fit;
}

void write_fragment_csvs(const std::string& directory, const std::vector<Fragment>& fragments, const PowerLawFit& fit) {
  auto csv_row = [](std::string& out, const std::vector<double>& values) {
    char b[32];
    for (std::size_t k = 0; k < values.size(); ++k) {
      std::snprintf(b, sizeof b, "%.17g", values[k]);
      if (k) out += ',';
      out += b;
    }
    out += "\n";
  };
  std::string list = "rank,particles,mass,x,y,z,smallest_global_id\n";
  for (std::size_t k = 0; k < fragments.size(); ++k) {
    const Fragment& f = fragments[k];
    csv_row(list, {double(k), double(f.particles), f.mass, f.centre[0], f.centre[1], f.centre[2],
                   double(f.smallest_global_id)});
  }
  write_file_atomically(directory + "/fragments.csv", list);
  std::string sizes = "mass_low,mass_high,count,density,in_fit\n";
  for (const SizeBin& b : fit.bins) csv_row(sizes, {b.low, b.high, double(b.count), b.density, b.in_fit ? 1.0 : 0.0});
  write_file_atomically(directory + "/fragment_sizes.csv", sizes);
}

bool draw_fragment_sizes(const std::string& directory, double time, std::int64_t step, int dimension) {
  char time_text[32];
  std::snprintf(time_text, sizeof time_text, "%.17g", time);
  std::string why;
  if (draw_figure("fragments", directory, directory + "/fragment_sizes.png",
                  {"--time", time_text, "--step", std::to_string(step), "--dimension", std::to_string(dimension)},
                  &why))
    return true;
  std::fprintf(stderr,
               "numfrac fragments: warning: %s/fragment_sizes.png not drawn: %s; "
               "fragments.csv and fragment_sizes.csv are written\n",
               directory.c_str(), why.c_str());
  return false;
}

namespace {

// A snapshot read from a file is checked before it is indexed: the arrays agree on the particle count and every
// bond end is a row of them.
void check_snapshot_rows(const SnapshotData& s, const std::string& where) {
  const std::size_t n = s.global_id().size();
  const std::vector<double>& mass = s.real("mass");
  if (n == 0) throw InputError(where + ": holds no particle");
  if (s.position().size() != 3 * n || (!mass.empty() && mass.size() != n))
    throw InputError(where + ": the particle datasets disagree on the number of particles (global_id " +
                     std::to_string(n) + ", position " + std::to_string(s.position().size() / 3) + ", mass " +
                     std::to_string(mass.size()) + ")");
  if (s.bonds.size() % 2 != 0) throw InputError(where + ": the bond rows do not hold two ends each");
  for (std::size_t k = 0; k < s.bonds.size(); ++k)
    if (s.bonds[k] < 0 || s.bonds[k] >= static_cast<std::int64_t>(n))
      throw InputError(where + ": bond " + std::to_string(k / 2) + " has the end " + std::to_string(s.bonds[k]) +
                       ", not a particle row 0.." + std::to_string(n - 1));
}

}  // namespace

int fragments_command(const std::string& run_dir, long long snapshot, int bins_per_decade) {
  const std::string h5 = run_dir + "/snapshots.h5";
  if (!std::filesystem::exists(h5))
    throw InputError(h5 + ": no such file (give the output directory of a run that wrote snapshots)");
  const std::size_t count = snapshot_count(h5);
  if (count == 0) throw InputError(h5 + ": holds no complete snapshot");
  const long long index = snapshot < 0 ? static_cast<long long>(count) + snapshot : snapshot;
  if (index < 0 || index >= static_cast<long long>(count))
    throw InputError("--snapshot " + std::to_string(snapshot) + ": " + h5 + " holds snapshots 0.." +
                     std::to_string(count - 1) + " (negative counts from the end)");
  const SnapshotData s = read_snapshot(h5, static_cast<std::size_t>(index));
  check_snapshot_rows(s, h5 + ", snapshot " + std::to_string(index));
  const std::vector<Fragment> fragments = find_fragments(s);
  const std::vector<double>& mass = s.real("mass");
  const double m0 = mass.empty() ? 1.0 : *std::min_element(mass.begin(), mass.end());
  const PowerLawFit fit = fit_size_distribution(fragments, m0, bins_per_decade);

  write_fragment_csvs(run_dir, fragments, fit);
  const bool drawn = draw_fragment_sizes(run_dir, s.time, s.step, s.dimension);

  std::printf("snapshot %lld of %zu: step %lld, t = %.6g s, %zu particles, %zu live bonds\n", index, count,
              static_cast<long long>(s.step), s.time, s.global_id().size(), s.bonds.size() / 2);
  std::printf("fragments: %zu; largest %lld particles (%.4g kg, %.1f%% of the mass); single particles %lld\n",
              fragments.size(), static_cast<long long>(fragments.front().particles), fragments.front().mass,
              100.0 * fragments.front().mass /
                  std::accumulate(fragments.begin(), fragments.end(), 0.0,
                                  [](double a, const Fragment& f) { return a + f.mass; }),
              static_cast<long long>(std::count_if(fragments.begin(), fragments.end(),
                                                   [](const Fragment& f) { return f.particles == 1; })));
  if (fit.fitted_bins > 0)
    std::printf(
        "power law n(m) ~ m^-tau: tau = %.3f over %.2f decades (%.4g to %.4g kg, %d bins); "
        "brittle fragmentation predicts (2D-1)/D = %.3f\n",
        fit.exponent, fit.decades, fit.fit_low, fit.fit_high, fit.fitted_bins, s.dimension == 2 ? 1.5 : 5.0 / 3.0);
  else std::printf("power law: too few fragment sizes to fit (need 3 bins of >= 3 fragments from 2 particles up)\n");
  std::printf("wrote %s/fragments.csv, fragment_sizes.csv%s\n", run_dir.c_str(), drawn ? ", fragment_sizes.png" : "");
  return 0;
}

}  // namespace numfrac

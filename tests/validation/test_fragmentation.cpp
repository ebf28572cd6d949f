// Impact fragmentation (issue 4): the shipped impact scenes shatter into fragments whose mass distribution
// has a power-law range n(m) ~ m^-tau, fitted over at least 1.5 decades, with tau within 0.15 of the brittle
// fragmentation value (2D - 1)/D (1.5 in 2D, 5/3 in 3D). The files `numfrac fragments` writes for them: the two
// CSV files hold the fragments and bins exactly, and the figure (python/numfrac_plot) is a whole PNG whose
// legend carries the same exponent.
#include <gtest/gtest.h>

#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include "analysis/fragments.hpp"
#include "io/figure.hpp"
#include "io/scene_reader.hpp"
#include "support/scenes.hpp"

using namespace numfrac;

namespace {

// Runs a shipped scene to its end time (as `numfrac run` does) and returns the fragments of its final state.
template <int D>
std::vector<Fragment> shatter(const std::string& file, std::uint64_t seed, double* particle_mass) {
  const Scene scene =
      read_scene_file(std::string(NUMFRAC_SOURCE_DIR) + "/scenes/" + file, {"fracture.seed=" + std::to_string(seed)});
  Simulation<D> sim(scene, build_body<D>(scene));
  sim.set_dt(scene.time.safety * sim.step_bound(true).lanczos);
  const auto steps = static_cast<std::int64_t>(std::ceil(*scene.time.end_time / sim.dt() - 1e-9));
  for (std::int64_t n = 0; n < steps; ++n) sim.step(false);
  const Particles<D>& p = sim.particles();
  *particle_mass = *std::min_element(p.mass.begin(), p.mass.begin() + static_cast<std::ptrdiff_t>(p.n_owned));
  return find_fragments(make_snapshot(p, sim.bonds(), sim.step_index(), sim.time()));
}

PowerLawFit fit_pooled(std::vector<Fragment> fragments, double particle_mass, int runs) {
  std::sort(fragments.begin(), fragments.end(), [](const Fragment& a, const Fragment& b) { return a.mass > b.mass; });
  // The tail cut (a bin with fewer than 3 fragments per run) scales with the number of runs pooled.
  return fit_size_distribution(fragments, particle_mass, 5, 2.0, 3 * runs);
}

// The rows of a CSV file of numbers, the header line left out.
std::vector<std::vector<double>> csv_rows(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  std::vector<std::vector<double>> rows;
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::stringstream fields(line);
    for (std::string field; std::getline(fields, field, ',');) row.push_back(std::strtod(field.c_str(), nullptr));
    rows.push_back(row);
  }
  return rows;
}

// Writes the command's files for these fragments and their fit into a fresh folder and checks them: every
// fragment and bin reads back exactly from the CSV files, and the figure is a whole PNG fitted with the same
// exponent (when python3 with matplotlib is there to draw it).
void check_command_files(const std::vector<Fragment>& fragments, const PowerLawFit& fit, int dimension) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() /
                       ("numfrac_fragmentation_" + std::to_string(dimension) + "d_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  write_fragment_csvs(dir.string(), fragments, fit);
  const auto listed = csv_rows(dir / "fragments.csv");
  ASSERT_EQ(listed.size(), fragments.size());
  for (std::size_t k = 0; k < fragments.size(); ++k) {
    const Fragment& f = fragments[k];
    EXPECT_EQ(listed[k], (std::vector<double>{double(k), double(f.particles), f.mass, f.centre[0], f.centre[1],
                                              f.centre[2], double(f.smallest_global_id)}))
        << "fragment " << k;
  }
  const auto bins = csv_rows(dir / "fragment_sizes.csv");
  ASSERT_EQ(bins.size(), fit.bins.size());
  for (std::size_t k = 0; k < bins.size(); ++k) {
    const SizeBin& b = fit.bins[k];
    EXPECT_EQ(bins[k], (std::vector<double>{b.low, b.high, double(b.count), b.density, b.in_fit ? 1.0 : 0.0}))
        << "bin " << k;
  }
  std::string message;
  const fs::path png = dir / "fragment_sizes.png";
  const bool drawn =
      draw_figure("fragments", dir.string(), png.string(), {"--dimension", std::to_string(dimension)}, &message);
  std::string bytes;
  if (drawn) {
    std::ifstream in(png, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  fs::remove_all(dir);
  if (!drawn) {
    // Only a missing interpreter or matplotlib excuses a missing figure.
    ASSERT_NE(message.find("is not installed"), std::string::npos) << message;
    std::printf("figure not checked: %s\n", message.c_str());
    return;
  }
  std::printf("numfrac_plot: %s\n", message.c_str());
  EXPECT_GT(bytes.size(), 20000u);
  EXPECT_EQ(bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_EQ(bytes.substr(12, 4), "IHDR");
  EXPECT_EQ(bytes.substr(bytes.size() - 8, 4), "IEND");
  const std::size_t at = message.find("tau = ");
  ASSERT_NE(at, std::string::npos) << message;
  EXPECT_NEAR(std::stod(message.substr(at + 6)), fit.exponent, 1e-6) << message;
}

}  // namespace

// A disc at 3 m/s onto a wall, three seeds of the strength disorder pooled (one seed scatters by about
// +-0.12 in tau: 1.523, 1.591, 1.766, measured).
TEST(Fragmentation, ImpactedDisc2DHasTheBrittleExponent) {
  omp_set_num_threads(2);  // the states do not depend on it
  std::vector<Fragment> pooled;
  double m0 = 0.0;
  for (std::uint64_t seed : {1, 2, 3}) {
    const std::vector<Fragment> f = shatter<2>("impact_disc_2d.toml", seed, &m0);
    pooled.insert(pooled.end(), f.begin(), f.end());
  }
  omp_set_num_threads(1);
  const PowerLawFit fit = fit_pooled(pooled, m0, 3);
  std::printf("2D impact, 3 seeds: %zu fragments, tau = %.3f over %.2f decades (%d bins); (2D-1)/D = 1.5\n",
              pooled.size(), fit.exponent, fit.decades, fit.fitted_bins);
  EXPECT_GE(fit.decades, 1.5);
  EXPECT_NEAR(fit.exponent, 1.5, 0.15);
  std::sort(pooled.begin(), pooled.end(), [](const Fragment& a, const Fragment& b) { return a.mass > b.mass; });
  check_command_files(pooled, fit, 2);
}

// A sphere at 10 m/s onto a wall.
TEST(Fragmentation, ImpactedSphere3DHasTheBrittleExponent) {
  omp_set_num_threads(2);
  double m0 = 0.0;
  const std::vector<Fragment> f = shatter<3>("impact_sphere_3d.toml", 1, &m0);
  omp_set_num_threads(1);
  const PowerLawFit fit = fit_pooled(f, m0, 1);
  std::printf("3D impact: %zu fragments, tau = %.3f over %.2f decades (%d bins); (2D-1)/D = 5/3\n", f.size(),
              fit.exponent, fit.decades, fit.fitted_bins);
  EXPECT_GE(fit.decades, 1.5);
  EXPECT_NEAR(fit.exponent, 5.0 / 3.0, 0.15);
  check_command_files(f, fit, 3);
}

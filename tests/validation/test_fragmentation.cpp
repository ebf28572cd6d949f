// Impact fragmentation (issue 4): the shipped impact scenes shatter into fragments whose mass distribution
// has a power-law range n(m) ~ m^-tau, fitted over at least 1.5 decades, with tau within 0.15 of the brittle
// fragmentation value (2D - 1)/D (1.5 in 2D, 5/3 in 3D).
#include <gtest/gtest.h>

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "analysis/fragments.hpp"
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
}

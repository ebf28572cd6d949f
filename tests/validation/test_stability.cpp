// Stability bound (docs/validation.md): at 0.95 of the computed critical step a shaken lattice stays
// bounded; at 1.05 the run is stopped with a message naming the growing particle. The reference critical
// step of a central-force triangular lattice is 0.8165 sqrt(m / k_n) (docs/validation.md).
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "support/scenes.hpp"

using namespace numfrac;
using namespace numfrac::testing;

namespace {

// Runs `steps` at `fraction` of the critical step; returns the largest speed seen relative to the start.
template <int D>
double run_at_fraction(const std::string& toml, double fraction, int steps, std::string* failure) {
  TestRun<D> run(toml);
  const StepBound bound = run.sim.step_bound(true);
  EXPECT_TRUE(std::isfinite(bound.lanczos));
  // The Gershgorin bound is safe: never above the sharp one.
  EXPECT_LE(bound.gershgorin, bound.lanczos * (1.0 + 1e-9));
  run.sim.set_dt(fraction * bound.lanczos);
  return shaken_growth(run.sim, steps, failure);
}

TEST(Stability, Lattice3DBoundedAt095CaughtAt105) {
  std::string failure;
  const double growth = run_at_fraction<3>(block_3d(true), 0.95, 3000, &failure);
  EXPECT_TRUE(failure.empty()) << failure;
  EXPECT_LT(growth, 10.0);  // bounded (at 1.05 the top mode grows 1.88x per step)
  failure.clear();
  run_at_fraction<3>(block_3d(true), 1.05, 3000, &failure);
  ASSERT_FALSE(failure.empty()) << "a run at 1.05 of the critical step was not stopped";
  EXPECT_NE(failure.find("unstable at step"), std::string::npos) << failure;
  EXPECT_NE(failure.find("particle "), std::string::npos) << failure;
  EXPECT_NE(failure.find("of the computed critical step"), std::string::npos) << failure;
}

TEST(Stability, Lattice2DBoundedAt095CaughtAt105) {
  std::string failure;
  const double growth = run_at_fraction<2>(plate_2d(false), 0.95, 3000, &failure);
  EXPECT_TRUE(failure.empty()) << failure;
  EXPECT_LT(growth, 10.0);
  failure.clear();
  run_at_fraction<2>(plate_2d(false), 1.05, 3000, &failure);
  ASSERT_FALSE(failure.empty()) << "a run at 1.05 of the critical step was not stopped";
  EXPECT_NE(failure.find("particle "), std::string::npos) << failure;
}

// Damping does not move the bound: the damped central difference is stable iff omega dt < 2.
TEST(Stability, DampedLatticeSameBound) {
  std::string failure;
  const double growth = run_at_fraction<2>(plate_2d(false, 50.0), 0.95, 3000, &failure);
  EXPECT_TRUE(failure.empty()) << failure;
  // Not being stopped is not enough: a run stops only once a particle covers half its radius in one step, here
  // about 2.6e5 times the shaken speed (radius 0.05 m, dt 6.8e-5 s, speeds up to 1.4e-3 m/s).
  EXPECT_LT(growth, 10.0);
  failure.clear();
  run_at_fraction<2>(plate_2d(false, 50.0), 1.05, 3000, &failure);
  EXPECT_FALSE(failure.empty());
}

// Central springs only (nu = 1/3 gives k_bend = 0): the triangular lattice's critical step is
// 0.8165 sqrt(m/k_n) for the infinite lattice; a finite free sample's top mode is at most that fast.
TEST(Stability, TriangularCentralForceReference) {
  const std::string toml = plate_2d(false, 0.0, 1.0 / 3.0, "");
  TestRun<2> run(toml, {"geometry.shape.max=[3.0, 2.6]"});
  const StepBound bound = run.sim.step_bound(true);
  const double m = run.sim.particles().mass[0];
  const double k_n = run.sim.body().bond_types[0].beam.k_n;
  const double reference = 0.8165 * std::sqrt(m / k_n);
  // Finite-size: the free-surface modes lie just below the bulk band edge; 1 % covers a 30 x 30 sample.
  EXPECT_GE(bound.lanczos_translation, reference * (1.0 - 1e-3));
  EXPECT_LE(bound.lanczos_translation, reference * 1.01);
}

}  // namespace

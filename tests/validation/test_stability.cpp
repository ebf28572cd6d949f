// Stability bound (docs/validation.md): at 0.95 of the computed critical step a shaken lattice stays
// bounded; at 1.05 the run is stopped with a message naming the growing particle. The reference critical
// step of a central-force triangular lattice is 0.8165 sqrt(m / k_n) (docs/validation.md).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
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

// The measured case: a bonded FCC ball of rock (wave speed sqrt(E/rho) = 2774 m/s) thrown at a wall at
// 1000 m/s (0.36 of it) at the default safety 0.5. Its particles change speed by up to 2000 m/s within the
// contact, but the guard watches dt |dv| against the radius, which the bounce keeps below a half: the impact
// completes and its energy never rises above the initial kinetic energy. The same ball at 1.05 of the critical
// step is stopped with the named-particle message.
std::string ball_at_a_wall() {
  return "dimension = 3\n" + material_table("rock", "2600.0", "2.0e10", "0.2", "damping = 0.0\n") +
         lattice_table("fcc", "0.004") +
         "[geometry]\nshape = { type = \"sphere\", center = [0.0, 0.0, 0.0], radius = 0.02 }\n"
         "[contacts]\nmodel = \"hertz\"\nrestitution = 0.5\nfriction = 0.3\n"
         "[walls.target]\npoint = [0.0, 0.0, -0.0215]\nnormal = [0.0, 0.0, 1.0]\n"
         "[groups.thrown]\nregion = { type = \"sphere\", center = [0.0, 0.0, 0.0], radius = 1.0 }\n"
         "initial_velocity = [0.0, 0.0, -1000.0]\n" +
         auto_steps(10) + no_snapshots();
}

TEST(StabilityGuard, BallThrownAtAWallAt036OfTheWaveSpeedCompletes) {
  TestRun<3> run(ball_at_a_wall());
  const double critical = run.sim.step_bound(true).lanczos;
  run.sim.set_dt(0.5 * critical);
  double initial = 0.0, highest = 0.0, worst_imbalance = 0.0, mean_vz = 0.0;
  std::string failure;
  try {
    // 120 steps of 0.46 us: through the 40 us of the impact and the rebound.
    for (int n = 0; n <= 120; ++n) {
      run.sim.step(true);
      const EnergyLedger& l = run.sim.ledger();
      const double total = l.kinetic() + l.elastic + l.contact_elastic;
      if (n == 0) initial = total;
      highest = std::max(highest, total);
      worst_imbalance = std::max(worst_imbalance, std::fabs(l.relative_imbalance()));
    }
  } catch (const UnstableError& e) {
    failure = e.what();
  }
  EXPECT_TRUE(failure.empty()) << failure;
  const Particles<3>& p = run.sim.particles();
  for (std::size_t a = 0; a < p.n_owned; ++a) mean_vz += p.velocity[a][2] / static_cast<double>(p.n_owned);
  std::printf("critical step %.4g s; highest energy / initial %.6f; ledger %.2e; mean vz after %.1f m/s\n", critical,
              highest / initial, worst_imbalance, mean_vz);
  EXPECT_GT(mean_vz, 0.0) << "the ball did not rebound";
  EXPECT_LE(highest, initial * (1.0 + 1e-3));  // the energy never rose
  EXPECT_LT(worst_imbalance, 2e-3);

  TestRun<3> unstable(ball_at_a_wall());
  unstable.sim.set_dt(1.05 * critical);
  failure.clear();
  try {
    for (int n = 0; n < 3000; ++n) unstable.sim.step(false);
  } catch (const UnstableError& e) {
    failure = e.what();
  }
  ASSERT_FALSE(failure.empty()) << "the ball at 1.05 of the critical step was not stopped";
  EXPECT_NE(failure.find("unstable at step"), std::string::npos) << failure;
  EXPECT_NE(failure.find("particle "), std::string::npos) << failure;
  EXPECT_NE(failure.find("left its inertial path"), std::string::npos) << failure;
}

}  // namespace

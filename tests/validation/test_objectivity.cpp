// Objectivity (docs/architecture.md, Contracts): a pre-strained body rotated rigidly by large angles about skew
// axes has rotated forces and torques and the same energy (1e-10 relative); a rigid translation changes
// nothing.
#include <gtest/gtest.h>

#include <cmath>

#include "support/scenes.hpp"

using namespace numfrac;
using namespace numfrac::testing;

namespace {

struct Loads3D {
  std::vector<Vec3> force, torque;
  double energy;
};

Loads3D loads(Simulation<3>& sim) {
  const double e = sim.compute_bond_forces(true);
  return {sim.particles().force, sim.particles().torque, e};
}

double largest(const std::vector<Vec3>& v) {
  double m = 0.0;
  for (const Vec3& x : v) m = std::max(m, norm(x));
  return m;
}

TEST(Objectivity, RigidRotation3D) {
  TestRun<3> run(block_3d(false));
  Particles<3>& p = run.sim.particles();
  prestrain(p, 0.01, 97);
  const std::vector<Vec3> x0 = p.position;
  const std::vector<Quat> q0 = p.orientation;
  const Loads3D before = loads(run.sim);
  ASSERT_GT(before.energy, 0.0);
  const double f_scale = largest(before.force), t_scale = largest(before.torque);
  const Vec3 centre{{0.04, 0.02, 0.02}};
  struct Case {
    Vec3 axis;
    double degrees;
  };
  for (const Case c : {Case{{{1, 2, 3}}, 90.0}, Case{{{-0.3, 0.9, 0.2}}, 179.0}, Case{{{0.7, -0.1, -0.6}}, 45.0}}) {
    const Quat R = quat_from_axis_angle(c.axis, c.degrees * M_PI / 180.0);
    for (std::size_t a = 0; a < p.n_owned; ++a) {
      p.position[a] = centre + rotate(R, x0[a] - centre);
      p.orientation[a] = R * q0[a];
    }
    const Loads3D after = loads(run.sim);
    EXPECT_NEAR(after.energy, before.energy, 1e-10 * before.energy) << c.degrees << " degrees";
    double force_error = 0.0, torque_error = 0.0;
    for (std::size_t a = 0; a < p.n_owned; ++a) {
      force_error = std::max(force_error, norm(after.force[a] - rotate(R, before.force[a])));
      torque_error = std::max(torque_error, norm(after.torque[a] - rotate(R, before.torque[a])));
    }
    EXPECT_LT(force_error, 1e-10 * f_scale) << c.degrees << " degrees";
    EXPECT_LT(torque_error, 1e-10 * t_scale) << c.degrees << " degrees";
  }
}

TEST(Objectivity, RigidTranslation3D) {
  TestRun<3> run(block_3d(false));
  Particles<3>& p = run.sim.particles();
  prestrain(p, 0.01, 97);
  const Loads3D before = loads(run.sim);
  for (auto& x : p.position) x += Vec3{{12.5, -3.25, 7.0}};
  const Loads3D after = loads(run.sim);
  EXPECT_NEAR(after.energy, before.energy, 1e-10 * before.energy);
  double force_error = 0.0;
  for (std::size_t a = 0; a < p.n_owned; ++a)
    force_error = std::max(force_error, norm(after.force[a] - before.force[a]));
  // Shifted coordinates round differently (ulp(12.5) ~ 2e-15 m on a 1e-4 m strain): still far below 1e-10.
  EXPECT_LT(force_error, 1e-10 * largest(before.force));
}

TEST(Objectivity, RigidRotation2D) {
  TestRun<2> run(plate_2d(false));
  Particles<2>& p = run.sim.particles();
  prestrain(p, 0.1, 97);
  const std::vector<Vec2> x0 = p.position;
  const std::vector<double> th0 = p.orientation;
  const double e0 = run.sim.compute_bond_forces(true);
  const std::vector<Vec2> f0 = p.force;
  const std::vector<double> t0 = p.torque;
  for (const double degrees : {90.0, 179.0, -123.0}) {
    const double a = degrees * M_PI / 180.0, c = std::cos(a), s = std::sin(a);
    for (std::size_t k = 0; k < p.n_owned; ++k) {
      p.position[k] = Vec2{{c * x0[k][0] - s * x0[k][1], s * x0[k][0] + c * x0[k][1]}};
      p.orientation[k] = th0[k] + a;
    }
    const double e = run.sim.compute_bond_forces(true);
    EXPECT_NEAR(e, e0, 1e-10 * e0);
    double f_scale = 0.0, t_scale = 0.0;
    for (std::size_t k = 0; k < p.n_owned; ++k) {
      f_scale = std::max(f_scale, norm(f0[k]));
      t_scale = std::max(t_scale, std::fabs(t0[k]));
    }
    for (std::size_t k = 0; k < p.n_owned; ++k) {
      const Vec2 rotated{{c * f0[k][0] - s * f0[k][1], s * f0[k][0] + c * f0[k][1]}};
      EXPECT_LT(norm(p.force[k] - rotated), 1e-10 * f_scale);
      EXPECT_LT(std::fabs(p.torque[k] - t0[k]), 1e-10 * t_scale);
    }
  }
}

}  // namespace

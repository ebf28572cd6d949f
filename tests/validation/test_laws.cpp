// Every bond law (shear beam, Euler-Bernoulli, Timoshenko, Lennard-Jones) in 2D and 3D keeps the contracts the
// shear-beam tests check (ARCHITECTURE.md, Contracts and Validation): objectivity under large rigid rotations,
// the computed critical step as the stability limit, and, with laws mixed in one body by bonding.types
// regions, a closing energy ledger.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "support/scenes.hpp"

using namespace numfrac;
using namespace numfrac::testing;

namespace {

const std::array<std::string, 4> kLaws = {"shear_beam", "euler_bernoulli", "timoshenko", "lennard_jones"};

std::vector<std::string> law_override(const std::string& law) { return {"bonding.law=\"" + law + "\""}; }

// Random strain: each particle displaced by up to 1 % of the spacing and rotated by up to 0.05 rad.
template <int D>
void prestrain(Particles<D>& p, double spacing) {
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    for (int c = 0; c < D; ++c) p.position[a][c] += 0.01 * spacing * hashed_uniform(131 * a + c);
    if constexpr (D == 2) {
      p.orientation[a] = 0.05 * hashed_uniform(131 * a + 7);
    } else {
      const Vec3 phi{{hashed_uniform(131 * a + 11), hashed_uniform(131 * a + 13), hashed_uniform(131 * a + 17)}};
      p.orientation[a] = quat_from_rotation_vector(0.05 * phi);
    }
  }
}

double magnitude(double t) { return std::fabs(t); }
double magnitude(const Vec2& v) { return norm(v); }
double magnitude(const Vec3& v) { return norm(v); }

// Largest |after - rotated(before)| over the particles, and the largest |before| (the scale).
template <class T, class Rotate>
std::pair<double, double> rotation_error(const std::vector<T>& before, const std::vector<T>& after, std::size_t n,
                                         Rotate rotated) {
  double error = 0.0, scale = 0.0;
  for (std::size_t a = 0; a < n; ++a) {
    error = std::max(error, magnitude(after[a] - rotated(before[a])));
    scale = std::max(scale, magnitude(before[a]));
  }
  return {error, scale};
}

// Checks one rigid rotation: energy equal, forces rotated, torques rotated (1e-10 relative). Lennard-Jones
// bonds carry no moments: their torques must be exactly zero.
template <class Loads, class RotateForce, class RotateTorque>
void expect_rotated(const Loads& before, const Loads& after, std::size_t n, bool has_torques, RotateForce rf,
                    RotateTorque rt, const std::string& what) {
  EXPECT_NEAR(after.energy, before.energy, 1e-10 * before.energy) << what;
  const auto [force_error, force_scale] = rotation_error(before.force, after.force, n, rf);
  EXPECT_GT(force_scale, 0.0) << what;
  EXPECT_LT(force_error, 1e-10 * force_scale) << what;
  const auto [torque_error, torque_scale] = rotation_error(before.torque, after.torque, n, rt);
  if (has_torques) {
    EXPECT_GT(torque_scale, 0.0) << what;
    EXPECT_LT(torque_error, 1e-10 * torque_scale) << what;
  } else {
    EXPECT_EQ(torque_scale, 0.0) << what;
    EXPECT_EQ(torque_error, 0.0) << what;
  }
}

template <int D>
struct Loads {
  std::vector<Vec<D>> force;
  std::vector<AngularVector<D>> torque;
  double energy;
};

template <int D>
Loads<D> loads(Simulation<D>& sim) {
  const double e = sim.compute_bond_forces(true);
  return {sim.particles().force, sim.particles().torque, e};
}

TEST(Laws, Objectivity2D) {
  for (const std::string& law : kLaws) {
    TestRun<2> run(plate_2d(false), law_override(law));
    ASSERT_EQ(law_name(run.sim.body().bond_types[0].kind), law);
    Particles<2>& p = run.sim.particles();
    prestrain(p, 0.1);
    const std::vector<Vec2> x0 = p.position;
    const std::vector<double> th0 = p.orientation;
    const Loads<2> before = loads(run.sim);
    ASSERT_GT(before.energy, 0.0) << law;
    // About a point away from the origin: rotation plus translation, the 2D "skew" motion.
    const Vec2 centre{{0.37, -0.21}};
    for (const double degrees : {90.0, 179.0}) {
      const double angle = degrees * M_PI / 180.0, c = std::cos(angle), s = std::sin(angle);
      auto rotate2 = [&](const Vec2& v) { return Vec2{{c * v[0] - s * v[1], s * v[0] + c * v[1]}}; };
      for (std::size_t a = 0; a < p.n_owned; ++a) {
        p.position[a] = centre + rotate2(x0[a] - centre);
        p.orientation[a] = th0[a] + angle;
      }
      const Loads<2> after = loads(run.sim);
      expect_rotated(before, after, p.n_owned, law != "lennard_jones", rotate2, [](double t) { return t; },
                     law + ", " + std::to_string(degrees) + " degrees");
    }
  }
}

TEST(Laws, Objectivity3D) {
  for (const std::string& law : kLaws) {
    TestRun<3> run(block_3d(false), law_override(law));
    ASSERT_EQ(law_name(run.sim.body().bond_types[0].kind), law);
    Particles<3>& p = run.sim.particles();
    prestrain(p, 0.01);
    const std::vector<Vec3> x0 = p.position;
    const std::vector<Quat> q0 = p.orientation;
    const Loads<3> before = loads(run.sim);
    ASSERT_GT(before.energy, 0.0) << law;
    const Vec3 centre{{0.04, 0.02, 0.02}};
    for (const double degrees : {90.0, 179.0}) {
      const Quat R = quat_from_axis_angle(Vec3{{1.0, -2.0, 0.7}}, degrees * M_PI / 180.0);
      for (std::size_t a = 0; a < p.n_owned; ++a) {
        p.position[a] = centre + rotate(R, x0[a] - centre);
        p.orientation[a] = R * q0[a];
      }
      const Loads<3> after = loads(run.sim);
      auto rotate3 = [&](const Vec3& v) { return rotate(R, v); };
      expect_rotated(before, after, p.n_owned, law != "lennard_jones", rotate3, rotate3,
                     law + ", " + std::to_string(degrees) + " degrees");
    }
  }
}

template <int D>
double max_speed(const Particles<D>& p) {
  double v = 0.0;
  for (std::size_t a = 0; a < p.n_owned; ++a) v = std::max(v, norm(p.velocity[a]));
  return v;
}

// Runs `steps` of a shaken body at `fraction` of the computed (Lanczos) critical step. Returns the largest
// speed relative to the start; an UnstableError's message goes to *failure.
template <int D>
double shaken_run(const std::string& toml, const std::string& law, double fraction, int steps, std::string* failure) {
  TestRun<D> run(toml, law_override(law));
  const StepBound bound = run.sim.step_bound(true);
  EXPECT_TRUE(std::isfinite(bound.lanczos)) << law;
  EXPECT_LE(bound.gershgorin, bound.lanczos * (1.0 + 1e-9)) << law;  // the cheap bound stays safe
  run.sim.set_dt(fraction * bound.lanczos);
  if (fraction < 1.0) {
    const double unit = std::sqrt(run.sim.particles().mass[0] / run.sim.body().bond_types[0].stiffness(
                                                                      run.sim.body().bonds.rest_length[0]).axial);
    std::printf("%dD %-16s critical step %.4f sqrt(m/k_n) (translations only %.4f, Gershgorin %.4f)\n", D,
                law.c_str(), bound.lanczos / unit, bound.lanczos_translation / unit, bound.gershgorin / unit);
  }
  shake(run.sim.particles(), 1e-3, 1e-1);
  const double v0 = max_speed(run.sim.particles());
  double worst = 1.0;
  try {
    for (int n = 0; n < steps; ++n) {
      run.sim.step(false);
      worst = std::max(worst, max_speed(run.sim.particles()) / v0);
    }
  } catch (const UnstableError& e) {
    *failure = e.what();
    std::printf("%dD %-16s at %.2f of the critical step: stopped at step %lld\n", D, law.c_str(), fraction,
                static_cast<long long>(run.sim.step_index()));
  }
  return worst;
}

template <int D>
void stability_bound_is_sharp(const std::string& toml) {
  for (const std::string& law : kLaws) {
    std::string failure;
    const double growth = shaken_run<D>(toml, law, 0.95, 2000, &failure);
    EXPECT_TRUE(failure.empty()) << law << " at 0.95: " << failure;
    EXPECT_LT(growth, 10.0) << law << " at 0.95";
    failure.clear();
    shaken_run<D>(toml, law, 1.05, 2000, &failure);
    EXPECT_NE(failure.find("unstable at step"), std::string::npos) << law << " at 1.05 was not stopped";
  }
}

// Clamped, so that the free body's zero modes do not enter; no damping, so nothing hides a growing mode.
TEST(Laws, StabilityBound2D) { stability_bound_is_sharp<2>(plate_2d(true)); }

TEST(Laws, StabilityBound3D) { stability_bound_is_sharp<3>(block_3d(true)); }

// A mixed-law body under damping and gravity: every type gets bonds, and the ledger closes to 1e-6.
template <int D>
void mixed_laws_ledger_closes(const std::string& toml, const std::string& gravity,
                              const std::vector<BondLawKind>& expected_kinds) {
  TestRun<D> run(toml, {"gravity=" + gravity});
  const Body<D>& body = run.sim.body();
  ASSERT_EQ(body.bond_types.size(), expected_kinds.size());
  std::vector<std::size_t> bonds_of_type(body.bond_types.size(), 0);
  for (const std::uint16_t t : body.bonds.type) ++bonds_of_type.at(t);
  for (std::size_t t = 0; t < expected_kinds.size(); ++t) {
    EXPECT_EQ(body.bond_types[t].kind, expected_kinds[t]) << "type " << t;
    EXPECT_GT(bonds_of_type[t], 0u) << "no bond of type " << body.bond_types[t].name;
  }
  const StepBound bound = run.sim.step_bound(true);
  run.sim.set_dt(0.5 * bound.lanczos);
  double worst = 0.0;
  for (int n = 0; n < 200; ++n) {
    run.sim.step(true);
    worst = std::max(worst, run.sim.ledger().relative_imbalance());
  }
  const EnergyLedger& l = run.sim.ledger();
  std::printf("%dD mixed laws (%zu types, bonds per type:", D, bonds_of_type.size());
  for (const std::size_t n : bonds_of_type) std::printf(" %zu", n);
  std::printf("): worst relative imbalance %.3e over 200 steps; W_ext %.4e J, W_damp %.4e J, E_el %.4e J\n", worst,
              l.external_work, l.damping_dissipated, l.elastic);
  EXPECT_LT(worst, 1e-6);
  EXPECT_GT(l.external_work, 0.0);       // gravity did work
  EXPECT_GT(l.damping_dissipated, 0.0);  // and damping took some of it
}

TEST(Laws, MixedShearBeamAndLennardJones2D) {
  const std::string types = R"(
[bonding]
law = "shear_beam"
[bonding.types.soft]
region = { type = "box", min = [0.6, -1.0], max = [2.0, 2.0] }
law = "lennard_jones"
)";
  mixed_laws_ledger_closes<2>(plate_2d(true, 2000.0, 0.2, types), "[0.0, -9.81]",
                              {BondLawKind::shear_beam, BondLawKind::lennard_jones});
}

// Three laws in one block: the default shear beam, then the types in alphabetical order of their names.
TEST(Laws, MixedShearBeamEulerBernoulliTimoshenko3D) {
  const std::string types = R"(
[bonding]
law = "shear_beam"
[bonding.types.middle]
region = { type = "box", min = [0.03, -1.0, -1.0], max = [0.055, 1.0, 1.0] }
law = "euler_bernoulli"
[bonding.types.tip]
region = { type = "box", min = [0.055, -1.0, -1.0], max = [1.0, 1.0, 1.0] }
law = "timoshenko"
section = "square"
)";
  mixed_laws_ledger_closes<3>(block_3d(true, 5000.0, types), "[0.0, 0.0, -9.81]",
                              {BondLawKind::shear_beam, BondLawKind::euler_bernoulli, BondLawKind::timoshenko});
}

}  // namespace

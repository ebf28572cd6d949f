// Every bond law (shear beam, Euler-Bernoulli, Timoshenko, Lennard-Jones) in 2D and 3D keeps the contracts the
// shear-beam tests check (docs/architecture.md, Contracts; docs/validation.md): objectivity under large rigid
// rotations, the computed critical step as the stability limit, and, with laws mixed in one body by bonding.types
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

// The rigid rotations of the objectivity tests, by `degrees`: about z in 2D, about (1, -2, 0.7) in 3D.
struct Rotation2D {
  double angle, c, s;
  explicit Rotation2D(double degrees) : angle(degrees * M_PI / 180.0), c(std::cos(angle)), s(std::sin(angle)) {}
  Vec2 vector(const Vec2& v) const { return Vec2{{c * v[0] - s * v[1], s * v[0] + c * v[1]}}; }
  double orientation(double theta) const { return theta + angle; }
  double torque(double t) const { return t; }
};

struct Rotation3D {
  Quat R;
  explicit Rotation3D(double degrees) : R(quat_from_axis_angle(Vec3{{1.0, -2.0, 0.7}}, degrees * M_PI / 180.0)) {}
  Vec3 vector(const Vec3& v) const { return rotate(R, v); }
  Quat orientation(const Quat& q) const { return R * q; }
  Vec3 torque(const Vec3& t) const { return rotate(R, t); }
};

// For every law, the prestrained body turned rigidly by 90 and 179 degrees about `centre` (a point away from
// the origin: rotation plus translation, in 2D the "skew" motion).
template <int D, class Rotation>
void expect_objective_for_every_law(const std::string& toml, double spacing, const Vec<D>& centre) {
  for (const std::string& law : kLaws) {
    TestRun<D> run(toml, law_override(law));
    ASSERT_EQ(law_name(run.sim.body().bond_types[0].kind), law);
    Particles<D>& p = run.sim.particles();
    prestrain(p, spacing, 131);
    const auto x0 = p.position;
    const auto orientation0 = p.orientation;
    const Loads<D> before = loads(run.sim);
    ASSERT_GT(before.energy, 0.0) << law;
    for (const double degrees : {90.0, 179.0}) {
      const Rotation turn(degrees);
      for (std::size_t a = 0; a < p.n_owned; ++a) {
        p.position[a] = centre + turn.vector(x0[a] - centre);
        p.orientation[a] = turn.orientation(orientation0[a]);
      }
      const Loads<D> after = loads(run.sim);
      expect_rotated(
          before, after, p.n_owned, law != "lennard_jones", [&](const Vec<D>& v) { return turn.vector(v); },
          [&](const AngularVector<D>& t) { return turn.torque(t); }, law + ", " + std::to_string(degrees) + " degrees");
    }
  }
}

TEST(Laws, Objectivity2D) { expect_objective_for_every_law<2, Rotation2D>(plate_2d(false), 0.1, Vec2{{0.37, -0.21}}); }

TEST(Laws, Objectivity3D) {
  expect_objective_for_every_law<3, Rotation3D>(block_3d(false), 0.01, Vec3{{0.04, 0.02, 0.02}});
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
    const double unit = std::sqrt(run.sim.particles().mass[0] /
                                  run.sim.body().bond_types[0].stiffness(run.sim.body().bonds.rest_length[0]).axial);
    std::printf("%dD %-16s critical step %.4f sqrt(m/k_n) (translations only %.4f, Gershgorin %.4f)\n", D, law.c_str(),
                bound.lanczos / unit, bound.lanczos_translation / unit, bound.gershgorin / unit);
  }
  const double growth = shaken_growth(run.sim, steps, failure);
  if (!failure->empty()) {
    std::printf("%dD %-16s at %.2f of the critical step: stopped at step %lld\n", D, law.c_str(), fraction,
                static_cast<long long>(run.sim.step_index()));
  }
  return growth;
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

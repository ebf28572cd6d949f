// Single shear-beam bond in 2D and 3D: stretch, shear, bend and twist against hand-derived forces and
// torques (1e-12 relative), and forces/torques against finite differences of the energy (any state).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "physics/shear_beam.hpp"
#include "support/energy_gradient.hpp"

using namespace numfrac;
using namespace numfrac::testing;

namespace {

constexpr double kTight = 1e-12;        // relative, for closed-form values
const ShearBeam kLaw{3.0e6, 2.5, 1.5};  // k_n N/m, k_bend N m/rad, k_twist N m/rad
constexpr double L = 0.01;              // rest length, m

// |a - b| <= tol * scale, scale = the magnitude of the loads in the test.
void expect_close(double a, double b, double scale, double tol = kTight) {
  EXPECT_LE(std::fabs(a - b), tol * scale) << "got " << a << ", expected " << b;
}
void expect_close(const Vec3& a, const Vec3& b, double scale, double tol = kTight) {
  for (int k = 0; k < 3; ++k) expect_close(a[k], b[k], scale, tol);
}
void expect_close(const Vec2& a, const Vec2& b, double scale, double tol = kTight) {
  for (int k = 0; k < 2; ++k) expect_close(a[k], b[k], scale, tol);
}

TEST(ShearBeam2D, Stretch) {
  const Vec2 xi{{0, 0}}, xj{{L, 0}};
  const auto frame = make_bond_frame(xi, xj, 0.0, 0.0);
  const double delta = 1e-5;
  const auto r = kLaw.evaluate(xi, Vec2{{L + delta, 0}}, 0.0, 0.0, frame, L);
  expect_close(r.force_j, Vec2{{-kLaw.k_n * delta, 0}}, kLaw.k_n * delta);
  expect_close(r.torque_i, 0.0, kLaw.k_n * delta * L);
  expect_close(r.torque_j, 0.0, kLaw.k_n * delta * L);
  expect_close(r.energy, 0.5 * kLaw.k_n * delta * delta, 0.5 * kLaw.k_n * delta * delta);
}

TEST(ShearBeam2D, BendOneNode) {
  const Vec2 xi{{0, 0}}, xj{{L, 0}};
  const auto frame = make_bond_frame(xi, xj, 0.0, 0.0);
  const double phi = 0.01;
  const auto r = kLaw.evaluate(xi, xj, phi, 0.0, frame, L);
  // Node i's arm turned by phi: restoring torque on i, and j pulled towards the arm (+y), k_bend phi / L.
  const double scale = kLaw.k_bend * phi;
  expect_close(r.torque_i, -kLaw.k_bend * phi, scale);
  expect_close(r.torque_j, 0.0, scale);
  expect_close(r.force_j, Vec2{{0, kLaw.k_bend * phi / L}}, scale / L);
  expect_close(r.energy, 0.5 * kLaw.k_bend * phi * phi, 0.5 * scale * phi);
}

TEST(ShearBeam2D, Shear) {
  const Vec2 xi{{0, 0}}, xj{{L, 0}};
  const auto frame = make_bond_frame(xi, xj, 0.0, 0.0);
  const double v = 2e-5;
  const auto r = kLaw.evaluate(xi, Vec2{{L, v}}, 0.0, 0.0, frame, L);
  const double length = std::hypot(L, v), psi = std::atan2(v, L);
  const Vec2 e{{L / length, v / length}}, n{{-v / length, L / length}};
  // Both arms lag the rotated axis by psi: torque +k_bend psi on each node, transverse force -2 k_bend psi / r.
  const Vec2 expected = (-kLaw.k_n * (length - L)) * e + (-2.0 * kLaw.k_bend * psi / length) * n;
  const double scale = 2.0 * kLaw.k_bend * psi / L;
  expect_close(r.force_j, expected, scale);
  expect_close(r.torque_i, kLaw.k_bend * psi, scale * L);
  expect_close(r.torque_j, kLaw.k_bend * psi, scale * L);
  // Small-displacement shear stiffness k_s = 2 k_bend / L^2; at v/L = 2e-3 the geometric terms add ~1e-4.
  EXPECT_NEAR(-r.force_j[1] / v, 2.0 * kLaw.k_bend / (L * L), 1e-3 * 2.0 * kLaw.k_bend / (L * L));
}

TEST(ShearBeam3D, Stretch) {
  const Vec3 xi{{0, 0, 0}}, xj{{L, 0, 0}};
  const auto frame = make_bond_frame(xi, xj, Quat{}, Quat{});
  const double delta = -3e-6;
  const auto r = kLaw.evaluate(xi, Vec3{{L + delta, 0, 0}}, Quat{}, Quat{}, frame, L);
  const double scale = kLaw.k_n * std::fabs(delta);
  expect_close(r.force_j, Vec3{{-kLaw.k_n * delta, 0, 0}}, scale);
  expect_close(r.torque_i, Vec3{}, scale * L);
  expect_close(r.torque_j, Vec3{}, scale * L);
  expect_close(r.energy, 0.5 * kLaw.k_n * delta * delta, 0.5 * scale * std::fabs(delta));
}

TEST(ShearBeam3D, BendOneNodeExact) {
  const Vec3 xi{{0, 0, 0}}, xj{{L, 0, 0}};
  const auto frame = make_bond_frame(xi, xj, Quat{}, Quat{});
  for (const double phi : {1e-3, 0.2, 0.7}) {
    const Quat qi = quat_from_axis_angle(Vec3{{0, 0, 1}}, phi);
    const auto r = kLaw.evaluate(xi, xj, qi, Quat{}, frame, L);
    // Harmonic in the angle, exactly: torque -k_bend phi z on i, force k_bend phi / L along +y on j.
    const double scale = kLaw.k_bend * phi;
    expect_close(r.torque_i, Vec3{{0, 0, -kLaw.k_bend * phi}}, scale);
    expect_close(r.torque_j, Vec3{}, scale);
    expect_close(r.force_j, Vec3{{0, kLaw.k_bend * phi / L, 0}}, scale / L);
    expect_close(r.energy, 0.5 * kLaw.k_bend * phi * phi, 0.5 * scale * phi);
    expect_close(r.twist, 0.0, 1.0);
  }
}

TEST(ShearBeam3D, TwistExact) {
  const Vec3 xi{{0, 0, 0}}, xj{{L, 0, 0}};
  const auto frame = make_bond_frame(xi, xj, Quat{}, Quat{});
  for (const double phi : {1e-3, 0.3, -1.2}) {
    const Quat qj = quat_from_axis_angle(Vec3{{1, 0, 0}}, phi);
    const auto r = kLaw.evaluate(xi, xj, Quat{}, qj, frame, L);
    const double scale = kLaw.k_twist * std::fabs(phi);
    expect_close(r.twist, phi, std::fabs(phi));
    expect_close(r.torque_j, Vec3{{-kLaw.k_twist * phi, 0, 0}}, scale);
    expect_close(r.torque_i, Vec3{{kLaw.k_twist * phi, 0, 0}}, scale);
    expect_close(r.force_j, Vec3{}, scale / L);
    expect_close(r.energy, 0.5 * kLaw.k_twist * phi * phi, 0.5 * scale * std::fabs(phi));
  }
}

TEST(ShearBeam3D, Shear) {
  const Vec3 xi{{0, 0, 0}}, xj{{0, L, 0}};
  const auto frame = make_bond_frame(xi, xj, Quat{}, Quat{});
  const double w = 4e-5;  // j moved along z
  const auto r = kLaw.evaluate(xi, Vec3{{0, L, w}}, Quat{}, Quat{}, frame, L);
  const double length = std::hypot(L, w), psi = std::atan2(w, L);
  const Vec3 e{{0, L / length, w / length}}, n{{0, -w / length, L / length}};
  const Vec3 expected = (-kLaw.k_n * (length - L)) * e + (-2.0 * kLaw.k_bend * psi / length) * n;
  const double scale = 2.0 * kLaw.k_bend * psi / L;
  expect_close(r.force_j, expected, scale);
  // Rotating the axis about -x (y towards z is +x rotation): both arms lag, torques +k_bend psi about +x.
  expect_close(r.torque_i, Vec3{{kLaw.k_bend * psi, 0, 0}}, scale * L);
  expect_close(r.torque_j, Vec3{{kLaw.k_bend * psi, 0, 0}}, scale * L);
}

// Forces and torques are the negative gradient of the energy at arbitrary (non-small) deformations.
TEST(ShearBeam3D, ForcesAreEnergyGradient) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Vec3 axis{{0.3, -0.5, 0.8}};
  const Vec3 xi0{{0.1, 0.2, -0.3}};
  const Vec3 xj0 = xi0 + (L / norm(axis)) * axis;
  const auto frame = make_bond_frame(xi0, xj0, Quat{}, Quat{});
  for (int trial = 0; trial < 20; ++trial) {
    const Vec3 xi = xi0 + 1e-3 * L * Vec3{{u(rng), u(rng), u(rng)}};
    const Vec3 xj = xj0 + 0.2 * L * Vec3{{u(rng), u(rng), u(rng)}};
    const Quat qi = quat_from_rotation_vector(0.4 * Vec3{{u(rng), u(rng), u(rng)}});
    const Quat qj = quat_from_rotation_vector(0.4 * Vec3{{u(rng), u(rng), u(rng)}});
    const auto r = kLaw.evaluate(xi, xj, qi, qj, frame, L);
    const EnergyGradient3D g = energy_gradient_3d(kLaw, xi, xj, qi, qj, frame, L, 1e-7 * L, 1e-7);
    const double force_scale = norm(r.force_j) + 1e-30, torque_scale = norm(r.torque_i) + norm(r.torque_j) + 1e-30;
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(r.force_j[c], g.force_j[c], 1e-6 * force_scale) << "trial " << trial << " force_j " << c;
      EXPECT_NEAR(r.torque_i[c], g.torque_i[c], 1e-6 * torque_scale) << "trial " << trial << " torque_i " << c;
      EXPECT_NEAR(r.torque_j[c], g.torque_j[c], 1e-6 * torque_scale) << "trial " << trial << " torque_j " << c;
    }
    // Newton's third law for moments: total torque about the origin vanishes.
    const Vec3 moment = cross(xj, r.force_j) + cross(xi, -r.force_j) + r.torque_i + r.torque_j;
    EXPECT_LT(norm(moment), 1e-10 * (force_scale * L + torque_scale));
  }
}

TEST(ShearBeam2D, ForcesAreEnergyGradient) {
  at_random_2d_states(kLaw, L, 11, [](const auto& r, const EnergyGradient2D& g) {
    for (int c = 0; c < 2; ++c) EXPECT_NEAR(r.force_j[c], g.force_j[c], 1e-6 * norm(r.force_j));
    EXPECT_NEAR(r.torque_i, g.torque_i, 1e-6 * (std::fabs(r.torque_i) + 1e-12));
    EXPECT_NEAR(r.torque_j, g.torque_j, 1e-6 * (std::fabs(r.torque_j) + 1e-12));
  });
}

}  // namespace

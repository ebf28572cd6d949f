// The loads a bond law's energy implies: its negative gradient by central differences, to set against the
// forces and torques the law returns.
#pragma once

#include <cstdint>
#include <random>

#include "physics/beam.hpp"

namespace numfrac::testing {

struct EnergyGradient2D {
  Vec2 force_j;     // -dE/dx_j, N
  double torque_i;  // -dE/dtheta_i, N m
  double torque_j;  // -dE/dtheta_j, N m
};

// At the state (xi, xj, ti, tj) of a 2D bond of rest length L: steps h (m) for x_j, hr (rad) for the rotations.
template <class Law, class Frame>
EnergyGradient2D energy_gradient_2d(const Law& law, const Vec2& xi, const Vec2& xj, double ti, double tj,
                                    const Frame& frame, double L, double h, double hr) {
  auto energy = [&](const Vec2& x, double a, double b) { return law.evaluate(xi, x, a, b, frame, L).energy; };
  EnergyGradient2D g{};
  for (int c = 0; c < 2; ++c) {
    Vec2 dx{};
    dx[c] = h;
    g.force_j[c] = -(energy(xj + dx, ti, tj) - energy(xj - dx, ti, tj)) / (2 * h);
  }
  g.torque_i = -(energy(xj, ti + hr, tj) - energy(xj, ti - hr, tj)) / (2 * hr);
  g.torque_j = -(energy(xj, ti, tj + hr) - energy(xj, ti, tj - hr)) / (2 * hr);
  return g;
}

// Calls check(law's result, energy gradient) at 20 states of a 2D bond of rest length L from the origin to
// (0.6 L, 0.8 L): x_j moved by up to 0.2 L in each component and both nodes turned by up to 0.5 rad, drawn
// from `seed`.
template <class Law, class Check>
void at_random_2d_states(const Law& law, double L, std::uint64_t seed, Check&& check) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Vec2 xi{{0.0, 0.0}}, xj0{{0.6 * L, 0.8 * L}};
  const auto frame = make_bond_frame(xi, xj0, 0.0, 0.0);
  for (int trial = 0; trial < 20; ++trial) {
    const Vec2 xj = xj0 + 0.2 * L * Vec2{{u(rng), u(rng)}};
    const double ti = 0.5 * u(rng), tj = 0.5 * u(rng);
    check(law.evaluate(xi, xj, ti, tj, frame, L), energy_gradient_2d(law, xi, xj, ti, tj, frame, L, 1e-7 * L, 1e-7));
  }
}

struct EnergyGradient3D {
  Vec3 force_j;   // -dE/dx_j, N
  Vec3 torque_i;  // -dE/dphi_i for a small rotation phi_i applied to node i (world frame), N m
  Vec3 torque_j;  // the same for node j
};

// At the state (xi, xj, qi, qj) of a 3D bond of rest length L: steps h (m) for x_j, hr (rad) for the rotations.
template <class Law, class Frame>
EnergyGradient3D energy_gradient_3d(const Law& law, const Vec3& xi, const Vec3& xj, const Quat& qi, const Quat& qj,
                                    const Frame& frame, double L, double h, double hr) {
  auto energy = [&](const Vec3& x, const Quat& a, const Quat& b) { return law.evaluate(xi, x, a, b, frame, L).energy; };
  EnergyGradient3D g{};
  for (int c = 0; c < 3; ++c) {
    Vec3 dx{};
    dx[c] = h;
    g.force_j[c] = -(energy(xj + dx, qi, qj) - energy(xj - dx, qi, qj)) / (2 * h);
    Vec3 dphi{};
    dphi[c] = hr;
    const Quat up = quat_from_rotation_vector(dphi), down = quat_from_rotation_vector(-dphi);
    g.torque_i[c] = -(energy(xj, up * qi, qj) - energy(xj, down * qi, qj)) / (2 * hr);
    g.torque_j[c] = -(energy(xj, qi, up * qj) - energy(xj, qi, down * qj)) / (2 * hr);
  }
  return g;
}

}  // namespace numfrac::testing

// Co-rotational beam bond law: one law struct for the shear beam, the Euler-Bernoulli beam and the
// Timoshenko beam, which differ only in their parameters (physics/calibration.hpp sets them).
//
// Deformation is measured in the bond's current frame from the current positions and orientations (the idea
// of the NUMFRAC paper's Eq. 3, evaluated in closed form, so rigid motions create no force and nothing drifts):
//   u       = r - L0                       axial stretch
//   psi_i   = rotation of node i's arm relative to the chord (2D: a signed angle; 3D: a vector normal to e,
//             |psi| = the angle between the arm and the chord), psi_j likewise for node j
//   phi     = relative twist about the chord (3D)
// and the energy is
//   U = 1/2 k_n u^2 + 1/2 k_bend (|psi_i|^2 + |psi_j|^2) + k_bend_cross psi_i . psi_j + 1/2 k_twist phi^2.
// In the small-displacement limit this is exactly the beam stiffness matrix: Euler-Bernoulli (NUMFRAC Eq. 2)
// has k_bend = 4EI/L, k_bend_cross = 2EI/L; Timoshenko k_bend = (4 + Phi) EI / (L (1 + Phi)),
// k_bend_cross = (2 - Phi) EI / (L (1 + Phi)); the shear beam has k_bend_cross = 0. The transverse
// (shear) stiffness follows: k_s = 2 (k_bend + k_bend_cross) / L^2, i.e. 12 EI / L^3 for Euler-Bernoulli.
// Forces and torques are the exact negative gradients of U (torque = -dU/d(rotation vector)).
// Each law is one definition, beam_law_3d (physics/beam_law.hpp) and beam_law_2d (physics/beam_law_2d.hpp),
// which the reference (evaluate below) and the vector kernels (kernels/beam_lanes.cpp, beam_lanes_2d.cpp)
// instantiate.
#pragma once

#include <algorithm>
#include <cmath>

#include "model/bonds.hpp"
#include "model/vec.hpp"
#include "physics/beam_law.hpp"
#include "physics/beam_law_2d.hpp"

namespace numfrac {

template <int D>
struct BondResult {
  Vec<D> force_j{};             // force on end j, N; end i receives -force_j
  AngularVector<D> torque_i{};  // N m
  AngularVector<D> torque_j{};
  double energy = 0.0;  // J
  // Deformation measures (for fracture criteria and diagnostics).
  double stretch = 0.0;               // r - L0, m
  double bend_i = 0.0, bend_j = 0.0;  // |psi_i|, |psi_j|, rad
  double twist = 0.0;                 // rad (3D)
};

// What the gather and the fracture test read of a bond's result (kernels/bond_forces.hpp stores it per bond).
template <int D>
struct BondLoad {
  Vec<D> force_j{};             // N, on end j; end i receives -force_j
  AngularVector<D> torque_i{};  // N m
  AngularVector<D> torque_j{};
};

// Linearised stiffness of one bond about its rest state, for the time-step bound.
struct BondStiffness {
  double axial = 0.0;           // N/m
  double shear = 0.0;           // N/m, transverse
  double coupling = 0.0;        // N, translation-rotation coupling
  double rotation = 0.0;        // N m/rad, a node's own rotation (largest of bending and twist)
  double rotation_cross = 0.0;  // N m/rad, node-to-node rotation coupling (largest magnitude)
};

struct Beam {
  double k_n = 0.0;           // stretch stiffness, N/m
  double k_bend = 0.0;        // a node's rotation off the chord, N m/rad
  double k_twist = 0.0;       // relative twist (3D), N m/rad
  double k_bend_cross = 0.0;  // coupling of the two nodes' rotations, N m/rad

  BondStiffness stiffness(double rest_length) const {
    BondStiffness s;
    const double L = rest_length;
    s.axial = k_n;
    s.shear = 2.0 * (k_bend + k_bend_cross) / (L * L);
    s.coupling = std::fabs(k_bend + k_bend_cross) / L;
    s.rotation = std::max(k_bend, k_twist);
    s.rotation_cross = std::max(std::fabs(k_bend_cross), k_twist);
    return s;
  }

  BondResult<2> evaluate(const Vec2& xi, const Vec2& xj, double theta_i, double theta_j, const BondFrame<2>& frame,
                         double rest_length) const {
    const Vec2 d = xj - xi;
    const BeamBond2<double> bond{d[0],        d[1], theta_i, theta_j,     frame.arm_angle_i, frame.arm_angle_j,
                                 rest_length, k_n,  k_bend,  k_bend_cross};
    const BeamState2<double> s = beam_law_2d(bond);
    BondResult<2> out;
    out.force_j = Vec2{{s.force_x, s.force_y}};
    out.torque_i = s.torque_i;
    out.torque_j = s.torque_j;
    out.energy = s.energy;
    out.stretch = s.stretch;
    out.bend_i = std::fabs(s.psi_i);
    out.bend_j = std::fabs(s.psi_j);
    return out;
  }

  BondResult<3> evaluate(const Vec3& xi, const Vec3& xj, const Quat& qi, const Quat& qj, const BondFrame<3>& frame,
                         double rest_length) const {
    const Vec3 d = xj - xi;
    auto of = [](const Vec3& v) { return Vec3Of<double>{v[0], v[1], v[2]}; };
    const BeamBond3<double> bond{of(d),
                                 {qi.w, qi.x, qi.y, qi.z},
                                 {qj.w, qj.x, qj.y, qj.z},
                                 of(frame.arm_i),
                                 of(frame.arm_j),
                                 of(frame.perp_i),
                                 of(frame.perp_j),
                                 rest_length,
                                 k_n,
                                 k_bend,
                                 k_twist,
                                 k_bend_cross};
    BeamState3<double> s = beam_law_3d<ReferenceAngles>(bond);
    BondResult<3> out;
    out.force_j = Vec3{{s.force_j.x, s.force_j.y, s.force_j.z}};
    out.torque_i = Vec3{{s.torque_i.x, s.torque_i.y, s.torque_i.z}};
    out.torque_j = Vec3{{s.torque_j.x, s.torque_j.y, s.torque_j.z}};
    out.energy = s.energy;
    out.stretch = s.stretch;
    out.bend_i = s.bend_i;
    out.bend_j = s.bend_j;
    out.twist = s.twist;
    return out;
  }
};

// Reference frame of a new bond between particles at xi, xj with current orientations (set-up time).
inline BondFrame<2> make_bond_frame(const Vec2& xi, const Vec2& xj, double theta_i, double theta_j) {
  const Vec2 d = xj - xi;
  // The law's own chord angle, so that a bond at rest has psi = 0 to round-off.
  const double alpha = chord_angle(d[1], d[0]);
  return {alpha - theta_i, alpha - theta_j};
}

inline BondFrame<3> make_bond_frame(const Vec3& xi, const Vec3& xj, const Quat& qi, const Quat& qj) {
  const Vec3 d = xj - xi;
  const Vec3 e = (1.0 / norm(d)) * d;
  // Any unit vector normal to e: cross with the coordinate axis least aligned with e.
  int least = 0;
  for (int k = 1; k < 3; ++k)
    if (std::fabs(e[k]) < std::fabs(e[least])) least = k;
  Vec3 helper{};
  helper[least] = 1.0;
  Vec3 perp = cross(e, helper);
  perp *= 1.0 / norm(perp);
  BondFrame<3> f;
  f.arm_i = rotate_inverse(qi, e);
  f.arm_j = rotate_inverse(qj, -e);
  f.perp_i = rotate_inverse(qi, perp);
  f.perp_j = rotate_inverse(qj, perp);
  return f;
}

}  // namespace numfrac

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
#pragma once

#include <cmath>

#include "model/bonds.hpp"
#include "model/vec.hpp"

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
  double axial = 0.0;      // N/m
  double shear = 0.0;      // N/m, transverse
  double coupling = 0.0;   // N, translation-rotation coupling
  double rotation = 0.0;   // N m/rad, a node's own rotation (largest of bending and twist)
  double rotation_cross = 0.0;  // N m/rad, node-to-node rotation coupling (largest magnitude)
};

// atan2(y, x), with a short odd series when x > 0 and |y| < 0.05 x (the elastic range of bond angles):
// truncation error <= t^13/13, below round-off, and several times cheaper than libm's atan2.
inline double bond_angle(double y, double x) {
  if (x > 0.0 && std::fabs(y) < 0.05 * x) {
    const double t = y / x, t2 = t * t;
    return t * (1.0 - t2 * (1.0 / 3.0 - t2 * (1.0 / 5.0 - t2 * (1.0 / 7.0 - t2 * (1.0 / 9.0 - t2 * (1.0 / 11.0))))));
  }
  return std::atan2(y, x);
}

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

  BondResult<2> evaluate(const Vec2& xi, const Vec2& xj, double theta_i, double theta_j,
                         const BondFrame<2>& frame, double rest_length) const {
    BondResult<2> out;
    const Vec2 d = xj - xi;
    const double r = norm(d);
    const Vec2 e = (1.0 / r) * d;
    const Vec2 n{{-e[1], e[0]}};
    const double alpha = std::atan2(d[1], d[0]);
    const double psi_i = std::remainder(theta_i + frame.arm_angle_i - alpha, 2.0 * M_PI);
    const double psi_j = std::remainder(theta_j + frame.arm_angle_j - alpha, 2.0 * M_PI);
    const double stretch = r - rest_length;
    // Moments dU/dpsi at each node; the chord angle alpha enters both psi with sign -1.
    const double moment_i = k_bend * psi_i + k_bend_cross * psi_j;
    const double moment_j = k_bend * psi_j + k_bend_cross * psi_i;
    out.force_j = (-k_n * stretch) * e + ((moment_i + moment_j) / r) * n;
    out.torque_i = -moment_i;
    out.torque_j = -moment_j;
    out.energy = 0.5 * k_n * stretch * stretch + 0.5 * k_bend * (psi_i * psi_i + psi_j * psi_j) +
                 k_bend_cross * psi_i * psi_j;
    out.stretch = stretch;
    out.bend_i = std::fabs(psi_i);
    out.bend_j = std::fabs(psi_j);
    return out;
  }

  BondResult<3> evaluate(const Vec3& xi, const Vec3& xj, const Quat& qi, const Quat& qj,
                         const BondFrame<3>& frame, double rest_length) const {
    BondResult<3> out;
    const Vec3 d = xj - xi;
    const double r = norm(d);
    const double inv_r = 1.0 / r;
    const Vec3 e = inv_r * d;
    const double stretch = r - rest_length;
    Vec3 force_j = (-k_n * stretch) * e;

    // Bending. Node i's arm A_i should lie along +e, node j's along -e. With w = (chord) x (arm), |w| = sin(angle),
    // psi = f(|w|) w where f = angle / sin(angle).
    const Vec3 arm_i = rotate(qi, frame.arm_i);
    const Vec3 arm_j = rotate(qj, frame.arm_j);
    const Vec3 w_i = cross(e, arm_i);
    const Vec3 w_j = cross(arm_j, e);  // = (-e) x A_j
    const RelativeRotation rot_i(norm(w_i), dot(e, arm_i));
    const RelativeRotation rot_j(norm(w_j), -dot(e, arm_j));
    const Vec3 psi_i = rot_i.f * w_i;
    const Vec3 psi_j = rot_j.f * w_j;
    // g = dU/dpsi, then G = dU/dw through psi(w): G = f g + h (g.w) w, h = f'(s)/s.
    const Vec3 g_i = k_bend * psi_i + k_bend_cross * psi_j;
    const Vec3 g_j = k_bend * psi_j + k_bend_cross * psi_i;
    const Vec3 G_i = rot_i.f * g_i + (rot_i.h * dot(g_i, w_i)) * w_i;
    const Vec3 G_j = rot_j.f * g_j + (rot_j.h * dot(g_j, w_j)) * w_j;
    // dw_i = de x A_i + e x (dphi_i x A_i);  dw_j = -de x A_j - e x (dphi_j x A_j).
    const Vec3 dU_de = cross(arm_i, G_i) - cross(arm_j, G_j);
    out.torque_i = -1.0 * cross(arm_i, cross(G_i, e));
    out.torque_j = cross(arm_j, cross(G_j, e));

    // Twist: signed angle phi between the perpendicular markers projected on the plane normal to e.
    const Vec3 perp_i = rotate(qi, frame.perp_i);
    const Vec3 perp_j = rotate(qj, frame.perp_j);
    const double ei = dot(e, perp_i), ej = dot(e, perp_j);
    const Vec3 pij = cross(perp_i, perp_j);
    const double y = dot(e, pij);
    const double x = dot(perp_i, perp_j) - ei * ej;
    const double twist = bond_angle(y, x);
    const double scale = k_twist * twist / (x * x + y * y);
    // dphi = (x dy - y dx) / (x^2 + y^2)
    const Vec3 grad_e = x * pij + y * (ej * perp_i + ei * perp_j);
    const Vec3 grad_pi = x * cross(perp_j, e) - y * (perp_j - ej * e);
    const Vec3 grad_pj = x * cross(e, perp_i) - y * (perp_i - ei * e);
    out.torque_i -= scale * cross(perp_i, grad_pi);
    out.torque_j -= scale * cross(perp_j, grad_pj);

    const Vec3 de_total = dU_de + scale * grad_e;
    force_j -= inv_r * (de_total - dot(de_total, e) * e);
    out.force_j = force_j;
    const double bend_i = rot_i.angle, bend_j = rot_j.angle;
    out.energy = 0.5 * k_n * stretch * stretch + 0.5 * k_bend * (bend_i * bend_i + bend_j * bend_j) +
                 k_bend_cross * dot(psi_i, psi_j) + 0.5 * k_twist * twist * twist;
    out.stretch = stretch;
    out.bend_i = bend_i;
    out.bend_j = bend_j;
    out.twist = twist;
    return out;
  }

 private:
  // angle = atan2(s, c) between an arm and the chord, f = angle / s and h = f'(s) / s = (1/c - f) / s^2,
  // with their series for small s (errors below round-off for s < 1e-4).
  struct RelativeRotation {
    double angle, f, h;
    RelativeRotation(double s, double c) : angle(bond_angle(s, c)) {
      if (s < 1e-4 && c > 0.0) {
        f = 1.0 + s * s / 6.0;
        h = 1.0 / 3.0 + 0.3 * s * s;
      } else {
        f = angle / s;
        h = (1.0 / c - f) / (s * s);
      }
    }
  };
};

// Reference frame of a new bond between particles at xi, xj with current orientations (set-up time).
inline BondFrame<2> make_bond_frame(const Vec2& xi, const Vec2& xj, double theta_i, double theta_j) {
  const Vec2 d = xj - xi;
  const double alpha = std::atan2(d[1], d[0]);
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

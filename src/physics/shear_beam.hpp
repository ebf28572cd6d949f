// Shear-beam bond law (NUMFRAC paper, section 1): a harmonic potential in bond stretch plus a harmonic
// potential in each node's rotation away from the bond axis and, in 3D, in the relative twist of the two
// nodes about the bond axis. Everything is measured from the current positions and orientations in the
// bond's current frame, so rigid motions create no force and nothing accumulates incrementally.
//
//   U = 1/2 k_n (r - L0)^2 + 1/2 k_bend (theta_i^2 + theta_j^2) + 1/2 k_twist phi^2        (3D)
//
// theta_i: angle between node i's arm (its body-frame bond direction) and the current bond axis;
// phi: signed angle between the two nodes' perpendicular markers about the bond axis.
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
  double stretch = 0.0;       // r - L0, m
  double bend_i = 0.0, bend_j = 0.0;  // rad
  double twist = 0.0;         // rad (3D)
};

struct ShearBeam {
  double k_n = 0.0;      // stretch stiffness, N/m
  double k_bend = 0.0;   // bending (node rotation off axis) stiffness, N m / rad
  double k_twist = 0.0;  // twist stiffness (3D), N m / rad

  // atan2(y, x), with a short odd series when x > 0 and |y| < 0.05 x (the elastic range of bond angles):
  // truncation error <= t^13/13, below round-off, and several times cheaper than libm's atan2.
  static double angle(double y, double x) {
    if (x > 0.0 && std::fabs(y) < 0.05 * x) {
      const double t = y / x, t2 = t * t;
      return t * (1.0 - t2 * (1.0 / 3.0 - t2 * (1.0 / 5.0 - t2 * (1.0 / 7.0 - t2 * (1.0 / 9.0 - t2 * (1.0 / 11.0))))));
    }
    return std::atan2(y, x);
  }

  // theta / sin(theta) for theta = atan2(s, c), s >= 0; the ratio stays finite as s -> 0.
  static double theta_over_sin(double theta, double s) {
    if (s < 1e-6 && theta < 1.0) return 1.0 + theta * theta / 6.0;
    return theta / s;
  }

  BondResult<2> evaluate(const Vec2& xi, const Vec2& xj, double theta_i, double theta_j,
                         const BondFrame<2>& frame, double rest_length) const {
    BondResult<2> out;
    const Vec2 d = xj - xi;
    const double r = norm(d);
    const Vec2 e = (1.0 / r) * d;
    const Vec2 n{{-e[1], e[0]}};
    const double alpha = std::atan2(d[1], d[0]);
    const double bend_i = std::remainder(theta_i + frame.arm_angle_i - alpha, 2.0 * M_PI);
    const double bend_j = std::remainder(theta_j + frame.arm_angle_j - alpha, 2.0 * M_PI);
    const double stretch = r - rest_length;
    out.force_j = (-k_n * stretch) * e + (k_bend * (bend_i + bend_j) / r) * n;
    out.torque_i = -k_bend * bend_i;
    out.torque_j = -k_bend * bend_j;
    out.energy = 0.5 * k_n * stretch * stretch + 0.5 * k_bend * (bend_i * bend_i + bend_j * bend_j);
    out.stretch = stretch;
    out.bend_i = bend_i;
    out.bend_j = bend_j;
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

    // Bending at end i: arm A_i should point along +e; at end j: A_j along -e.
    const Vec3 arm_i = rotate(qi, frame.arm_i);
    const Vec3 arm_j = rotate(qj, frame.arm_j);
    const double c_i = dot(arm_i, e);
    const Vec3 axis_i = cross(arm_i, e);
    const double s_i = norm(axis_i);
    const double bend_i = angle(s_i, c_i);
    const double f_i = theta_over_sin(bend_i, s_i);
    const double c_j = -dot(arm_j, e);
    const Vec3 axis_j = cross(arm_j, -e);
    const double s_j = norm(axis_j);
    const double bend_j = angle(s_j, c_j);
    const double f_j = theta_over_sin(bend_j, s_j);
    out.torque_i = (k_bend * f_i) * axis_i;
    out.torque_j = (k_bend * f_j) * axis_j;
    // End i pulls j towards its arm; end j pulls i towards its arm (so pushes j the other way).
    force_j += (k_bend * f_i * inv_r) * (arm_i - c_i * e);
    force_j -= (k_bend * f_j * inv_r) * (arm_j + c_j * e);

    // Twist: signed angle phi between the perpendicular markers projected on the plane normal to e.
    const Vec3 perp_i = rotate(qi, frame.perp_i);
    const Vec3 perp_j = rotate(qj, frame.perp_j);
    const double ei = dot(e, perp_i), ej = dot(e, perp_j);
    const Vec3 pij = cross(perp_i, perp_j);
    const double y = dot(e, pij);
    const double x = dot(perp_i, perp_j) - ei * ej;
    const double twist = angle(y, x);
    const double inv_den = 1.0 / (x * x + y * y);
    const double scale = k_twist * twist * inv_den;
    // dphi = (x dy - y dx) / (x^2 + y^2)
    const Vec3 grad_e = x * pij + y * (ej * perp_i + ei * perp_j);
    const Vec3 grad_pi = x * cross(perp_j, e) - y * (perp_j - ej * e);
    const Vec3 grad_pj = x * cross(e, perp_i) - y * (perp_i - ei * e);
    const Vec3 grad_e_perp = grad_e - dot(grad_e, e) * e;
    force_j -= (scale * inv_r) * grad_e_perp;
    out.torque_i -= scale * cross(perp_i, grad_pi);
    out.torque_j -= scale * cross(perp_j, grad_pj);

    out.force_j = force_j;
    out.energy = 0.5 * k_n * stretch * stretch + 0.5 * k_bend * (bend_i * bend_i + bend_j * bend_j) +
                 0.5 * k_twist * twist * twist;
    out.stretch = stretch;
    out.bend_i = bend_i;
    out.bend_j = bend_j;
    out.twist = twist;
    return out;
  }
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

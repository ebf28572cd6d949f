// The 3D co-rotational beam law (physics/beam.hpp describes it), written once: beam_law_3d is generic over its
// arithmetic type T and over the way it takes its three angles (two bends and the twist), and both kernels
// instantiate it:
//   - Beam::evaluate, the reference: T = double, ReferenceAngles (every angle, with branches and atan2);
//   - the vector kernel (kernels/beam_lanes.cpp): T = double as one lane of its `omp simd` loop over kLanes
//     bonds, SeriesAngles (branch-free selects; an angle outside the small-angle series is flagged, and the
//     caller evaluates that bond with the reference instead).
// The two angle forms are the only arithmetic the kernels do not share; they agree to round-off inside the
// series (tests/kernels/test_bond_kernels.cpp). Every other operation, and its order, is the same source.
//
// The order of the operations is part of the results' bits: the vector kernel's clones contract a product
// into the sum that uses it (FMA), and which product of a sum is contracted follows the order of the
// statements. So the law is written in components, one named value per statement, with the built-in
// operators only (a vector type with overloaded operators would evaluate the operands of a sum in an
// unspecified order; GCC's vector extensions have no element-wise square root).
// The small aggregates (Vec3Of, ArmBend, ...) that receive a call's result are not const: GCC's scalar
// replacement of aggregates gives up on a const one stored to by a call, and the vectoriser cannot then use
// the lanes.
#pragma once

#include <cmath>

namespace numfrac {

template <class T>
struct Vec3Of {
  T x, y, z;
};
template <class T>
struct QuatOf {
  T w, x, y, z;
};

template <class T>
[[gnu::always_inline]] inline T dot(const Vec3Of<T>& a, const Vec3Of<T>& b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
template <class T>
[[gnu::always_inline]] inline Vec3Of<T> cross(const Vec3Of<T>& a, const Vec3Of<T>& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
template <class T>
[[gnu::always_inline]] inline Vec3Of<T> scaled(T s, const Vec3Of<T>& v) {
  return {s * v.x, s * v.y, s * v.z};
}
// a u + b v
template <class T>
[[gnu::always_inline]] inline Vec3Of<T> combined(T a, const Vec3Of<T>& u, T b, const Vec3Of<T>& v) {
  return {a * u.x + b * v.x, a * u.y + b * v.y, a * u.z + b * v.z};
}
// Body-frame vector into space: v' = v + w t + u x t, t = 2 u x v (model/vec.hpp rotate).
template <class T>
[[gnu::always_inline]] inline Vec3Of<T> rotated(const QuatOf<T>& q, const Vec3Of<T>& v) {
  const T tx = T(2) * (q.y * v.z - q.z * v.y), ty = T(2) * (q.z * v.x - q.x * v.z), tz = T(2) * (q.x * v.y - q.y * v.x);
  return {v.x + q.w * tx + (q.y * tz - q.z * ty), v.y + q.w * ty + (q.z * tx - q.x * tz),
          v.z + q.w * tz + (q.x * ty - q.y * tx)};
}
// std::max's choice, as a select.
template <class T>
[[gnu::always_inline]] inline T max_of(T a, T b) {
  return a < b ? b : a;
}

// atan(t) / t as a series in t^2, for |t| < 0.05: truncation error <= t^12/13, below round-off.
template <class T>
[[gnu::always_inline]] inline T atan_ratio(T t2) {
  return T(1) -
         t2 * (T(1.0 / 3.0) - t2 * (T(1.0 / 5.0) - t2 * (T(1.0 / 7.0) - t2 * (T(1.0 / 9.0) - t2 * T(1.0 / 11.0)))));
}

// atan2(y, x), with the series when x > 0 and |y| < 0.05 x (the elastic range of bond angles): several times
// cheaper than libm's atan2.
inline double bond_angle(double y, double x) {
  if (x > 0.0 && std::fabs(y) < 0.05 * x) {
    const double t = y / x, t2 = t * t;
    return t * atan_ratio(t2);
  }
  return std::atan2(y, x);
}

// A node's bend: angle = atan2(s, c) between its arm and the chord (s = |w| = sin, c = cos), f = angle / s
// and h = f'(s) / s = (1/c - f) / s^2, the factors of psi = f w and of its gradient.
template <class T>
struct ArmBend {
  T angle, f, h;
  bool in_series;  // SeriesAngles: inside the series' range (outside, the values are not valid)
};
template <class T>
struct TwistAngle {
  T angle;
  bool in_series;
};

// Every angle, with branches: f and h take their series for s < 1e-4 (errors below round-off).
struct ReferenceAngles {
  static ArmBend<double> bend(double s, double c) {
    ArmBend<double> r;
    r.angle = bond_angle(s, c);
    r.in_series = true;
    if (s < 1e-4 && c > 0.0) {
      r.f = 1.0 + s * s / 6.0;
      r.h = 1.0 / 3.0 + 0.3 * s * s;
    } else {
      r.f = r.angle / s;
      r.h = (1.0 / c - r.f) / (s * s);
    }
    return r;
  }
  static TwistAngle<double> twist(double y, double x) { return {bond_angle(y, x), true}; }
};

// The small-angle series only, branch-free (both arms computed, then selected: a division inside a
// conditional arm would stay a branch, which does not vectorise; bitwise & for the same reason). In the
// series angle = t atan_ratio(t^2) with t = s/c, so f = angle/s = atan_ratio/c needs no division by s.
// s^2 (1/6) instead of the reference's s^2 / 6: at most an ulp of s^2/6 < 2e-9, which the sum with 1 rounds
// away. (The series divided through for h, (1 - atan_ratio) / t^2 / c^3, has fewer divisions but a longer
// chain of dependent operations, and measured 15 % slower: docs/performance.md.)
struct SeriesAngles {
  template <class T>
  [[gnu::always_inline]] static ArmBend<T> bend(T s, T c) {
    const bool series = (c > T(0.0)) & (s < T(0.05) * c);
    const T inv_c = T(1.0) / (series ? c : T(1.0));
    const T t = s * inv_c;
    const T ratio = atan_ratio(t * t);
    const T angle = t * ratio;
    const bool tiny = s < T(1e-4);
    const T s_safe = tiny ? T(1.0) : s;
    const T f_big = ratio * inv_c;
    const T f_tiny = T(1.0) + s * s * T(1.0 / 6.0);
    const T h_tiny = T(1.0) / T(3.0) + T(0.3) * s * s;
    const T h_big = (inv_c - f_big) / (s_safe * s_safe);
    return {angle, tiny ? f_tiny : f_big, tiny ? h_tiny : h_big, series};
  }
  template <class T>
  [[gnu::always_inline]] static TwistAngle<T> twist(T y, T x) {
    const bool series = (x > T(0.0)) & (std::fabs(y) < T(0.05) * x);
    const T t = y / (series ? x : T(1.0));
    return {t * atan_ratio(t * t), series};
  }
};

// One bond's inputs: the relative position, both orientations, the body-frame markers (BondFrame<3>) and the
// law's parameters (Beam).
template <class T>
struct BeamBond3 {
  Vec3Of<T> d;  // m, x_j - x_i
  QuatOf<T> qi, qj;
  Vec3Of<T> arm_i, arm_j, perp_i, perp_j;
  T rest_length;  // m
  T k_n, k_bend, k_twist, k_bend_cross;
};

template <class T>
struct BeamState3 {
  Vec3Of<T> e;                            // the unit bond axis, i -> j
  Vec3Of<T> force_j, torque_i, torque_j;  // N on end j (end i receives -force_j), N m
  T energy;                               // J
  T stretch, bend_i, bend_j, twist;       // m, rad
  bool in_series;                         // SeriesAngles: all three angles inside the series
};

// Deformation in the bond's current frame: stretch r - L0, each arm's rotation off the chord psi = f(|w|) w
// with w = (chord) x (arm) (node i's arm should lie along +e, node j's along -e), and the twist phi between
// the perpendicular markers projected on the plane normal to e. Forces and torques are the exact negative
// gradients of U: with g = dU/dpsi, G = dU/dw = f g + h (g.w) w through psi(w); dw_i = de x A_i + e x
// (dphi_i x A_i), dw_j = -de x A_j - e x (dphi_j x A_j); dphi = (x dy - y dx) / (x^2 + y^2).
template <class Angles, class T>
[[gnu::always_inline]] inline BeamState3<T> beam_law_3d(const BeamBond3<T>& b) {
  BeamState3<T> out;
  Vec3Of<T> d = b.d;
  const T r = std::sqrt(dot(d, d));
  const T inv_r = T(1.0) / r;
  Vec3Of<T> e = scaled(inv_r, d);
  const T stretch = r - b.rest_length;
  const T axial_force = -b.k_n * stretch;
  Vec3Of<T> axial = scaled(axial_force, e);

  Vec3Of<T> arm_i = rotated(b.qi, b.arm_i);
  Vec3Of<T> arm_j = rotated(b.qj, b.arm_j);
  Vec3Of<T> perp_i = rotated(b.qi, b.perp_i);
  Vec3Of<T> perp_j = rotated(b.qj, b.perp_j);

  // Bending: w_i = e x A_i, w_j = A_j x e = (-e) x A_j.
  Vec3Of<T> w_i = cross(e, arm_i);
  Vec3Of<T> w_j = cross(arm_j, e);
  const T s_i = std::sqrt(dot(w_i, w_i));
  const T c_i = dot(e, arm_i);
  const T s_j = std::sqrt(dot(w_j, w_j));
  const T c_j = -dot(e, arm_j);
  ArmBend<T> bend_i = Angles::bend(s_i, c_i);
  ArmBend<T> bend_j = Angles::bend(s_j, c_j);
  Vec3Of<T> psi_i = scaled(bend_i.f, w_i);
  Vec3Of<T> psi_j = scaled(bend_j.f, w_j);
  Vec3Of<T> g_i = combined(b.k_bend, psi_i, b.k_bend_cross, psi_j);
  Vec3Of<T> g_j = combined(b.k_bend, psi_j, b.k_bend_cross, psi_i);
  const T hg_i = bend_i.h * dot(g_i, w_i);
  const T hg_j = bend_j.h * dot(g_j, w_j);
  Vec3Of<T> G_i = combined(bend_i.f, g_i, hg_i, w_i);
  Vec3Of<T> G_j = combined(bend_j.f, g_j, hg_j, w_j);
  // dU/de = A_i x G_i - A_j x G_j.
  Vec3Of<T> a_G_i = cross(arm_i, G_i);
  Vec3Of<T> a_G_j = cross(arm_j, G_j);
  Vec3Of<T> de = {a_G_i.x - a_G_j.x, a_G_i.y - a_G_j.y, a_G_i.z - a_G_j.z};
  // torque_i = -A_i x (G_i x e), torque_j = A_j x (G_j x e).
  Vec3Of<T> G_e_i = cross(G_i, e);
  Vec3Of<T> G_e_j = cross(G_j, e);
  Vec3Of<T> t_i = cross(arm_i, G_e_i);
  Vec3Of<T> torque_i = {-t_i.x, -t_i.y, -t_i.z};
  Vec3Of<T> torque_j = cross(arm_j, G_e_j);

  // Twist: the signed angle between the perpendicular markers projected on the plane normal to e.
  const T e_pi = dot(e, perp_i);
  const T e_pj = dot(e, perp_j);
  Vec3Of<T> pij = cross(perp_i, perp_j);
  const T y = dot(e, pij);
  const T x = dot(perp_i, perp_j) - e_pi * e_pj;
  TwistAngle<T> twist = Angles::twist(y, x);
  const T scale = b.k_twist * twist.angle / (x * x + y * y);
  // d(y) and d(x) by e, P_i and P_j: grad_e = x (P_i x P_j) + y (e_pj P_i + e_pi P_j); grad_pi = x (P_j x e) -
  // y (P_j - e_pj e); grad_pj = x (e x P_i) - y (P_i - e_pi e).
  Vec3Of<T> grad_e = {x * pij.x + y * (e_pj * perp_i.x + e_pi * perp_j.x),
                      x * pij.y + y * (e_pj * perp_i.y + e_pi * perp_j.y),
                      x * pij.z + y * (e_pj * perp_i.z + e_pi * perp_j.z)};
  Vec3Of<T> pj_e = cross(perp_j, e);
  Vec3Of<T> grad_pi = {x * pj_e.x - y * (perp_j.x - e_pj * e.x), x * pj_e.y - y * (perp_j.y - e_pj * e.y),
                       x * pj_e.z - y * (perp_j.z - e_pj * e.z)};
  Vec3Of<T> e_pi_x = cross(e, perp_i);
  Vec3Of<T> grad_pj = {x * e_pi_x.x - y * (perp_i.x - e_pi * e.x), x * e_pi_x.y - y * (perp_i.y - e_pi * e.y),
                       x * e_pi_x.z - y * (perp_i.z - e_pi * e.z)};
  Vec3Of<T> p_g_i = cross(perp_i, grad_pi);
  Vec3Of<T> p_g_j = cross(perp_j, grad_pj);
  torque_i = {torque_i.x - scale * p_g_i.x, torque_i.y - scale * p_g_i.y, torque_i.z - scale * p_g_i.z};
  torque_j = {torque_j.x - scale * p_g_j.x, torque_j.y - scale * p_g_j.y, torque_j.z - scale * p_g_j.z};

  // The force on j: the axial part and the part of dU/de normal to e, over r.
  de = {de.x + scale * grad_e.x, de.y + scale * grad_e.y, de.z + scale * grad_e.z};
  const T de_e = dot(de, e);
  out.force_j = {axial.x - inv_r * (de.x - de_e * e.x), axial.y - inv_r * (de.y - de_e * e.y),
                 axial.z - inv_r * (de.z - de_e * e.z)};
  out.torque_i = torque_i;
  out.torque_j = torque_j;
  out.e = e;
  out.energy = T(0.5) * b.k_n * stretch * stretch +
               T(0.5) * b.k_bend * (bend_i.angle * bend_i.angle + bend_j.angle * bend_j.angle) +
               b.k_bend_cross * dot(psi_i, psi_j) + T(0.5) * b.k_twist * twist.angle * twist.angle;
  out.stretch = stretch;
  out.bend_i = bend_i.angle;
  out.bend_j = bend_j.angle;
  out.twist = twist.angle;
  out.in_series = bend_i.in_series & bend_j.in_series & twist.in_series;
  return out;
}

}  // namespace numfrac

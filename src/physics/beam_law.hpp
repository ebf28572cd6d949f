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
// std::sqrt and std::fabs, or the arithmetic type's own (found by argument-dependent lookup: the operation
// count of tests/kernels/test_beam.cpp instantiates the law with a counting type).
template <class T>
[[gnu::always_inline]] inline T square_root(T v) {
  using std::sqrt;
  return sqrt(v);
}
template <class T>
[[gnu::always_inline]] inline T magnitude(T v) {
  using std::fabs;
  return fabs(v);
}
// std::max's choice, as a select.
template <class T>
[[gnu::always_inline]] inline T max_of(T a, T b) {
  return a < b ? b : a;
}

// atan(t) / t = 1 - t^2 atan_tail(t^2) as a series in t^2, for |t| < 0.05: atan_tail(t^2) = 1/3 - t^2/5 + ...
// (the series of (1 - atan(t)/t) / t^2), truncation error <= t^12/13 in atan(t)/t, below round-off. The
// bend's h needs atan_tail itself, so the law evaluates the tail and takes the ratio from it.
template <class T>
[[gnu::always_inline]] inline T atan_tail(T t2) {
  return T(1.0 / 3.0) - t2 * (T(1.0 / 5.0) - t2 * (T(1.0 / 7.0) - t2 * (T(1.0 / 9.0) - t2 * T(1.0 / 11.0))));
}
template <class T>
[[gnu::always_inline]] inline T atan_ratio(T t2) {
  return T(1) - t2 * atan_tail(t2);
}

// A node's bend, from s^2 = |w|^2 (s = sin) and c = cos of the angle between its arm and the chord:
// angle = atan2(s, c), f = angle / s and h = f'(s) / s = (1/c - f) / s^2, the factors of psi = f w and of its
// gradient; angle_sq = angle^2 for the energy.
template <class T>
struct ArmBend {
  T angle, angle_sq, f, h;
};
// The twist: angle = atan2(y, x) and per_norm = angle / (x^2 + y^2), the factor of its gradients.
template <class T>
struct TwistAngle {
  T angle, per_norm;
};
template <class T>
struct BondAngles {
  ArmBend<T> bend_i, bend_j;
  TwistAngle<T> twist;
  bool in_series;  // SeriesAngles: all three inside the series' range (outside, the values are not valid)
};

// Inside the series (c > 0, s < 0.05 c), given inv_c = 1/c: with t = s/c, angle = t atan_ratio(t^2), so
// f = atan_ratio / c and h = (1/c - f) / s^2 = atan_tail / c^3, neither divided by s (valid down to s = 0,
// no branch for tiny angles) and without s itself: the energy takes angle_sq = t^2 atan_ratio^2, and the
// angle (a diagnostic the kernels do not use) is the reference's alone, so no square root is left there.
template <class T>
[[gnu::always_inline]] inline ArmBend<T> series_bend(T s2, T inv_c) {
  const T inv_c2 = inv_c * inv_c;
  const T t2 = s2 * inv_c2;
  const T tail = atan_tail(t2);
  const T ratio = T(1) - t2 * tail;
  ArmBend<T> r;
  r.angle = T(0.0);  // the reference's alone (ReferenceAngles); the kernels use angle_sq
  r.angle_sq = t2 * (ratio * ratio);
  r.f = ratio * inv_c;
  r.h = tail * (inv_c2 * inv_c);
  return r;
}
// Inside the series (x > 0, |y| < 0.05 x), given t = y/x and inv_norm = 1 / (x^2 + y^2).
template <class T>
[[gnu::always_inline]] inline TwistAngle<T> series_twist(T t, T inv_norm) {
  const T angle = t * atan_ratio(t * t);
  return {angle, angle * inv_norm};
}
// The series' ranges, the same test for both forms (so both take the series for the same bonds).
template <class T>
[[gnu::always_inline]] inline bool bend_in_series(T s2, T c) {
  return (c > T(0.0)) & (s2 < T(0.0025) * (c * c));
}
template <class T>
[[gnu::always_inline]] inline bool twist_in_series(T y, T x) {
  return (x > T(0.0)) & (magnitude(y) < T(0.05) * x);
}

// Every angle, with branches: the series where it holds, each with its own divisions; atan2 elsewhere.
struct ReferenceAngles {
  static ArmBend<double> bend(double s2, double c) {
    ArmBend<double> r;
    if (bend_in_series(s2, c)) {
      const double inv_c = 1.0 / c;
      r = series_bend(s2, inv_c);
      r.angle = std::sqrt(s2) * inv_c * atan_ratio(s2 * (inv_c * inv_c));
      return r;
    }
    const double s = std::sqrt(s2);
    r.angle = std::atan2(s, c);
    r.angle_sq = r.angle * r.angle;
    r.f = r.angle / s;
    r.h = (1.0 / c - r.f) / s2;
    return r;
  }
  static TwistAngle<double> twist(double y, double x) {
    if (twist_in_series(y, x)) return series_twist(y / x, 1.0 / (x * x + y * y));
    const double angle = std::atan2(y, x);
    return {angle, angle / (x * x + y * y)};
  }
  static BondAngles<double> angles(double s2_i, double c_i, double s2_j, double c_j, double y, double x) {
    return {bend(s2_i, c_i), bend(s2_j, c_j), twist(y, x), true};
  }
};

// The series only, branch-free (a division inside a conditional arm would stay a branch, which does not
// vectorise; bitwise & for the same reason). The three angles' divisions are one: with q = x (x^2 + y^2) and
// inv = 1 / (c_i c_j q), 1/c_i = c_j q inv, 1/c_j = c_i q inv, 1/q = c_i c_j inv, so y/x = y (x^2 + y^2) / q
// and 1/(x^2 + y^2) = x / q (a few ulps, where the reference's own divisions give half of one). A lane
// outside a range divides by 1 there instead (its values are not used).
struct SeriesAngles {
  template <class T>
  [[gnu::always_inline]] static BondAngles<T> angles(T s2_i, T c_i, T s2_j, T c_j, T y, T x) {
    const bool series_i = bend_in_series(s2_i, c_i);
    const bool series_j = bend_in_series(s2_j, c_j);
    const bool series_t = twist_in_series(y, x);
    const T ci = series_i ? c_i : T(1.0);
    const T cj = series_j ? c_j : T(1.0);
    const T norm2 = x * x + y * y;
    const T q = series_t ? x * norm2 : T(1.0);
    const T cc = ci * cj;
    const T inv = T(1.0) / (cc * q);
    const T inv_q = cc * inv;
    BondAngles<T> r;
    r.bend_i = series_bend(s2_i, cj * q * inv);
    r.bend_j = series_bend(s2_j, ci * q * inv);
    r.twist = series_twist(y * norm2 * inv_q, x * inv_q);
    r.in_series = series_i & series_j & series_t;
    return r;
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
  const T r = square_root(dot(d, d));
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
  const T s2_i = dot(w_i, w_i);
  const T c_i = dot(e, arm_i);
  const T s2_j = dot(w_j, w_j);
  const T c_j = -dot(e, arm_j);
  // Twist: the signed angle between the perpendicular markers projected on the plane normal to e (taken with
  // the bends, which share its reciprocal in SeriesAngles).
  const T e_pi = dot(e, perp_i);
  const T e_pj = dot(e, perp_j);
  Vec3Of<T> pij = cross(perp_i, perp_j);
  const T y = dot(e, pij);
  const T x = dot(perp_i, perp_j) - e_pi * e_pj;
  BondAngles<T> angles = Angles::angles(s2_i, c_i, s2_j, c_j, y, x);
  ArmBend<T> bend_i = angles.bend_i;
  ArmBend<T> bend_j = angles.bend_j;
  TwistAngle<T> twist = angles.twist;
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

  const T scale = b.k_twist * twist.per_norm;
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
  out.energy = T(0.5) * b.k_n * stretch * stretch + T(0.5) * b.k_bend * (bend_i.angle_sq + bend_j.angle_sq) +
               b.k_bend_cross * dot(psi_i, psi_j) + T(0.5) * b.k_twist * twist.angle * twist.angle;
  out.stretch = stretch;
  out.bend_i = bend_i.angle;
  out.bend_j = bend_j.angle;
  out.twist = twist.angle;
  out.in_series = angles.in_series;
  return out;
}

}  // namespace numfrac

// The 2D co-rotational beam law (physics/beam.hpp describes it), written once: beam_law_2d is generic over its
// arithmetic type T, and both kernels instantiate it with T = double:
//   - Beam::evaluate (2D), the reference, one bond per call;
//   - the vector kernel (kernels/beam_lanes_2d.cpp), as one lane of its `omp simd` loop over kLanes2D bonds.
// Unlike the 3D law it has no series to leave: its angles are the chord's direction, an atan2 over the whole
// circle (chord_angle, a branch-free form of fdlibm's atan), and each arm's angle off the chord reduced to
// [-pi, pi] (angle_reduced), so the lanes evaluate every beam bond and their results are the reference's bits
// (the lanes' file is compiled without FMA contraction, as the baseline build of the reference is;
// tests/kernels/test_bond_kernels.cpp asserts the identity).
//
// The order of the operations is part of the results' bits, so the law is written in components, one named
// value per statement, with the built-in operators only (physics/beam_law.hpp says why).
#pragma once

#include <cmath>

#include "physics/beam_law.hpp"  // the shared small helpers

namespace numfrac {

// fdlibm's atan: atan(t) = hi + atan(z) for t reduced into three intervals of [0, 1], the polynomial in z^2.
namespace atan_table {
inline constexpr double half_hi = 4.63647609000806093515e-01, half_lo = 2.26987774529616870924e-17;  // atan(1/2)
inline constexpr double one_hi = 7.85398163397448278999e-01, one_lo = 3.06161699786838301793e-17;    // atan(1)
inline constexpr double pio2_hi = 1.57079632679489655800e+00, pio2_lo = 6.12323399573676603587e-17;  // pi/2
inline constexpr double pi_hi = 3.14159265358979311600e+00, pi_lo = 1.22464679914735317720e-16;      // pi
inline constexpr double aT[11] = {3.33333333333329318027e-01,  -1.99999999998764832476e-01, 1.42857142725034663711e-01,
                                  -1.11111104054623557880e-01, 9.09088713343650656196e-02,  -7.69187620504482999495e-02,
                                  6.66107313738753120669e-02,  -5.83357013379057348645e-02, 4.97687799461593236017e-02,
                                  -3.65315727442169155270e-02, 1.62858201153657823623e-02};
}  // namespace atan_table

// atan2(y, x) over the whole circle, branch-free (selects only), within about an ulp of libm's: the octant by
// |y| <= |x| and the signs, t = min/max in [0, 1] reduced to z (t < 7/16: z = t; t < 11/16: (2t - 1)/(2 + t)
// about atan(1/2); else (t - 1)/(t + 1) about atan(1)) with one division, then fdlibm's polynomial.
// (0, 0) gives 0.
template <class T>
[[gnu::always_inline]] inline T chord_angle(T y, T x) {
  using namespace atan_table;
  const T ax = std::fabs(x);
  const T ay = std::fabs(y);
  const bool steep = ay > ax;
  const T num = steep ? ax : ay;
  const T den_abs = steep ? ay : ax;
  const T den = den_abs > T(0.0) ? den_abs : T(1.0);
  const bool low = T(16.0) * num < T(7.0) * den;
  const bool mid = T(16.0) * num < T(11.0) * den;
  const T two_num = T(2.0) * num;
  const T two_den = T(2.0) * den;
  const T z_num = low ? num : (mid ? two_num - den : num - den);
  const T z_den = low ? den : (mid ? two_den + num : num + den);
  const T hi = low ? T(0.0) : (mid ? T(half_hi) : T(one_hi));
  const T lo = low ? T(0.0) : (mid ? T(half_lo) : T(one_lo));
  const T z = z_num / z_den;
  const T z2 = z * z;
  const T w = z2 * z2;
  const T s1 = z2 * (T(aT[0]) + w * (T(aT[2]) + w * (T(aT[4]) + w * (T(aT[6]) + w * (T(aT[8]) + w * T(aT[10]))))));
  const T s2 = w * (T(aT[1]) + w * (T(aT[3]) + w * (T(aT[5]) + w * (T(aT[7]) + w * T(aT[9])))));
  const T at = hi - ((z * (s1 + s2) - lo) - z);
  const T octant = steep ? T(pio2_hi) - (at - T(pio2_lo)) : at;
  const T half = x < T(0.0) ? T(pi_hi) - (octant - T(pi_lo)) : octant;
  return std::copysign(half, y);
}

// x - 2 pi n with n the integer nearest x / (2 pi): the angle in [-pi, pi] (std::remainder(x, 2 pi) up to
// rounding, for |x| < 2^20 turns). 2 pi = hi + lo with hi's 33 bits, so n hi is exact (Cody-Waite); the
// nearest integer by adding and subtracting 1.5 2^52 (round to nearest even, no libm call).
template <class T>
[[gnu::always_inline]] inline T angle_reduced(T x) {
  constexpr double inv_two_pi = 1.59154943091895335769e-01;
  constexpr double two_pi_hi = 4.0 * 1.57079632673412561417e+00;  // 4 x fdlibm's pio2_1 (33 bits): exact
  constexpr double two_pi_lo = 4.0 * 6.07710050650619224932e-11;  // 4 x pio2_1t
  const T shifter = T(6755399441055744.0);
  const T n = (x * T(inv_two_pi) + shifter) - shifter;
  return (x - n * T(two_pi_hi)) - n * T(two_pi_lo);
}

// One bond's inputs: the relative position, both orientation angles, the frame's arm angles (BondFrame<2>:
// the chord's angle at set-up minus each end's orientation) and the law's parameters (Beam).
template <class T>
struct BeamBond2 {
  T dx, dy;  // m, x_j - x_i
  T theta_i, theta_j;
  T arm_angle_i, arm_angle_j;
  T rest_length;  // m
  T k_n, k_bend, k_bend_cross;
};

template <class T>
struct BeamState2 {
  T ex, ey;                 // the unit bond axis, i -> j
  T force_x, force_y;       // N on end j (end i receives -force_j)
  T torque_i, torque_j;     // N m
  T energy;                 // J
  T stretch, psi_i, psi_j;  // m, rad (signed arm angles off the chord)
};

// Deformation: stretch r - L0 and each arm's signed angle off the chord psi = theta + arm_angle - alpha
// (reduced to [-pi, pi]); the moments are dU/dpsi, and the chord angle alpha enters both psi with sign -1, so
// the force on j is the axial part plus (M_i + M_j)/r along the normal n = (-e_y, e_x).
template <class T>
[[gnu::always_inline]] inline BeamState2<T> beam_law_2d(const BeamBond2<T>& b) {
  BeamState2<T> out;
  const T r = std::sqrt(b.dx * b.dx + b.dy * b.dy);
  const T inv_r = T(1.0) / r;
  const T ex = inv_r * b.dx;
  const T ey = inv_r * b.dy;
  const T alpha = chord_angle(b.dy, b.dx);
  const T psi_i = angle_reduced(b.theta_i + b.arm_angle_i - alpha);
  const T psi_j = angle_reduced(b.theta_j + b.arm_angle_j - alpha);
  const T stretch = r - b.rest_length;
  const T moment_i = b.k_bend * psi_i + b.k_bend_cross * psi_j;
  const T moment_j = b.k_bend * psi_j + b.k_bend_cross * psi_i;
  const T axial = -b.k_n * stretch;
  const T normal = (moment_i + moment_j) * inv_r;
  out.ex = ex;
  out.ey = ey;
  out.force_x = axial * ex - normal * ey;
  out.force_y = axial * ey + normal * ex;
  out.torque_i = -moment_i;
  out.torque_j = -moment_j;
  out.energy = T(0.5) * b.k_n * stretch * stretch + T(0.5) * b.k_bend * (psi_i * psi_i + psi_j * psi_j) +
               b.k_bend_cross * psi_i * psi_j;
  out.stretch = stretch;
  out.psi_i = psi_i;
  out.psi_j = psi_j;
  return out;
}

}  // namespace numfrac

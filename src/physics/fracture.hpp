// Elliptical fracture criterion (Zhang and Eckert 2005; NUMFRAC paper Eq. 5), per bond:
//   (sigma+ / sigma0)^2 + (tau / tau0)^2 >= 1  breaks the bond,
// with sigma the axial stress at the extreme fibre (tension positive; sigma+ = max(sigma, 0), so compression
// alone never breaks a bond) and tau the off-axis stress:
//   sigma = N / A + |M_bend| c / I,    tau = |V| / A + |M_twist| c / J
// N axial force, V shear force, M the end moments (the larger end), A, I, J, c the bond's section (beams:
// their own section; shear beams and Lennard-Jones bonds: a circular section of the particle radius).
// It contains the maximum normal stress (tau0 -> infinity), Tresca-like shear (sigma0 -> infinity) and,
// between them, Mohr-Coulomb-like ellipses.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "physics/beam.hpp"

namespace numfrac {

struct StressSection {
  double area = 0.0;     // m^2
  double inertia = 0.0;  // m^4, bending
  double torsion = 0.0;  // m^4
  double fiber = 0.0;    // m, distance of the extreme fibre from the axis
};

struct BondStrength {
  double tensile = std::numeric_limits<double>::infinity();  // sigma0, Pa
  double shear = std::numeric_limits<double>::infinity();    // tau0, Pa
  bool breakable() const { return std::isfinite(tensile) || std::isfinite(shear); }
};

struct BondStress {
  double normal = 0.0;  // Pa, tension positive
  double shear = 0.0;   // Pa
};

namespace detail {
inline double bending_part(double torque, double) { return std::fabs(torque); }
inline double twist_part(double, double) { return 0.0; }
inline double bending_part(const Vec3& torque, const Vec3& e) { return norm(torque - dot(torque, e) * e); }
inline double twist_part(const Vec3& torque, const Vec3& e) { return std::fabs(dot(torque, e)); }
template <int D>
auto axis_for_moments(const Vec<D>& e) {
  if constexpr (D == 2) return 0.0;
  else return e;
}
}  // namespace detail

// Stresses of a bond from its evaluated loads (a BondResult or BondLoad: force_j, torque_i, torque_j); e is
// the current unit bond axis (i -> j).
template <int D, class Loads>
BondStress bond_stress(const Loads& r, const Vec<D>& e, const StressSection& s) {
  const double axial = -dot(r.force_j, e);  // the force on j pulls it back towards i under tension
  const double shear = norm(r.force_j + axial * e);
  const auto axis = detail::axis_for_moments<D>(e);
  const double bending = std::max(detail::bending_part(r.torque_i, axis), detail::bending_part(r.torque_j, axis));
  const double twist = std::max(detail::twist_part(r.torque_i, axis), detail::twist_part(r.torque_j, axis));
  BondStress out;
  out.normal = axial / s.area + (s.inertia > 0.0 ? bending * s.fiber / s.inertia : 0.0);
  out.shear = shear / s.area + (s.torsion > 0.0 ? twist * s.fiber / s.torsion : 0.0);
  return out;
}

// Left-hand side of the elliptical criterion; >= 1 means failure. factor scales both strengths (disorder).
inline double failure_measure(const BondStress& stress, const BondStrength& strength, double factor = 1.0) {
  const double tension = std::max(stress.normal, 0.0) / (factor * strength.tensile);
  const double shear = stress.shear / (factor * strength.shear);
  return tension * tension + shear * shear;
}

// (b) On the particle-averaged stress tensor (NUMFRAC paper, Eq. 5 with the invariants): sigma is the mean
// stress tr(S)/D (tension positive: the negative of the pressure, the first invariant) and tau = sqrt(J2), J2
// the second invariant of the deviator of the symmetric part of S.
template <int D>
using StressTensor = std::array<double, D * D>;  // row-major, Pa

template <int D>
BondStress invariant_stress(const StressTensor<D>& s) {
  double mean = 0.0;
  for (int a = 0; a < D; ++a) mean += s[a * D + a];
  mean /= D;
  double j2 = 0.0;
  for (int a = 0; a < D; ++a)
    for (int b = 0; b < D; ++b) {
      const double sym = 0.5 * (s[a * D + b] + s[b * D + a]) - (a == b ? mean : 0.0);
      j2 += 0.5 * sym * sym;
    }
  return {mean, std::sqrt(j2)};
}

// Whether the tensile term dominates at failure (for the event log).
inline bool tensile_mode(const BondStress& stress, const BondStrength& strength) {
  return std::max(stress.normal, 0.0) / strength.tensile >= stress.shear / strength.shear;
}

}  // namespace numfrac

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

template <class T>
struct BondStressOf {
  T normal = T(0.0);  // Pa, tension positive
  T shear = T(0.0);   // Pa
};
using BondStress = BondStressOf<double>;

// The criterion is written once, generic over the arithmetic type: load_measures (3D loads -> N, |V|, the
// larger end's |M_bend| and |M_twist|), stress_of (-> sigma, tau) and failure_measure_of (-> the left-hand
// side). The reference (bond_stress and failure_measure below) and the vector kernel (kernels/beam_lanes.cpp)
// both instantiate them; they differ only in how the section and the strengths enter, which the overloads of
// per_area, bending_stress, twist_stress, tension_ratio and shear_ratio say: the reference divides by the
// section's properties and the strengths (StressSection, ScaledStrength), the kernel multiplies by their
// reciprocals, taken once per bond type (SectionFactors, StrengthFactors).
template <class T>
struct LoadMeasures {
  T axial;       // N, tension positive
  T transverse;  // N, |V|
  T bending;     // N m, the larger end's bending moment
  T twist;       // N m, the larger end's twisting moment
};

// e: the unit bond axis (i -> j). The force on j pulls it back towards i under tension.
template <class T>
[[gnu::always_inline]] inline LoadMeasures<T> load_measures(const Vec3Of<T>& e, const Vec3Of<T>& force_j,
                                                            const Vec3Of<T>& torque_i, const Vec3Of<T>& torque_j) {
  const T axial = -dot(force_j, e);
  Vec3Of<T> v = {force_j.x + axial * e.x, force_j.y + axial * e.y, force_j.z + axial * e.z};
  const T transverse = std::sqrt(dot(v, v));
  const T ti_e = dot(torque_i, e);
  const T tj_e = dot(torque_j, e);
  Vec3Of<T> bi = {torque_i.x - ti_e * e.x, torque_i.y - ti_e * e.y, torque_i.z - ti_e * e.z};
  Vec3Of<T> bj = {torque_j.x - tj_e * e.x, torque_j.y - tj_e * e.y, torque_j.z - tj_e * e.z};
  // max(sqrt a, sqrt b) = sqrt(max(a, b)) bit for bit (sqrt is correctly rounded and monotonic): one sqrt.
  const T bi2 = dot(bi, bi);
  const T bj2 = dot(bj, bj);
  const T bending = std::sqrt(max_of(bi2, bj2));
  const T twist = max_of(std::fabs(ti_e), std::fabs(tj_e));
  return {axial, transverse, bending, twist};
}

// sigma = N / A + |M_bend| c / I, tau = |V| / A + |M_twist| c / J (c / I, c / J taken as 0 where I, J are).
template <class T, class Section>
[[gnu::always_inline]] inline BondStressOf<T> stress_of(const LoadMeasures<T>& m, const Section& s) {
  const T axial = per_area(m.axial, s);
  const T bending = bending_stress(m.bending, s);
  const T transverse = per_area(m.transverse, s);
  const T twist = twist_stress(m.twist, s);
  return {axial + bending, transverse + twist};
}

// (sigma+ / sigma0)^2 + (tau / tau0)^2.
template <class T, class Strength>
[[gnu::always_inline]] inline T failure_measure_of(const BondStressOf<T>& stress, const Strength& strength) {
  const T tension = tension_ratio(max_of(stress.normal, T(0.0)), strength);
  const T shear = shear_ratio(stress.shear, strength);
  return tension * tension + shear * shear;
}

// The reference's section and strengths: divisions.
inline double per_area(double load, const StressSection& s) { return load / s.area; }
inline double bending_stress(double moment, const StressSection& s) {
  return s.inertia > 0.0 ? moment * s.fiber / s.inertia : 0.0;
}
inline double twist_stress(double moment, const StressSection& s) {
  return s.torsion > 0.0 ? moment * s.fiber / s.torsion : 0.0;
}
struct ScaledStrength {
  const BondStrength& strength;
  double factor;  // scales both strengths (disorder)
};
inline double tension_ratio(double sigma, const ScaledStrength& s) { return sigma / (s.factor * s.strength.tensile); }
inline double shear_ratio(double tau, const ScaledStrength& s) { return tau / (s.factor * s.strength.shear); }

// The vector kernel's: reciprocals (1 / A, c / I or 0, c / J or 0; 1 / (factor sigma0), 1 / (factor tau0),
// 0 for an infinite strength).
template <class T>
struct SectionFactors {
  T inv_area, bend_modulus, twist_modulus;
};
template <class T>
struct StrengthFactors {
  T inv_tensile, inv_shear;
};
template <class T>
[[gnu::always_inline]] inline T per_area(T load, const SectionFactors<T>& s) {
  return load * s.inv_area;
}
template <class T>
[[gnu::always_inline]] inline T bending_stress(T moment, const SectionFactors<T>& s) {
  return moment * s.bend_modulus;
}
template <class T>
[[gnu::always_inline]] inline T twist_stress(T moment, const SectionFactors<T>& s) {
  return moment * s.twist_modulus;
}
template <class T>
[[gnu::always_inline]] inline T tension_ratio(T sigma, const StrengthFactors<T>& s) {
  return sigma * s.inv_tensile;
}
template <class T>
[[gnu::always_inline]] inline T shear_ratio(T tau, const StrengthFactors<T>& s) {
  return tau * s.inv_shear;
}

namespace detail {
inline LoadMeasures<double> load_measures_of(const Vec2& force_j, double torque_i, double torque_j, const Vec2& e) {
  const double axial = -dot(force_j, e);
  const double transverse = norm(force_j + axial * e);
  return {axial, transverse, max_of(std::fabs(torque_i), std::fabs(torque_j)), 0.0};
}
inline LoadMeasures<double> load_measures_of(const Vec3& force_j, const Vec3& torque_i, const Vec3& torque_j,
                                             const Vec3& e) {
  auto of = [](const Vec3& v) { return Vec3Of<double>{v[0], v[1], v[2]}; };
  return load_measures(of(e), of(force_j), of(torque_i), of(torque_j));
}
}  // namespace detail

// Stresses of a bond from its evaluated loads (a BondResult or BondLoad: force_j, torque_i, torque_j); e is
// the current unit bond axis (i -> j).
template <int D, class Loads>
BondStress bond_stress(const Loads& r, const Vec<D>& e, const StressSection& s) {
  return stress_of(detail::load_measures_of(r.force_j, r.torque_i, r.torque_j, e), s);
}

// Left-hand side of the elliptical criterion; >= 1 means failure. factor scales both strengths (disorder).
inline double failure_measure(const BondStress& stress, const BondStrength& strength, double factor = 1.0) {
  return failure_measure_of(stress, ScaledStrength{strength, factor});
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

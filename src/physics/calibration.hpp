// Bond parameters from a material's Young's modulus E and Poisson ratio nu on a regular lattice of
// nearest-neighbour spacing d (docs/models/calibration.md derives and bounds these formulas).
// Every law is reduced to a stretch stiffness k_n and a shear stiffness k_s = alpha k_n of the bond:
//   2D triangular (plane stress, thickness t):  nu = (1 - alpha)/(3 + alpha),  E = 2 sqrt(3) k_n (1 + alpha) / (t (3 +
//   alpha)) 3D FCC (isotropic average):                  nu = (1 - alpha)/(4 + alpha),  E = (2 sqrt(2)/d) k_n (2 + 3
//   alpha)/(4 + alpha) 3D simple cubic: E_[100] = k_n / d, shear modulus k_s / (2 d) set to E / (2 (1 + nu)); nu_[100]
//   = 0.
// Shear beam: k_bend = alpha k_n d^2 / 2, k_twist = k_bend / (1 + nu).
// Euler-Bernoulli / Timoshenko: k_n = E_b A / d, k_s = 12 E_b I / (d^3 (1 + Phi)); the section either follows from
// nu (alpha) or is given, and E_b follows from E.  Lennard-Jones: alpha = 0, epsilon = k_n d^2 / 72.
#pragma once

#include <cmath>
#include <cstdio>
#include <optional>
#include <string>

#include "model/errors.hpp"
#include "model/lattice.hpp"
#include "physics/bond_type.hpp"

namespace numfrac {

struct BondCalibration {
  BondType type;
  double alpha = 0.0;            // k_s / k_n
  double predicted_young = 0.0;  // Pa, what the lattice formula gives back
  double predicted_poisson = 0.0;
  // Beams only:
  double beam_young = 0.0;    // Pa, E_b
  double section_size = 0.0;  // circular: radius / particle radius; square: width / spacing
  double phi = 0.0;           // Timoshenko shear parameter 12 E I / (kappa G A L^2)
};

namespace calibration_detail {

inline std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

// k_n for a target E at a given alpha.
inline double stretch_stiffness(LatticeType lattice, double young, double alpha, double d, double t) {
  switch (lattice) {
    case LatticeType::triangular: return young * t * (3.0 + alpha) / (2.0 * std::sqrt(3.0) * (1.0 + alpha));
    case LatticeType::fcc: return young * d * (4.0 + alpha) / (2.0 * std::sqrt(2.0) * (2.0 + 3.0 * alpha));
    case LatticeType::simple_cubic: return young * d;
  }
  return 0.0;
}

inline void predicted(LatticeType lattice, double k_n, double alpha, double d, double t, double& young,
                      double& poisson) {
  switch (lattice) {
    case LatticeType::triangular:
      young = 2.0 * std::sqrt(3.0) * k_n * (1.0 + alpha) / (t * (3.0 + alpha));
      poisson = (1.0 - alpha) / (3.0 + alpha);
      return;
    case LatticeType::fcc:
      young = 2.0 * std::sqrt(2.0) / d * k_n * (2.0 + 3.0 * alpha) / (4.0 + alpha);
      poisson = (1.0 - alpha) / (4.0 + alpha);
      return;
    case LatticeType::simple_cubic:
      young = k_n / d;
      poisson = 0.0;
      return;
  }
}

// alpha that reproduces nu; `where` names the Poisson-ratio key for the message.
inline double alpha_for_poisson(LatticeType lattice, double poisson, const std::string& where) {
  switch (lattice) {
    case LatticeType::triangular:
      if (poisson > 1.0 / 3.0)
        throw InputError(where + ": Poisson ratio " + number(poisson) +
                         " is above 1/3, the most a 2D triangular lattice of bonds can represent");
      return (1.0 - 3.0 * poisson) / (1.0 + poisson);
    case LatticeType::fcc:
      if (poisson > 0.25)
        throw InputError(where + ": Poisson ratio " + number(poisson) +
                         " is above 1/4, the most an isotropic-average FCC lattice of bonds can represent");
      return (1.0 - 4.0 * poisson) / (1.0 + poisson);
    case LatticeType::simple_cubic: return 1.0 / (1.0 + poisson);
  }
  return 0.0;
}

}  // namespace calibration_detail

// Section geometry per unit length: A, I, J (m^2, m^4, m^4) and the shear coefficient kappa.
struct BeamSection {
  double area, inertia, torsion, kappa;
  static BeamSection of(SectionShape shape, double size, double spacing, double beam_poisson) {
    if (shape == SectionShape::circular) {
      const double r = size * 0.5 * spacing;
      return {M_PI * r * r, M_PI * r * r * r * r / 4.0, M_PI * r * r * r * r / 2.0,
              6.0 * (1.0 + beam_poisson) / (7.0 + 6.0 * beam_poisson)};
    }
    const double w = size * spacing;
    // Saint-Venant torsion constant of a square, 0.1406 w^4; shear coefficient 5/6.
    return {w * w, w * w * w * w / 12.0, 0.140577 * w * w * w * w, 5.0 / 6.0};
  }
};

// where_poisson / where_section: "file: key 'materials.ice.poisson'" style prefixes for messages.
inline BondCalibration calibrate_bond(LatticeType lattice, BondLawKind law, SectionShape section,
                                      std::optional<double> section_size, double beam_poisson, double young,
                                      double poisson, double spacing, double thickness,
                                      const std::string& where_poisson, const std::string& where_section) {
  using namespace calibration_detail;
  BondCalibration c;
  c.type.kind = law;
  const double d = spacing, L = spacing;
  switch (law) {
    case BondLawKind::shear_beam: {
      c.alpha = alpha_for_poisson(lattice, poisson, where_poisson);
      c.type.beam.k_n = stretch_stiffness(lattice, young, c.alpha, d, thickness);
      c.type.beam.k_bend = 0.5 * c.alpha * c.type.beam.k_n * d * d;
      c.type.beam.k_twist = c.type.beam.k_bend / (1.0 + poisson);
      break;
    }
    case BondLawKind::lennard_jones: {
      if (lattice == LatticeType::simple_cubic)
        throw InputError(where_section +
                         ": lennard_jones bonds carry no shear, and a simple cubic lattice of them has "
                         "no shear stiffness: use fcc");
      c.alpha = 0.0;
      const double k_n = stretch_stiffness(lattice, young, 0.0, d, thickness);
      c.type.lj.epsilon = k_n * d * d / 72.0;
      c.type.beam.k_n = k_n;  // kept for reports
      break;
    }
    case BondLawKind::euler_bernoulli:
    case BondLawKind::timoshenko: {
      const bool timoshenko = law == BondLawKind::timoshenko;
      // Phi / alpha as functions of the section's I / (A L^2) = rho_i.
      const BeamSection unit = BeamSection::of(section, 1.0, d, beam_poisson);
      const double shape_factor = unit.inertia / (unit.area * L * L);  // I/(A L^2) at size 1, scales as size^2
      auto phi_of = [&](double rho) { return timoshenko ? 24.0 * (1.0 + beam_poisson) * rho / unit.kappa : 0.0; };
      double size;
      if (section_size) {
        size = *section_size;
      } else {
        const double alpha = alpha_for_poisson(lattice, poisson, where_poisson);
        if (alpha <= 0.0)
          throw InputError(where_poisson + ": Poisson ratio " + number(poisson) +
                           " needs bonds without shear stiffness, which a beam has only with a zero section; use "
                           "lennard_jones or shear_beam, or a lower Poisson ratio");
        // alpha = 12 rho / (1 + Phi(rho)), rho = I/(A L^2), Phi = 24 (1 + nu_b) rho / kappa.
        const double denominator = 12.0 - (timoshenko ? 24.0 * (1.0 + beam_poisson) * alpha / unit.kappa : 0.0);
        if (denominator <= 0.0)
          throw InputError(where_poisson + ": Poisson ratio " + number(poisson) + " needs k_s/k_n = " + number(alpha) +
                           ", more than a Timoshenko beam reaches (kappa / (2 (1 + beam_poisson)) = " +
                           number(unit.kappa / (2.0 * (1.0 + beam_poisson))) +
                           "); raise the Poisson ratio, use euler_bernoulli, or give bonding.section_size");
        const double rho = alpha / denominator;
        size = std::sqrt(rho / shape_factor);
      }
      const BeamSection s = BeamSection::of(section, size, d, beam_poisson);
      const double rho = s.inertia / (s.area * L * L);
      c.phi = phi_of(rho);
      c.alpha = 12.0 * rho / (1.0 + c.phi);
      const double k_n = stretch_stiffness(lattice, young, c.alpha, d, thickness);
      c.beam_young = k_n * L / s.area;
      c.section_size = size;
      const double EI = c.beam_young * s.inertia, G = c.beam_young / (2.0 * (1.0 + beam_poisson));
      c.type.beam.k_n = k_n;
      c.type.beam.k_bend = (4.0 + c.phi) * EI / (L * (1.0 + c.phi));
      c.type.beam.k_bend_cross = (2.0 - c.phi) * EI / (L * (1.0 + c.phi));
      c.type.beam.k_twist = G * s.torsion / L;
      break;
    }
  }
  predicted(lattice, c.type.beam.k_n, c.alpha, d, thickness, c.predicted_young, c.predicted_poisson);
  return c;
}

// The shear beam on its own (kept for the calibration tests and reports).
struct ShearBeamCalibration {
  Beam law;
  double predicted_young = 0.0;
  double predicted_poisson = 0.0;
};

inline ShearBeamCalibration calibrate_shear_beam(LatticeType lattice, double young, double poisson, double spacing,
                                                 double thickness, const std::string& where) {
  const BondCalibration c = calibrate_bond(lattice, BondLawKind::shear_beam, SectionShape::circular, std::nullopt, 0.3,
                                           young, poisson, spacing, thickness, where, where);
  return {c.type.beam, c.predicted_young, c.predicted_poisson};
}

}  // namespace numfrac

// Shear-beam stiffnesses from a material's Young's modulus E and Poisson ratio nu on a regular lattice of
// nearest-neighbour spacing d (docs/models/shear-beam.md derives and bounds these formulas).
//   shear stiffness of a bond  k_s = 2 k_bend / d^2,   alpha = k_s / k_n
//   2D triangular (plane stress, thickness t):  nu = (k_n - k_s)/(3 k_n + k_s),
//                                                E = 2 sqrt(3) k_n (k_n + k_s) / (t (3 k_n + k_s))
//   3D FCC (isotropic average): nu = (k_n - k_s)/(4 k_n + k_s),  E = (2 sqrt(2)/d) k_n (2 k_n + 3 k_s)/(4 k_n + k_s)
//   3D simple cubic: E_[100] = k_n / d, shear modulus k_s / (2 d) set to E / (2 (1 + nu)); nu_[100] = 0.
//   twist: k_twist = k_bend / (1 + nu), the ratio G J / (E I) of a round rod.
#pragma once

#include <cmath>
#include <string>

#include "physics/shear_beam.hpp"
#include "model/errors.hpp"
#include "model/lattice.hpp"

namespace numfrac {

struct ShearBeamCalibration {
  ShearBeam law;
  double predicted_young = 0.0;    // Pa, what the lattice formula gives back
  double predicted_poisson = 0.0;
};

// Throws InputError (naming `where`) when nu is outside what the lattice can represent.
inline ShearBeamCalibration calibrate_shear_beam(LatticeType lattice, double young, double poisson, double spacing,
                                                 double thickness, const std::string& where) {
  ShearBeamCalibration c;
  const double d = spacing;
  double alpha = 0.0;
  switch (lattice) {
    case LatticeType::triangular:
      if (poisson > 1.0 / 3.0)
        throw InputError(where + ": Poisson ratio " + std::to_string(poisson) +
                         " is above 1/3, the most a 2D triangular shear-beam lattice can represent");
      alpha = (1.0 - 3.0 * poisson) / (1.0 + poisson);
      c.law.k_n = young * thickness * (3.0 + alpha) / (2.0 * std::sqrt(3.0) * (1.0 + alpha));
      c.predicted_poisson = (1.0 - alpha) / (3.0 + alpha);
      c.predicted_young = 2.0 * std::sqrt(3.0) * c.law.k_n * (1.0 + alpha) / (thickness * (3.0 + alpha));
      break;
    case LatticeType::fcc:
      if (poisson > 0.25)
        throw InputError(where + ": Poisson ratio " + std::to_string(poisson) +
                         " is above 1/4, the most an isotropic-average FCC shear-beam lattice can represent");
      alpha = (1.0 - 4.0 * poisson) / (1.0 + poisson);
      c.law.k_n = young * d * (4.0 + alpha) / (2.0 * std::sqrt(2.0) * (2.0 + 3.0 * alpha));
      c.predicted_poisson = (1.0 - alpha) / (4.0 + alpha);
      c.predicted_young = 2.0 * std::sqrt(2.0) / d * c.law.k_n * (2.0 + 3.0 * alpha) / (4.0 + alpha);
      break;
    case LatticeType::simple_cubic:
      c.law.k_n = young * d;
      alpha = 1.0 / (1.0 + poisson);
      c.predicted_young = c.law.k_n / d;
      c.predicted_poisson = 0.0;
      break;
  }
  const double k_s = alpha * c.law.k_n;
  c.law.k_bend = 0.5 * k_s * d * d;
  c.law.k_twist = c.law.k_bend / (1.0 + poisson);
  return c;
}

}  // namespace numfrac

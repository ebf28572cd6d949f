// Shear-beam calibration: the lattice formulas give back the requested E and nu, the stiffness ratios match
// docs/models/calibration.md, and a nu the lattice cannot represent is an input error naming the key.
#include <gtest/gtest.h>

#include <cmath>

#include "physics/calibration.hpp"

using namespace numfrac;

namespace {

TEST(Calibration, TriangularRoundTrip) {
  for (const double nu : {-0.5, 0.0, 0.2, 0.3, 1.0 / 3.0}) {
    const auto c = calibrate_shear_beam(LatticeType::triangular, 9e9, nu, 0.1, 0.1, "test");
    EXPECT_NEAR(c.predicted_young, 9e9, 1e-12 * 9e9);
    EXPECT_NEAR(c.predicted_poisson, nu, 1e-12);
    // alpha = k_s / k_n = (1 - 3 nu) / (1 + nu) with k_s = 2 k_bend / d^2.
    const double alpha = 2.0 * c.law.k_bend / (0.01 * c.law.k_n);
    EXPECT_NEAR(alpha, (1.0 - 3.0 * nu) / (1.0 + nu), 1e-12);
  }
}

TEST(Calibration, FccRoundTrip) {
  for (const double nu : {-0.2, 0.0, 0.1, 0.25}) {
    const auto c = calibrate_shear_beam(LatticeType::fcc, 1e9, nu, 0.02, 0.0, "test");
    EXPECT_NEAR(c.predicted_young, 1e9, 1e-12 * 1e9);
    EXPECT_NEAR(c.predicted_poisson, nu, 1e-12);
    EXPECT_NEAR(c.law.k_twist, c.law.k_bend / (1.0 + nu), 1e-12 * c.law.k_bend);
  }
  // nu = 0: k_s = k_n, and E = 2 sqrt(2) k_n / d (the Voigt average of C11 = 2 sqrt2 k/l, C12 = 0, C44 = sqrt2 k/l).
  const auto c = calibrate_shear_beam(LatticeType::fcc, 1e9, 0.0, 0.02, 0.0, "test");
  EXPECT_NEAR(c.law.k_n, 1e9 * 0.02 / (2.0 * std::sqrt(2.0)), 1e-12 * c.law.k_n);
}

TEST(Calibration, SimpleCubicShearModulus) {
  const double E = 2e11, nu = 0.3, d = 0.01;
  const auto c = calibrate_shear_beam(LatticeType::simple_cubic, E, nu, d, 0.0, "test");
  EXPECT_NEAR(c.law.k_n / d, E, 1e-12 * E);
  // C44 = k_s / (2 d) equals E / (2 (1 + nu)).
  const double k_s = 2.0 * c.law.k_bend / (d * d);
  EXPECT_NEAR(k_s / (2.0 * d), E / (2.0 * (1.0 + nu)), 1e-12 * E);
}

TEST(Calibration, UnrepresentablePoissonIsAnInputError) {
  try {
    calibrate_shear_beam(LatticeType::fcc, 1e9, 0.3, 0.01, 0.0, "scene.toml: key 'materials.ice.poisson'");
    FAIL() << "nu = 0.3 on FCC accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("materials.ice.poisson"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("1/4"), std::string::npos);
  }
  EXPECT_THROW(calibrate_shear_beam(LatticeType::triangular, 1e9, 0.34, 0.01, 0.01, "x"), InputError);
}

}  // namespace

// Periodic cells (docs/models/periodic.md). The lattice's elastic constants under an imposed homogeneous
// strain with every particle's translation and rotation relaxed, against the lattice formulas
// (docs/models/periodic.md, "Elastic constants"), to 1e-10: the 2D triangular lattice's E and nu (and its
// isotropy: C66 = (C11 - C12) / 2), the FCC lattice's C11, C12, C44. And the simple-shear cell: a sheared
// periodic plate at rest has the lattice's shear modulus to 1e-6.
//
// The constants are central differences of the stress at strains +-e and +-2e combined (Richardson) so that
// the strain's second- and third-order terms cancel: C = (4 C(e) - C(2e)) / 3, C(e) = (s(e) - s(-e)) / 2e.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "scene/elastic_probe.hpp"
#include "support/scenes.hpp"

using namespace numfrac;
using namespace numfrac::testing;

namespace {

// The bond's stiffnesses as the lattice formulas take them: k_n, and k_s the transverse stiffness of the bond
// with its ends' rotations held (12 EI / L^3 for Euler-Bernoulli).
struct Stiffness {
  double kn, ks;
};
template <int D>
Stiffness stiffness_of(const Body<D>& body) {
  const BondStiffness s = body.stiffness_of(0);
  return {s.axial, s.shear};
}

// The stress component (row, col) per unit of the strain pattern `unit` (row-major D x D), Richardson-combined.
template <int D>
double modulus(const Body<D>& body, const std::array<double, D * D>& unit, int row, int col, double thickness,
               double e = 1e-4) {
  auto stress_at = [&](double scale) {
    std::array<double, D * D> strain{};
    for (std::size_t c = 0; c < strain.size(); ++c) strain[c] = scale * unit[c];
    const PeriodicStress<D> s = periodic_stress(body, strain, thickness);
    EXPECT_LT(s.residual, 1e-10) << "not relaxed: " << s.newton_steps << " Newton steps";
    return s.stress[static_cast<std::size_t>(row * D + col)];
  };
  const double c1 = (stress_at(e) - stress_at(-e)) / (2.0 * e);
  const double c2 = (stress_at(2.0 * e) - stress_at(-2.0 * e)) / (4.0 * e);
  return (4.0 * c1 - c2) / 3.0;
}

std::string triangular_cell(const std::string& law, double poisson) {
  // 6 x 4 cells: 0.06 m by 4 sqrt(3) x 0.01 m.
  char box[200];
  std::snprintf(box, sizeof box, "0.06, %.17g", 4.0 * std::sqrt(3.0) * 0.01);
  return "dimension = 2\n" + ice("1.0e9", std::to_string(poisson)) + lattice_table("triangular", "0.01") +
         "thickness = 0.002\n" + box_geometry("0.0, 0.0", box, "periodic = [\"x\", \"y\"]\n") + "[bonding]\nlaw = \"" +
         law + "\"\n" + auto_steps(1) + no_snapshots();
}

void check_triangular(const std::string& law, double poisson) {
  const Scene scene = read_scene_text(triangular_cell(law, poisson), "cell.toml");
  const Body<2> body = build_body<2>(scene);
  ASSERT_EQ(body.particles.n_owned, 48u);
  ASSERT_EQ(body.bonds.size(), 3u * 48u);  // every site has 6 bonds: the cell has no surface
  const double t = scene.lattice.thickness;
  const Stiffness k = stiffness_of(body);
  const double c11 = modulus<2>(body, {1.0, 0.0, 0.0, 0.0}, 0, 0, t);
  const double c12 = modulus<2>(body, {1.0, 0.0, 0.0, 0.0}, 1, 1, t);
  const double c22 = modulus<2>(body, {0.0, 0.0, 0.0, 1.0}, 1, 1, t);
  const double c66 = modulus<2>(body, {0.0, 0.5, 0.5, 0.0}, 0, 1, t);  // engineering shear strain 1
  const double young = (c11 * c11 - c12 * c12) / c11, nu = c12 / c11;
  const double young_formula = 2.0 * std::sqrt(3.0) * k.kn * (k.kn + k.ks) / (t * (3.0 * k.kn + k.ks));
  const double nu_formula = (k.kn - k.ks) / (3.0 * k.kn + k.ks);
  std::printf("2D triangular %s: E %.15g (formula %.15g, %.2e), nu %.15g (formula %.15g, %.2e)\n", law.c_str(), young,
              young_formula, young / young_formula - 1.0, nu, nu_formula, nu - nu_formula);
  EXPECT_NEAR(young, young_formula, 1e-10 * young_formula) << law;
  EXPECT_NEAR(nu, nu_formula, 1e-10 * std::fabs(nu_formula)) << law;
  EXPECT_NEAR(c22, c11, 1e-10 * c11) << law;                // isotropic in the plane
  EXPECT_NEAR(c66, 0.5 * (c11 - c12), 1e-10 * c66) << law;  // G = E / (2 (1 + nu))
  // The material's E, which the calibration gave the bonds (exact for these laws).
  EXPECT_NEAR(young, 1.0e9, 1e-9 * 1.0e9) << law;
  // The relaxation itself: from particles displaced by up to 1e-3 spacings and turned by up to 1e-3 rad, the
  // solver finds the same state and stress.
  Body<2> shaken = body;
  for (std::size_t a = 0; a < shaken.particles.n_owned; ++a) {
    for (int c = 0; c < 2; ++c) shaken.particles.position[a][c] += 1e-5 * hashed_uniform(7 * a + c);
    shaken.particles.orientation[a] = 1e-3 * hashed_uniform(7 * a + 5);
  }
  const double c11_shaken = modulus<2>(shaken, {1.0, 0.0, 0.0, 0.0}, 0, 0, t);
  EXPECT_NEAR(c11_shaken, c11, 1e-10 * c11) << law;
}

TEST(PeriodicElasticity, TriangularShearBeam) { check_triangular("shear_beam", 0.2); }
TEST(PeriodicElasticity, TriangularEulerBernoulli) { check_triangular("euler_bernoulli", 0.1); }
TEST(PeriodicElasticity, TriangularTimoshenko) { check_triangular("timoshenko", 0.25); }

std::string fcc_cell(const std::string& law, double poisson) {
  // 3 x 3 x 3 cubic cells of sqrt(2) x 0.01 m.
  char box[200];
  const double a = 3.0 * std::sqrt(2.0) * 0.01;
  std::snprintf(box, sizeof box, "%.17g, %.17g, %.17g", a, a, a);
  return "dimension = 3\n" + material_table("rock", "2500.0", "3.0e9", std::to_string(poisson)) +
         lattice_table("fcc", "0.01") + box_geometry("0.0, 0.0, 0.0", box, "periodic = [\"x\", \"y\", \"z\"]\n") +
         "[bonding]\nlaw = \"" + law + "\"\n" + auto_steps(1) + no_snapshots();
}

void check_fcc(const std::string& law, double poisson) {
  const Scene scene = read_scene_text(fcc_cell(law, poisson), "cell.toml");
  const Body<3> body = build_body<3>(scene);
  ASSERT_EQ(body.particles.n_owned, 4u * 27u);
  ASSERT_EQ(body.bonds.size(), 6u * 108u);  // 12 bonds per site
  const Stiffness k = stiffness_of(body);
  const double l = scene.lattice.spacing;
  const double c11 = modulus<3>(body, {1, 0, 0, 0, 0, 0, 0, 0, 0}, 0, 0, 1.0);
  const double c12 = modulus<3>(body, {1, 0, 0, 0, 0, 0, 0, 0, 0}, 1, 1, 1.0);
  const double c13 = modulus<3>(body, {1, 0, 0, 0, 0, 0, 0, 0, 0}, 2, 2, 1.0);
  const double c44 = modulus<3>(body, {0, 0.5, 0, 0.5, 0, 0, 0, 0, 0}, 0, 1, 1.0);
  const double c11_formula = std::sqrt(2.0) * (k.kn + k.ks) / l;
  const double c12_formula = (k.kn - k.ks) / (std::sqrt(2.0) * l);
  const double c44_formula = (k.kn + k.ks) / (std::sqrt(2.0) * l);
  std::printf("3D FCC %s: C11 %.15g (%.2e), C12 %.15g (%.2e), C44 %.15g (%.2e)\n", law.c_str(), c11,
              c11 / c11_formula - 1.0, c12, c12 / c12_formula - 1.0, c44, c44 / c44_formula - 1.0);
  EXPECT_NEAR(c11, c11_formula, 1e-10 * c11_formula) << law;
  EXPECT_NEAR(c12, c12_formula, 1e-10 * std::fabs(c12_formula)) << law;
  EXPECT_NEAR(c13, c12_formula, 1e-10 * std::fabs(c12_formula)) << law;
  EXPECT_NEAR(c44, c44_formula, 1e-10 * c44_formula) << law;
  Body<3> shaken = body;
  for (std::size_t a = 0; a < shaken.particles.n_owned; ++a) {
    for (int c = 0; c < 3; ++c) shaken.particles.position[a][c] += 1e-5 * hashed_uniform(7 * a + c);
    const Vec3 phi{{hashed_uniform(7 * a + 4), hashed_uniform(7 * a + 5), hashed_uniform(7 * a + 6)}};
    shaken.particles.orientation[a] = quat_from_rotation_vector(1e-3 * phi);
  }
  const double c44_shaken = modulus<3>(shaken, {0, 0.5, 0, 0.5, 0, 0, 0, 0, 0}, 0, 1, 1.0);
  EXPECT_NEAR(c44_shaken, c44, 1e-10 * c44) << law;
}

TEST(PeriodicElasticity, FccShearBeam) { check_fcc("shear_beam", 0.2); }
TEST(PeriodicElasticity, FccEulerBernoulli) { check_fcc("euler_bernoulli", 0.15); }
TEST(PeriodicElasticity, FccTimoshenko) { check_fcc("timoshenko", 0.2); }

// The shipped example: the cell is sheared to 1e-4 over 10 ms and held; damping brings the discs to rest.
// At rest the cell's shear stress is G gamma, G = E / (2 (1 + nu)) of the lattice formula.
TEST(PeriodicShear, ShearedCellAtRestHasTheLatticeShearModulus) {
  std::ifstream file(std::string(NUMFRAC_SOURCE_DIR) + "/scenes/periodic_shear_2d.toml");
  std::stringstream text;
  text << file.rdbuf();
  TestRun<2> run(text.str());
  Simulation<2>& sim = run.sim;
  sim.set_dt(0.5 * sim.step_bound(true).lanczos);
  const double until = *run.scene.periodic.shear_until, gamma = run.scene.periodic.shear_rate * until;
  while (sim.time() < until + 0.015) sim.step(false);
  sim.step(true);
  // The cell's work on the body is booked as external work: the ledger closes to round-off.
  EXPECT_LT(sim.ledger().relative_imbalance(), 1e-9);
  EXPECT_NEAR(sim.ledger().external_work, sim.ledger().elastic + sim.ledger().damping_dissipated,
              1e-9 * sim.ledger().external_work);
  sim.compute_bond_forces(false);
  const StressTensor<2> stress = sim.cell_stress();
  const Stiffness k = stiffness_of(sim.body());
  const double t = run.scene.lattice.thickness;
  const double young = 2.0 * std::sqrt(3.0) * k.kn * (k.kn + k.ks) / (t * (3.0 * k.kn + k.ks));
  const double nu = (k.kn - k.ks) / (3.0 * k.kn + k.ks);
  const double expected = young / (2.0 * (1.0 + nu)) * gamma;
  std::printf("sheared cell at gamma %.3g: sigma_xy %.12g Pa, G gamma %.12g Pa (%.2e); sigma_xx %.3g, yy %.3g\n", gamma,
              stress[1], expected, stress[1] / expected - 1.0, stress[0], stress[3]);
  EXPECT_NEAR(stress[1], expected, 1e-6 * expected);
  EXPECT_NEAR(stress[2], stress[1], 1e-9 * expected);  // symmetric at rest
  EXPECT_LT(max_speed(sim.particles()), 1e-9);
}

}  // namespace

// Melting and freezing of bonds (docs/models/melting-freezing.md, docs/validation.md, "Glen's flow law"):
//  - the melting rate of a bond is c A E (2 E U / V)^((n-1)/2), and Arrhenius A(T) gives Cuffey & Paterson's
//    2.4e-24 Pa^-3 s^-1 at 0 deg C;
//  - a melted bond freezes stress-free at the geometry of its step, and the ledger (with melted_energy) closes;
//  - Glen test: a sheared layer under a constant shear stress creeps at D = a tau^b with b = 3 +- 0.15 and
//    a = A +- 20 %, at two lattice spacings;
//  - stress relaxation: the layer held at a constant shear strain relaxes as 1/tau^2 - 1/tau_0^2 = 4 G A t
//    (+- 20 %);
//  - temperature from a particle file: each bond's A(T) at the mean of its ends' file temperatures, a strip of
//    two temperature halves creeps in each half at that half's rate (+- 20 %), bad temperatures refused;
//  - bad rheology input: one clear message each.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "io/particle_file.hpp"
#include "support/command.hpp"
#include "support/scenes.hpp"

using namespace numfrac;
using namespace numfrac::testing;

namespace {

constexpr double kA = 2.4e-24;  // Pa^-3 s^-1
constexpr double kYoung = 1.0e9;

std::string rheology(const std::string& more) { return "[materials.ice.rheology]\n" + more; }

// ---------------------------------------------------------------------------------------------------------
// The rate and A(T).

TEST(Melting, RateIsTheLatticeFactorTimesTwoAUOverVTimesESquared) {
  TestRun<2> run(plate_2d(false, 0.0, 0.3, rheology("A = 2.4e-24\nA_scale = 10.0\nlattice_factor = 0.7\n")));
  const Body<2>& body = run.sim.body();
  const double a = 0.1, t = run.scene.lattice.thickness, U = 1e-3;
  // n = 3: lambda = c 2 A (U / (a^2 t)) E^2.
  EXPECT_NEAR(run.sim.melting().rate(body, 0, U), 0.7 * 2.0 * 2.4e-23 * U / (a * a * t) * kYoung * kYoung,
              1e-12 * run.sim.melting().rate(body, 0, U));
  EXPECT_EQ(run.sim.melting().rate(body, 0, 0.0), 0.0);
  // n = 5: lambda = c A E (2 E U / V)^2.
  TestRun<2> five(plate_2d(false, 0.0, 0.3, rheology("A = 1.0e-30\nn = 5\nlattice_factor = 1.0\n")));
  const double s2 = 2.0 * kYoung * U / (a * a * t);
  EXPECT_NEAR(five.sim.melting().rate(five.sim.body(), 0, U), 1e-30 * kYoung * s2 * s2,
              1e-12 * 1e-30 * kYoung * s2 * s2);
}

TEST(Melting, ArrheniusRateFactorOfIce) {
  // Cuffey & Paterson (2010), Table 3.4: 2.4e-24 at 0 deg C, 3.5e-25 at -10, about 3.6e-26 at -30 (Q = 60 kJ/mol).
  EXPECT_NEAR(ice_rate_factor(0.0), 2.4e-24, 0.05e-24);
  EXPECT_NEAR(ice_rate_factor(-10.0), 3.5e-25, 1e-30);
  EXPECT_NEAR(ice_rate_factor(-30.0), 3.7e-26, 0.2e-26);
  // A linear profile: a bond takes the mean of its ends' temperatures.
  TestRun<2> run(plate_2d(false, 0.0, 0.3,
                          rheology("temperature = -20.0\ntemperature_gradient = 20.0\ntemperature_height = 0.0\n"
                                   "lattice_factor = 1.0\n")));
  const Body<2>& body = run.sim.body();
  const Particles<2>& p = body.particles;
  for (std::size_t k = 0; k < body.bonds.size(); k += 7) {
    const double y = 0.5 * (p.initial_position[body.bonds.i[k]][1] + p.initial_position[body.bonds.j[k]][1]);
    const double a = 0.1, t = run.scene.lattice.thickness, U = 1e-3;
    const double expected = ice_rate_factor(-20.0 + 20.0 * y) * 2.0 * U / (a * a * t) * kYoung * kYoung;
    EXPECT_NEAR(run.sim.melting().rate(body, k, U), expected, 1e-9 * expected) << "bond " << k;
  }
}

// A constant temperature (no profile) gives every bond A(T); in 3D the profile's height is z, and a bond whose
// ends' mean temperature lies above 0 deg C takes A(0 deg C) (ice at its melting point).
TEST(Melting, ConstantTemperatureAndAProfileAlongZGiveEachBondItsArrheniusFactor) {
  const double U = 1e-3;
  TestRun<2> flat(plate_2d(false, 0.0, 0.3, rheology("temperature = -15.0\nlattice_factor = 1.0\n")));
  const Body<2>& plate = flat.sim.body();
  const double t = flat.scene.lattice.thickness;
  for (std::size_t k = 0; k < plate.bonds.size(); ++k) {
    const double expected = ice_rate_factor(-15.0) * kYoung * (2.0 * kYoung * U / (0.1 * 0.1 * t));
    EXPECT_NEAR(flat.sim.melting().rate(plate, k, U), expected, 1e-12 * expected) << "bond " << k;
  }
  // -10 deg C at z = 0, 500 K/m: 0 deg C at z = 0.02 m, +10 at the block's top (z = 0.04 m).
  TestRun<3> block(block_3d(false, 0.0,
                            "[materials.rock.rheology]\ntemperature = -10.0\ntemperature_gradient = 500.0\n"
                            "lattice_factor = 1.0\n"));
  const Body<3>& body = block.sim.body();
  const Particles<3>& p = body.particles;
  const double young = block.scene.materials[0].young, a = 0.01;
  int capped = 0, below = 0;
  for (std::size_t k = 0; k < body.bonds.size(); ++k) {
    const double z = 0.5 * (p.initial_position[body.bonds.i[k]][2] + p.initial_position[body.bonds.j[k]][2]);
    const double temperature = -10.0 + 500.0 * z;
    (temperature > 0.0 ? capped : below) += 1;
    const double expected = ice_rate_factor(std::min(temperature, 0.0)) * young * (2.0 * young * U / (a * a * a));
    EXPECT_NEAR(block.sim.melting().rate(body, k, U), expected, 1e-12 * expected) << "bond " << k << " at z " << z;
  }
  EXPECT_GT(capped, 100);
  EXPECT_GT(below, 100);
}

// ---------------------------------------------------------------------------------------------------------
// Freezing: with a rate far above 1/dt every bond melts in the first step and freezes at the state x_0 the
// step's bond pass saw: it then carries no load there. The ledger closes through the melts.

TEST(Melting, MeltedBondFreezesStressFreeAtItsGeometryAndTheLedgerCloses) {
  TestRun<2> run(plate_2d(true, 0.0, 0.3, rheology("A = 1.0e-6\nlattice_factor = 1.0\n")));
  Particles<2>& p = run.sim.particles();
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    p.position[a][0] += 1e-4 * hashed_uniform(3 * a + 1);
    p.position[a][1] += 1e-4 * hashed_uniform(3 * a + 2);
    p.orientation[a] += 1e-3 * hashed_uniform(3 * a + 3);
  }
  const std::vector<Vec2> x0(p.position.begin(), p.position.end());
  const std::vector<double> theta0(p.orientation.begin(), p.orientation.end());
  run.sim.set_dt(0.5 * run.sim.step_bound(true).lanczos);
  run.sim.step(true);
  const Bonds<2>& b = run.sim.bonds();
  EXPECT_EQ(run.sim.bonds_melted(), static_cast<std::int64_t>(b.size()));
  const Body<2>& body = run.sim.body();
  for (std::size_t k = 0; k < b.size(); ++k) {
    const auto i = b.i[k], j = b.j[k];
    ASSERT_TRUE(b.alive[k]);
    EXPECT_EQ(b.rest_length[k], norm(x0[j] - x0[i]));
    const BondResult<2> r = body.with_law_of(k, [&](const auto& law) {
      return law.evaluate(x0[i], x0[j], theta0[i], theta0[j], b.frame_of(k), b.rest_length[k]);
    });
    EXPECT_LT(norm(r.force_j), 1e-9) << "bond " << k;
    EXPECT_LT(std::fabs(r.torque_i) + std::fabs(r.torque_j), 1e-12) << "bond " << k;
  }
  // Every bond melts again in every step (the extreme case): the ledger still closes, to the third-order
  // error of each melt's booking (docs/models/melting-freezing.md, Energy).
  for (int n = 0; n < 400; ++n) run.sim.step(n % 50 == 0);
  run.sim.step(true);
  const EnergyLedger& l = run.sim.ledger();
  EXPECT_GT(l.melted_energy, 0.0);
  EXPECT_LT(l.relative_imbalance(), 1e-5) << "melted " << l.melted_energy << " J, elastic " << l.elastic << " J";
}

// ---------------------------------------------------------------------------------------------------------
// The Glen test: a layer periodic along x, base fixed, the top row force-controlled along x (held in y) under
// the shear traction tau. The shear rate d(gamma)/dt = 2 D is measured from the top row's mean displacement
// over the window [3, 9] / lambda, lambda = A_scale A tau^2 E (the melting time scale).

struct GlenPoint {
  double tau = 0.0, strain_rate = 0.0;  // Pa, D_xy = (d gamma / dt) / 2 (1/s)
  double melted_fraction = 0.0;         // of the external work, melted_energy
  double imbalance = 0.0;               // the ledger's relative imbalance at the end
};

constexpr double kLength = 0.08;    // m, periodic along x
constexpr double kHeight = 0.026;   // m, the layer's thickness (about)
constexpr double kAScale = 4.0e5;   // A_scale
constexpr double kDamping = 2.0e4;  // 1/s
constexpr double k3DCells = 2.0;    // FCC cubic cells of spacing 0.01 m along x and z (3D)

// The groups' regions reach this far along the periodic axes (m): far beyond any layer's length, so that the
// base and top rows are held all along (a region shorter than the layer leaves its far end free).
constexpr double kReach = 1.0e3;

// The layer's scene: 2D triangular, periodic along x (length kLength); 3D FCC, periodic along x and z (2
// cubic cells at spacing 0.01 m), its (010) planes a half cell apart.
template <int D>
std::string glen_scene(double spacing, double tau, double rate, double& h, double& row) {
  const double length = D == 2 ? kLength : k3DCells * 0.01 * std::sqrt(2.0);
  row = D == 2 ? spacing * std::sqrt(3.0) / 2.0 : spacing * std::sqrt(2.0) / 2.0;
  h = std::round(kHeight / row) * row;
  const double force = tau * length * (D == 2 ? spacing : length);
  auto point = [&](double x, double y, double z) {
    return toml_number(x) + ", " + toml_number(y) + (D == 3 ? ", " + toml_number(z) : std::string());
  };
  return "dimension = " + std::to_string(D) +
         "\n[materials.ice]\ndensity = 1000.0\nyoung = 1.0e9\npoisson = " + (D == 2 ? "0.3" : "0.2") +
         "\ndamping = " + toml_number(kDamping) + "\n" +
         rheology("A = 2.4e-24\nA_scale = " + toml_number(kAScale) + "\n") + "[lattice]\ntype = \"" +
         (D == 2 ? "triangular" : "fcc") + "\"\nspacing = " + toml_number(spacing) + "\n" +
         (D == 2 ? "thickness = " + toml_number(spacing) + "\n" : std::string()) +
         "[geometry]\nshape = { type = \"box\", min = [" + point(0.0, 0.0, 0.0) + "], max = [" +
         point(length, h + 0.3 * row, length) + "] }\nperiodic = " + (D == 2 ? "[\"x\"]" : "[\"x\", \"z\"]") + "\n" +
         fixed_group("base", point(-kReach, -1.0, -kReach), point(kReach, 0.3 * row, kReach)) +
         "[groups.top]\nregion = { type = \"box\", min = [" + point(-kReach, h - 0.3 * row, -kReach) + "], max = [" +
         point(kReach, 1.0, kReach) + "] }\nx = { force = { type = \"ramp\", from = 0.0, to = " + toml_number(force) +
         ", start = 0.0, end = " + toml_number(1.0 / rate) + " } }\ny = \"fixed\"\n" +
         (D == 3 ? "z = \"fixed\"\n" : "") + auto_steps(1) + no_snapshots();
}

template <int D>
GlenPoint glen(double spacing, double tau) {
  const double rate = kAScale * kA * tau * tau * kYoung;
  double h = 0.0, row = 0.0;
  TestRun<D> run(glen_scene<D>(spacing, tau, rate, h, row));
  Simulation<D>& sim = run.sim;
  sim.set_dt(0.8 * sim.step_bound(true, false).lanczos);
  std::vector<std::size_t> top;
  for (std::size_t a = 0; a < sim.particles().n_owned; ++a)
    if (sim.particles().initial_position[a][1] > h - 0.3 * row) top.push_back(a);
  const auto steps = static_cast<long>(std::ceil(9.0 / rate / sim.dt()));
  const auto window = static_cast<long>(std::ceil(3.0 / rate / sim.dt()));
  double st = 0, su = 0, stt = 0, stu = 0, count = 0;
  for (long n = 0; n < steps; ++n) {
    sim.step(n + 1 == steps);
    if (n < window || n % 20 != 0) continue;
    double u = 0.0;
    for (const std::size_t a : top) u += sim.particles().position[a][0] - sim.particles().initial_position[a][0];
    u /= static_cast<double>(top.size());
    const double t = sim.time();
    st += t;
    su += u;
    stt += t * t;
    stu += t * u;
    ++count;
  }
  const double slope = (count * stu - st * su) / (count * stt - st * st);
  const EnergyLedger& l = sim.ledger();
  GlenPoint g{tau, 0.5 * slope / h, l.melted_energy / l.external_work, l.relative_imbalance()};
  std::printf(
      "Glen %dD spacing %.4g m, tau %.4g Pa: D = %.5g 1/s = %.4f A tau^3 (%ld steps, %zu particles); melted "
      "energy %.3f of the work, ledger %.2g\n",
      D, spacing, tau, g.strain_rate, g.strain_rate / (kAScale * kA * tau * tau * tau), steps, sim.particles().n_owned,
      g.melted_fraction, g.imbalance);
  return g;
}

// Least squares of log D on log tau: returns {a, b}; a3 = the geometric mean of D / tau^3.
struct GlenFit {
  double a = 0.0, b = 0.0, a3 = 0.0;
};
GlenFit fit(const std::vector<GlenPoint>& points) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0, s3 = 0;
  const double n = static_cast<double>(points.size());
  for (const GlenPoint& g : points) {
    const double x = std::log(g.tau), y = std::log(g.strain_rate);
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
    s3 += y - 3.0 * x;
  }
  GlenFit f;
  f.b = (n * sxy - sx * sy) / (n * sxx - sx * sx);
  f.a = std::exp((sy - f.b * sx) / n);
  f.a3 = std::exp(s3 / n);
  return f;
}

TEST(Glen, ShearedLayerCreepsWithExponentThreeAndRateFactorA2D) {
  const double A = kAScale * kA;
  std::vector<GlenPoint> coarse;
  for (const double tau : {1.0e5, 1.78e5, 3.16e5, 5.62e5, 1.0e6}) coarse.push_back(glen<2>(0.01, tau));
  for (const GlenPoint& g : coarse) {
    EXPECT_LT(g.imbalance, 1e-5) << "tau " << g.tau;
    EXPECT_GT(g.melted_fraction, 0.5) << "tau " << g.tau;  // the work goes mostly into melting, not elasticity
  }
  const GlenFit c = fit(coarse);
  std::printf("Glen 2D spacing 0.01 m: D = %.4g tau^%.4f; at b = 3, a = %.4f A\n", c.a, c.b, c.a3 / A);
  EXPECT_NEAR(c.b, 3.0, 0.15);
  EXPECT_NEAR(c.a3 / A, 1.0, 0.2);
  // Half the spacing, the same layer: the upper half of the decade (the lower costs 8 times as much).
  std::vector<GlenPoint> fine;
  for (const double tau : {3.16e5, 1.0e6}) fine.push_back(glen<2>(0.005, tau));
  const GlenFit f = fit(fine);
  std::printf("Glen 2D spacing 0.005 m: D = %.4g tau^%.4f; at b = 3, a = %.4f A\n", f.a, f.b, f.a3 / A);
  EXPECT_NEAR(f.a3 / A, 1.0, 0.2);
  EXPECT_NEAR(f.a3 / c.a3, 1.0, 0.2);
}

// 3D: the FCC layer, three stresses over the decade at spacing 0.01 m (40 particles), and the upper two at
// 0.00667 m (3 cells across, 126 particles).
TEST(Glen, ShearedLayerCreepsWithExponentThreeAndRateFactorA3D) {
  const double A = kAScale * kA;
  std::vector<GlenPoint> coarse;
  for (const double tau : {1.0e5, 3.16e5, 1.0e6}) coarse.push_back(glen<3>(0.01, tau));
  for (const GlenPoint& g : coarse) EXPECT_LT(g.imbalance, 1e-5) << "tau " << g.tau;
  const GlenFit c = fit(coarse);
  std::printf("Glen 3D spacing 0.01 m: D = %.4g tau^%.4f; at b = 3, a = %.4f A\n", c.a, c.b, c.a3 / A);
  EXPECT_NEAR(c.b, 3.0, 0.15);
  EXPECT_NEAR(c.a3 / A, 1.0, 0.2);
  std::vector<GlenPoint> fine;
  for (const double tau : {3.16e5, 1.0e6}) fine.push_back(glen<3>(0.02 / 3.0, tau));
  const GlenFit f = fit(fine);
  std::printf("Glen 3D spacing 0.00667 m: D = %.4g tau^%.4f; at b = 3, a = %.4f A\n", f.a, f.b, f.a3 / A);
  EXPECT_NEAR(f.a3 / A, 1.0, 0.2);
  EXPECT_NEAR(f.a3 / c.a3, 1.0, 0.2);
}

// ---------------------------------------------------------------------------------------------------------
// Stress relaxation: the layer of the Glen test (2D, spacing 0.01 m, periodic along x), its top row displaced
// along x to a shear strain gamma_0 by a ramp and then held there. In the Maxwell picture the total shear
// strain stays constant, so the elastic strain tau / G turns into creep at Glen's rate 2 D = 2 A tau^3:
// d tau / dt = -2 G A tau^3, i.e. 1 / tau^2 - 1 / tau_0^2 = 4 G A t ((n - 1) 2 G A t for any n). G is the
// layer's own shear modulus, measured on the same layer without a rheology.

constexpr double kRelaxLength = 0.64;     // m: 64 columns, 640 bonds
constexpr int kRelaxSeeds = 16;           // runs of other melting draws, averaged
constexpr double kRelaxRamp = 5e-4;       // s, the ramp to gamma_0
constexpr double kRelaxStrain = 2.6e-3;   // gamma_0: tau_0 about 1 MPa
constexpr double kRelaxThickness = 0.01;  // m, the 2D thickness (the spacing, as the Glen layer's)

std::string relaxation_scene(bool melting, int seed, double& h, double& row) {
  const double spacing = 0.01;
  row = spacing * std::sqrt(3.0) / 2.0;
  h = std::round(kHeight / row) * row;
  return "dimension = 2\n[materials.ice]\ndensity = 1000.0\nyoung = 1.0e9\npoisson = 0.3\ndamping = " +
         toml_number(kDamping) + "\n" +
         (melting
              ? rheology("A = 2.4e-24\nA_scale = " + toml_number(kAScale) + "\nseed = " + std::to_string(seed) + "\n")
              : std::string()) +
         "[lattice]\ntype = \"triangular\"\nspacing = " + toml_number(spacing) +
         "\nthickness = " + toml_number(kRelaxThickness) +
         "\n[geometry]\nshape = { type = \"box\", min = [0.0, 0.0], max = [" + toml_number(kRelaxLength) + ", " +
         toml_number(h + 0.3 * row) + "] }\nperiodic = [\"x\"]\n" +
         fixed_group("base", "-1.0e3, -1.0", "1.0e3, " + toml_number(0.3 * row)) +
         "[groups.top]\nregion = { type = \"box\", min = [-1.0e3, " + toml_number(h - 0.3 * row) +
         "], max = [1.0e3, 1.0] }\nx = { displacement = { type = \"ramp\", from = 0.0, to = " +
         toml_number(kRelaxStrain * h) + ", start = 0.0, end = " + toml_number(kRelaxRamp) + " } }\ny = \"fixed\"\n" +
         auto_steps(1) + no_snapshots();
}

// The shear stress across the layer's mid-plane (Pa): the x-forces of the bonds that cross it, on their lower
// ends, over the plane's area L t.
double mid_plane_shear(const Simulation<2>& sim, double y_mid) {
  const Body<2>& body = sim.body();
  const Particles<2>& p = body.particles;
  const Bonds<2>& b = body.bonds;
  double force = 0.0;
  for (std::size_t k = 0; k < b.size(); ++k) {
    const auto i = b.i[k], j = b.j[k];
    if (!b.alive[k] || (p.position[i][1] - y_mid) * (p.position[j][1] - y_mid) >= 0.0) continue;
    const BondResult<2> r = body.with_law_of(k, [&](const auto& law) {
      return law.evaluate(p.position[i], p.position[j], p.orientation[i], p.orientation[j], b.frame_of(k),
                          b.rest_length[k]);
    });
    // The force on end j is r.force_j, on end i its opposite.
    force += p.position[j][1] < y_mid ? r.force_j[0] : -r.force_j[0];
  }
  return force / (kRelaxLength * kRelaxThickness);
}

// The layer's shear stress: the mean over the planes between its rows.
double layer_shear(const Simulation<2>& sim, double h, double row) {
  double sum = 0.0;
  int planes = 0;
  for (double y = 0.5 * row; y < h; y += row, ++planes) sum += mid_plane_shear(sim, y);
  return sum / planes;
}

TEST(Melting, HeldShearStressRelaxesAsGlensLawPredicts) {
  const double A = kAScale * kA;
  double h = 0.0, row = 0.0;
  // The elastic layer: G = tau / gamma_0 once the ramp is over and the damping has settled it.
  TestRun<2> elastic(relaxation_scene(false, 1, h, row));
  elastic.sim.set_dt(0.8 * elastic.sim.step_bound(true, false).lanczos);
  const double dt = elastic.sim.dt();
  const auto ramp_steps = static_cast<long>(std::ceil(kRelaxRamp / dt));
  for (long n = 0; n < 2 * ramp_steps; ++n) elastic.sim.step(false);
  const double G = layer_shear(elastic.sim, h, row) / kRelaxStrain;
  const double predicted = 4.0 * G * A;  // d(1/tau^2)/dt, 1/(Pa^2 s)
  // The layer with melting, from the end of the ramp on, until 1/tau^2 has grown by a factor 4 (tau halved):
  // about 3 / (predicted tau_0^2), tau_0 = G gamma_0. tau(t) is the mean over kRelaxSeeds melting seeds.
  const double tau_elastic = G * kRelaxStrain;
  const auto hold_steps = static_cast<long>(std::ceil(3.0 / (predicted * tau_elastic * tau_elastic) / dt));
  constexpr long kEvery = 10;
  std::vector<double> tau(static_cast<std::size_t>(hold_steps / kEvery + 1), 0.0);
  std::int64_t melts = 0;
  double worst_ledger = 0.0;
  for (int seed = 1; seed <= kRelaxSeeds; ++seed) {
    TestRun<2> run(relaxation_scene(true, seed, h, row));
    Simulation<2>& sim = run.sim;
    sim.set_dt(dt);
    for (long n = 0; n < ramp_steps; ++n) sim.step(false);
    tau[0] += layer_shear(sim, h, row) / kRelaxSeeds;
    for (long n = 1; n <= hold_steps; ++n) {
      sim.step(n == hold_steps);
      if (n % kEvery == 0) tau[static_cast<std::size_t>(n / kEvery)] += layer_shear(sim, h, row) / kRelaxSeeds;
    }
    melts += sim.bonds_melted();
    worst_ledger = std::max(worst_ledger, sim.ledger().relative_imbalance());
  }
  // Least squares of 1/tau^2 on t over the hold and over each half of it.
  struct Fit {
    double st = 0, sy = 0, stt = 0, sty = 0, n = 0;
    void add(double t, double y) { st += t, sy += y, stt += t * t, sty += t * y, n += 1; }
    double slope() const { return (n * sty - st * sy) / (n * stt - st * st); }
  } whole, first, second;
  for (std::size_t m = 0; m < tau.size(); ++m) {
    const double t = static_cast<double>(m) * kEvery * dt, y = 1.0 / (tau[m] * tau[m]);
    whole.add(t, y);
    (2 * m < tau.size() ? first : second).add(t, y);
  }
  std::printf(
      "relaxation: G = %.4g Pa, tau_0 = %.4g Pa, tau falls to %.3f tau_0 in %.4g s (%ld steps, %d seeds, %lld "
      "melts); d(1/tau^2)/dt = %.4f x 4 G A (first half %.4f, second half %.4f); ledger %.2g\n",
      G, tau[0], tau.back() / tau[0], static_cast<double>(hold_steps) * dt, hold_steps, kRelaxSeeds,
      static_cast<long long>(melts), whole.slope() / predicted, first.slope() / predicted, second.slope() / predicted,
      worst_ledger);
  // The rate: within 20 % of the Maxwell-Glen prediction (the tolerance of the Glen test's calibration).
  EXPECT_NEAR(whole.slope() / predicted, 1.0, 0.2);
  // The shape: 1/tau^2 grows about linearly (n = 3). It speeds up somewhat, by 1.34 from the first half to the
  // second: the bonds' strains start equal, and the spread that the lattice factor c was calibrated in (steady
  // creep) builds up as they melt. A linear (n = 1) relaxation, tau = tau_0 exp(-k t), would give 2 here.
  EXPECT_GT(second.slope() / first.slope(), 0.8);
  EXPECT_LT(second.slope() / first.slope(), 1.6);
  EXPECT_LT(worst_ledger, 1e-5);
}

// ---------------------------------------------------------------------------------------------------------
// Bad input: one clear message each (the command line turns InputError into exit status 2).

// ---------------------------------------------------------------------------------------------------------
// Temperature from a particle file (temperature = "particles"): the particles of a triangular strip (built
// as a lattice, written as a particle file with its bonds and a temperature per particle, read back).

constexpr double kStripLength = 0.2;   // m, 20 columns of spacing 0.01 m
constexpr double kStripHeight = 0.04;  // m, 5 rows
constexpr double kColdC = -10.0, kWarmC = -2.0;

// The strip's particles and bonds, with the temperature temperature_at(x) of each particle (deg C).
template <class TemperatureAt>
ParticleSet strip_set(TemperatureAt&& temperature_at) {
  const Scene lattice = read_scene_text(
      "dimension = 2\n" + ice() + lattice_table("triangular", "0.01") +
          box_geometry("0.0, 0.0", toml_number(kStripLength + 1e-6) + ", " + toml_number(kStripHeight)) +
          auto_steps(1) + no_snapshots(),
      "strip.toml");
  const Body<2> body = build_body<2>(lattice);
  ParticleSet set;
  set.dimension = 2;
  const Particles<2>& p = body.particles;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    set.position.push_back(Vec3{{p.position[a][0], p.position[a][1], 0.0}});
    set.radius.push_back(p.radius[a]);
    set.temperature.push_back(temperature_at(p.position[a][0]));
  }
  for (std::size_t k = 0; k < body.bonds.size(); ++k) set.bonds.push_back({body.bonds.i[k], body.bonds.j[k]});
  return set;
}

std::filesystem::path temperature_dir() {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("numfrac_temperature_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  return dir;
}

// The imported strip: the left column held along x, the right one pulled along x by a force ramped over 1 ms
// to `force`, then held.
std::string strip_scene(const std::string& file, double force, const std::string& rheology_lines) {
  return "dimension = 2\n" + ice("1.0e9", "0.3", "damping = 1.0e4\n" + rheology(rheology_lines)) +
         "[packing]\nfile = \"" + file + "\"\n" +
         "[groups.left]\nregion = { type = \"box\", min = [-1.0, -1.0], max = [0.001, 1.0] }\nx = \"fixed\"\n" +
         "[groups.right]\nregion = { type = \"box\", min = [" + toml_number(kStripLength - 0.001) +
         ", -1.0], max = [1.0, 1.0] }\nx = { force = { type = \"ramp\", from = 0.0, to = " + toml_number(force) +
         ", start = 0.0, end = 0.001 } }\n" + auto_steps(1) + no_snapshots();
}

TEST(Melting, TemperatureFromAParticleFileGivesEachBondTheArrheniusFactorOfItsEndsMean) {
  const std::filesystem::path dir = temperature_dir();
  // A temperature that differs for every particle: -30 deg C at x = 0 up to -1 deg C at the right end.
  const ParticleSet set = strip_set([](double x) { return -30.0 + 29.0 * x / kStripLength; });
  for (const char* name : {"strip.csv", "strip.h5"}) {
    const std::string file = (dir / name).string();
    write_particle_file(file, set, {"ice"});
    std::string scene = strip_scene(file, 0.0, "temperature = \"particles\"\nA_scale = 10.0\nlattice_factor = 1.0\n");
    // The CSV writer puts the bonds beside the particles (strip.bonds.csv); HDF5 keeps them in the one file.
    if (std::string(name) == "strip.csv")
      scene.insert(scene.find("[groups.left]"), "bonds = \"" + (dir / "strip.bonds.csv").string() + "\"\n");
    TestRun<2> run(scene);
    const Body<2>& body = run.sim.body();
    ASSERT_EQ(body.bonds.size(), set.bonds.size()) << name;
    ASSERT_EQ(body.bond_temperature.size(), body.bonds.size()) << name;
    const Particles<2>& p = body.particles;
    const double U = 1e-3, t = run.scene.lattice.thickness;
    for (std::size_t k = 0; k < body.bonds.size(); k += 5) {
      const auto i = body.bonds.i[k], j = body.bonds.j[k];
      const double mean = 0.5 * (set.temperature[static_cast<std::size_t>(p.global_id[i])] +
                                 set.temperature[static_cast<std::size_t>(p.global_id[j])]);
      const double a = p.radius[i] + p.radius[j];
      const double expected = 10.0 * ice_rate_factor(mean) * 2.0 * U / (a * a * t) * kYoung * kYoung;
      EXPECT_NEAR(run.sim.melting().rate(body, k, U), expected, 1e-12 * expected) << name << " bond " << k;
    }
  }
  std::filesystem::remove_all(dir);
}

// The strip's creep: the mean x displacements of its middle column and of its right end, fitted over a window
// after the load is on; the cold half's strain rate is the middle's over the half length, the warm half's that
// of the end less the middle. Both halves carry the same force, and with n = 3 the creep rate of a bond is its
// melting rate times its elastic strain, so each half creeps at a rate proportional to its A(T).
struct StripCreep {
  double left = 0.0, right = 0.0;  // 1/s, the strain rates of the halves x < L/2 and x > L/2
  std::int64_t melts = 0;
  double imbalance = 0.0;
};

StripCreep strip_creep(const std::string& file, double window_start, double window_end) {
  TestRun<2> run(strip_scene(file, 200.0, "temperature = \"particles\"\nA_scale = 4.0e6\nlattice_factor = 1.0\n"));
  Simulation<2>& sim = run.sim;
  sim.set_dt(0.8 * sim.step_bound(true, false).lanczos);
  const Particles<2>& p = sim.particles();
  std::vector<std::size_t> middle, end;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    const double x = p.initial_position[a][0];
    if (std::fabs(x - 0.5 * kStripLength) < 0.006) middle.push_back(a);
    if (x > kStripLength - 0.006) end.push_back(a);
  }
  auto mean_u = [&](const std::vector<std::size_t>& set) {
    double u = 0.0;
    for (const std::size_t a : set) u += p.position[a][0] - p.initial_position[a][0];
    return u / static_cast<double>(set.size());
  };
  const auto steps = static_cast<long>(std::ceil(window_end / sim.dt()));
  double st = 0, sm = 0, se = 0, stt = 0, stm = 0, ste = 0, count = 0;
  for (long n = 0; n < steps; ++n) {
    sim.step(n + 1 == steps);
    if (sim.time() < window_start || n % 10 != 0) continue;
    const double t = sim.time(), um = mean_u(middle), ue = mean_u(end) - um;
    st += t, sm += um, se += ue, stt += t * t, stm += t * um, ste += t * ue, ++count;
  }
  const double denominator = count * stt - st * st;
  StripCreep c;
  c.left = (count * stm - st * sm) / denominator / (0.5 * kStripLength);
  c.right = (count * ste - st * se) / denominator / (0.5 * kStripLength);
  c.melts = sim.bonds_melted();
  c.imbalance = sim.ledger().relative_imbalance();
  return c;
}

TEST(Melting, StripOfTwoTemperatureHalvesCreepsInEachHalfAtItsArrheniusRate) {
  const std::filesystem::path dir = temperature_dir();
  const std::string uniform = (dir / "cold.h5").string(), halves = (dir / "halves.h5").string();
  write_particle_file(uniform, strip_set([](double) { return kColdC; }), {"ice"});
  write_particle_file(halves, strip_set([](double x) { return x < 0.5 * kStripLength ? kColdC : kWarmC; }), {"ice"});
  // The window: after the load ramp (1 ms) and the elastic transient, over about 6 melts per cold bond.
  const double start = 0.01, end = 0.07;
  const StripCreep cold = strip_creep(uniform, start, end);
  const StripCreep split = strip_creep(halves, start, end);
  const double factor = ice_rate_factor(kWarmC) / ice_rate_factor(kColdC);
  std::printf(
      "strip creep: uniform %.1f C: left %.4g 1/s, right %.4g 1/s (%lld melts); halves %.1f / %.1f C: left %.4g "
      "1/s = %.4f x uniform, right %.4g 1/s = %.4f x uniform = %.4f x A(%.0f C)/A(%.0f C) = %.4f (%lld melts); "
      "ledger %.2g, %.2g\n",
      kColdC, cold.left, cold.right, static_cast<long long>(cold.melts), kColdC, kWarmC, split.left,
      split.left / cold.left, split.right, split.right / cold.right, split.right / cold.right / factor, kWarmC, kColdC,
      factor, static_cast<long long>(split.melts), cold.imbalance, split.imbalance);
  ASSERT_GT(cold.left, 0.0);
  ASSERT_GT(cold.right, 0.0);
  // The uniform strip creeps alike in its two halves (the statistics and end effects of the test: 20 %).
  EXPECT_NEAR(cold.right / cold.left, 1.0, 0.2);
  // The cold half of the split strip creeps as the uniform cold strip's; the warm half faster by A(-2)/A(-10)
  // (4.7): each within 20 %.
  EXPECT_NEAR(split.left / cold.left, 1.0, 0.2);
  EXPECT_NEAR(split.right / cold.right / factor, 1.0, 0.2);
  EXPECT_LT(split.imbalance, 1e-5);
  std::filesystem::remove_all(dir);
}

TEST(Melting, BadParticleTemperatureIsOneClearMessage) {
  const std::filesystem::path dir = temperature_dir();
  const std::string key = "materials.ice.rheology.temperature";
  const std::string lines = "temperature = \"particles\"\nlattice_factor = 1.0\n";
  // A file without a temperature column.
  ParticleSet set = strip_set([](double) { return kColdC; });
  ParticleSet plain = set;
  plain.temperature.clear();
  const std::string plain_file = (dir / "plain.h5").string();
  write_particle_file(plain_file, plain, {"ice"});
  expect_refused(strip_scene(plain_file, 0.0, lines), {key + "'", "needs a temperature column", plain_file});
  // Not a number, NaN, above the melting point, at or below absolute zero (CSV: the line; HDF5: the row).
  const std::string csv = (dir / "bad.csv").string();
  for (const std::string& value :
       {std::string("warm"), std::string("nan"), std::string("0.5"), std::string("-273.15")}) {
    ParticleSet bad = set;
    write_particle_file(csv, bad, {"ice"});
    std::ifstream in(csv);
    std::stringstream text;
    text << in.rdbuf();
    std::string body = text.str();
    // The third data row's temperature (the last cell of its line) becomes `value`.
    std::size_t at = body.find('\n', body.find("temperature"));
    for (int row = 0; row < 3; ++row) at = body.find('\n', at + 1);
    const std::size_t cell = body.rfind(',', at) + 1;
    body.replace(cell, at - cell, value);
    std::ofstream(csv) << body;
    expect_refused(strip_scene(csv, 0.0, lines),
                   {csv + ":5: column 'temperature'", "-273.15 < T <= 0", "got '" + value + "'"});
  }
  for (const double value : {std::nan(""), 1.0, -300.0}) {
    ParticleSet bad = set;
    bad.temperature[7] = value;
    const std::string h5 = (dir / "bad.h5").string();
    write_particle_file(h5, bad, {"ice"});
    expect_refused(strip_scene(h5, 0.0, lines), {h5 + ": temperature of row 7", "-273.15 < T <= 0"});
  }
  // A temperature dataset of the wrong length (HDF5).
  {
    ParticleSet short_field = set;
    short_field.temperature.pop_back();
    const std::string h5 = (dir / "short.h5").string();
    write_particle_file(h5, short_field, {"ice"});
    expect_refused(strip_scene(h5, 0.0, lines), {h5 + ": dataset 'temperature' must be one-dimensional with " +
                                                 std::to_string(set.size()) + " entries"});
  }
  // A lattice has no particle file; "particles" with a gradient; a word other than "particles".
  expect_refused(plate_2d(false, 0.0, 0.3, rheology(lines)), {key + "'", "particle file", "no imported [packing]"});
  expect_refused(strip_scene(plain_file, 0.0, lines + "temperature_gradient = 1.0\n"),
                 {"materials.ice.rheology.temperature_gradient'", "not with temperature = \"particles\""});
  expect_refused(strip_scene(plain_file, 0.0, "temperature = \"file\"\nlattice_factor = 1.0\n"),
                 {key + "'", "\"particles\""});
  std::filesystem::remove_all(dir);
}

TEST(Melting, BadRheologyIsOneClearMessage) {
  const std::string key = "materials.ice.rheology";
  expect_refused(plate_2d(false, 0.0, 0.3, rheology("A = -1.0e-24\n")),
                 {"test.toml", key + ".A'", "expected a positive number (Pa^-n s^-1)"});
  expect_refused(plate_2d(false, 0.0, 0.3, rheology("A = 2.4e-24\nn = 0.0\n")), {key + ".n'", "positive"});
  expect_refused(plate_2d(false, 0.0, 0.3, rheology("A = 2.4e-24\nn = -3.0\n")), {key + ".n'", "positive"});
  expect_refused(plate_2d(false, 0.0, 0.3, rheology("n = 3.0\n")), {key + ".A'", "missing"});
  expect_refused(plate_2d(false, 0.0, 0.3, rheology("A = 2.4e-24\ntemperature = -5.0\n")),
                 {key + ".temperature'", "not both"});
  expect_refused(plate_2d(false, 0.0, 0.3, rheology("temperature = 5.0\n")), {key + ".temperature'", "at or below 0"});
  expect_refused(plate_2d(false, 0.0, 0.3, rheology("temperature = -5.0\nn = 4.0\n")), {key + ".n'", "n = 3"});
  expect_refused(plate_2d(false, 0.0, 0.3, rheology("A = 2.4e-24\nspeed = 1.0\n")), {key + ".speed'", "unknown key"});
  expect_refused(plate_2d(false, 0.0, 0.3, rheology("A = 2.4e-24\n") + "[bonding]\nlaw = \"lennard_jones\"\n"),
                 {key + "'", "elastic energy U", "beam law"});
  expect_refused(plate_2d(false, 0.0, 0.3, rheology("A = 2.4e-24\n") + "[bonding]\nloads = \"streamed\"\n"),
                 {key + "'", "stored"});
  expect_refused(
      "dimension = 2\n" + ice("1.0e9", "0.3", rheology("A = 2.4e-24\n")) +
          "[packing]\nradius = { distribution = \"uniform\", min = 0.008, max = 0.012 }\n[geometry]\nshape = { type = "
          "\"box\", min = [0.0, 0.0], max = [0.2, 0.1] }\n" +
          auto_steps(1) + no_snapshots(),
      {key + ".lattice_factor'", "missing", "random packing"});
}

// ---------------------------------------------------------------------------------------------------------
// Bond balance: melting with refreeze_rate lambda_f. A melted bond stays broken and refreezes, stress-free at its
// geometry, at the rate lambda_f; a live bond melts at lambda = c A E (2 E U / V) (n = 3). Each bond is a
// two-state chain, live -> melted with p_m = 1 - exp(-lambda dt) and melted -> live with p_f = 1 - exp(-lambda_f
// dt) per step; in the steady state the melts balance the refreezes, N_live p_m_mean = N_melted p_f, so the
// live fraction is p_f / (p_f + p_m_mean) (lambda_f / (lambda_f + lambda_mean) to O(lambda dt)), p_m_mean the mean
// over the live bonds. The Glen layer (2D, periodic along x, 32 columns) under a constant shear stress tau, with
// lambda_f = 9 c A E tau^2 at each tau: every rate then scales as tau^2 and every strain as tau, so the steady
// creep is self-similar and D grows as tau^n, n = 3, whatever the live fraction.

struct BalancePoint {
  double tau = 0.0, strain_rate = 0.0;          // Pa, D_xy (1/s)
  double live_fraction = 0.0, predicted = 0.0;  // measured over the window; p_f / (p_f + p_m_mean)
  double fraction_sigma = 0.0;                  // its standard deviation (correlated two-state chains)
  double melts = 0.0, melts_expected = 0.0;     // over the window; sum of p_m over the live bonds and steps
  double refreezes = 0.0, refreezes_expected = 0.0;
  double imbalance = 0.0;
};

constexpr double kBalanceLength = 0.32;  // m (2D): 32 columns, 4 rows
constexpr double kBalanceCells = 3.0;    // 3D: FCC cubic cells along x and z (spacing 0.01 m), 5 planes
// lambda_f / (c A E tau^2): a live fraction of about 0.95 (the 2D network loses its rigidity at about 0.7: at
// 9 it flows, held up by the damping alone).
constexpr double kBalanceRatio2D = 30.0;
constexpr double kBalanceRatio3D = 9.0;

template <int D>
BalancePoint bond_balance(double tau) {
  const double A = kAScale * kA;
  const double c = measured_lattice_factor(D == 2 ? LatticeType::triangular : LatticeType::fcc);
  const double lambda0 = c * A * kYoung * tau * tau;  // 1/s, the nominal melting rate
  const double refreeze = (D == 2 ? kBalanceRatio2D : kBalanceRatio3D) * lambda0;
  const double spacing = 0.01;
  const double row = D == 2 ? spacing * std::sqrt(3.0) / 2.0 : spacing * std::sqrt(2.0) / 2.0;
  const double length = D == 2 ? kBalanceLength : kBalanceCells * spacing * std::sqrt(2.0);
  const double h = std::round(kHeight / row) * row;
  const double force = tau * length * (D == 2 ? spacing : length);
  auto point = [&](double x, double y, double z) {
    return toml_number(x) + ", " + toml_number(y) + (D == 3 ? ", " + toml_number(z) : std::string());
  };
  const std::string scene =
      "dimension = " + std::to_string(D) +
      "\n[materials.ice]\ndensity = 1000.0\nyoung = 1.0e9\npoisson = " + (D == 2 ? "0.3" : "0.2") +
      "\ndamping = " + toml_number(kDamping) + "\n" +
      rheology("A = 2.4e-24\nA_scale = " + toml_number(kAScale) + "\nrefreeze_rate = " + toml_number(refreeze) + "\n") +
      "[lattice]\ntype = \"" + (D == 2 ? "triangular" : "fcc") + "\"\nspacing = 0.01\n" +
      (D == 2 ? "thickness = 0.01\n" : "") + "[geometry]\nshape = { type = \"box\", min = [" + point(0.0, 0.0, 0.0) +
      "], max = [" + point(length, h + 0.3 * row, length) +
      "] }\nperiodic = " + (D == 2 ? "[\"x\"]" : "[\"x\", \"z\"]") + "\n" +
      fixed_group("base", point(-kReach, -1.0, -kReach), point(kReach, 0.3 * row, kReach)) +
      "[groups.top]\nregion = { type = \"box\", min = [" + point(-kReach, h - 0.3 * row, -kReach) + "], max = [" +
      point(kReach, 1.0, kReach) + "] }\nx = { force = { type = \"ramp\", from = 0.0, to = " + toml_number(force) +
      ", start = 0.0, end = " + toml_number(1.0 / lambda0) + " } }\ny = \"fixed\"\n" +
      (D == 3 ? "z = \"fixed\"\n" : "") + auto_steps(1) + no_snapshots();
  TestRun<D> run(scene);
  Simulation<D>& sim = run.sim;
  sim.set_dt(0.8 * sim.step_bound(true, false).lanczos);
  const double dt = sim.dt();
  const Particles<D>& p = sim.particles();
  const Body<D>& body = sim.body();
  const Bonds<D>& b = body.bonds;
  std::vector<std::size_t> top;
  auto in_base = [&](std::size_t a) { return p.position[a][1] < 0.3 * row; };  // j may be an image slot
  for (std::size_t a = 0; a < p.n_owned; ++a)
    if (p.initial_position[a][1] > h - 0.3 * row) top.push_back(a);
  // The bonds that can melt: all but those within the fixed base (they carry no load, U = 0).
  std::vector<std::size_t> meltable;
  for (std::size_t k = 0; k < b.size(); ++k)
    if (!in_base(b.i[k]) || !in_base(b.j[k])) meltable.push_back(k);
  const double volume = spacing * spacing * spacing;  // a^2 t (t = a) in 2D, a^3 in 3D
  const double p_f = -std::expm1(-refreeze * dt);
  const auto steps = static_cast<long>(std::ceil(9.0 / lambda0 / dt));
  const auto window = static_cast<long>(std::ceil(3.0 / lambda0 / dt));
  constexpr long kEvery = 10;
  double st = 0, su = 0, stt = 0, stu = 0, count = 0;
  double live_sum = 0, melted_sum = 0, p_m_sum = 0, melts0 = 0, refreezes0 = 0;
  for (long n = 0; n < steps; ++n) {
    sim.step(n + 1 == steps);
    if (n + 1 == window) {
      melts0 = static_cast<double>(sim.melting().melts());
      refreezes0 = static_cast<double>(sim.melting().refreezes());
    }
    if (n + 1 <= window || (n + 1) % kEvery != 0) continue;
    // The state the next step's bond pass sees: each live bond's melting probability from its energy.
    double live = 0, melted = 0, p_m = 0;
    for (const std::size_t k : meltable) {
      if (!b.alive[k]) {
        EXPECT_EQ(body.bond_melted[k], 1) << "bond " << k;
        ++melted;
        continue;
      }
      ++live;
      const double u = body.with_law_of(k, [&](const auto& law) {
        return law
            .evaluate(p.position[b.i[k]], p.position[b.j[k]], p.orientation[b.i[k]], p.orientation[b.j[k]],
                      b.frame_of(k), b.rest_length[k])
            .energy;
      });
      p_m += -std::expm1(-c * A * kYoung * (2.0 * kYoung * u / volume) * dt);
    }
    live_sum += live;
    melted_sum += melted;
    p_m_sum += p_m;
    double u = 0.0;
    for (const std::size_t a : top) u += p.position[a][0] - p.initial_position[a][0];
    u /= static_cast<double>(top.size());
    const double t = sim.time();
    st += t;
    su += u;
    stt += t * t;
    stu += t * u;
    ++count;
  }
  BalancePoint g;
  g.tau = tau;
  g.strain_rate = 0.5 * (count * stu - st * su) / (count * stt - st * st) / h;
  g.live_fraction = live_sum / (live_sum + melted_sum);
  const double p_m_mean = p_m_sum / live_sum;
  g.predicted = p_f / (p_f + p_m_mean);
  // A two-state chain's time mean over T has the variance 2 f (1 - f) / ((lambda_f + lambda) T) per bond.
  const double f = g.predicted, duration = static_cast<double>(steps - window) * dt;
  g.fraction_sigma =
      std::sqrt(2.0 * f * (1.0 - f) / (static_cast<double>(meltable.size()) * (refreeze + p_m_mean / dt) * duration));
  g.melts = static_cast<double>(sim.melting().melts()) - melts0;
  g.melts_expected = p_m_sum * kEvery;
  g.refreezes = static_cast<double>(sim.melting().refreezes()) - refreezes0;
  g.refreezes_expected = melted_sum * p_f * kEvery;
  g.imbalance = sim.ledger().relative_imbalance();
  // Every melt so far either refroze or waits: the marked bonds.
  std::int64_t waiting = 0;
  for (std::size_t k = 0; k < b.size(); ++k) waiting += body.bond_melted[k];
  EXPECT_EQ(sim.melting().melts() - sim.melting().refreezes(), waiting);
  std::printf(
      "Bond balance %dD tau %.4g Pa: live fraction %.4f, predicted %.4f +- %.4f (lambda_mean / lambda_f = %.4f); "
      "melts %.0f (expected %.0f), refreezes %.0f (expected %.0f); D = %.5g 1/s = %.4f A tau^3 (%ld steps, %zu "
      "bonds that melt); ledger %.2g\n",
      D, tau, g.live_fraction, g.predicted, g.fraction_sigma, p_m_mean / p_f, g.melts, g.melts_expected, g.refreezes,
      g.refreezes_expected, g.strain_rate, g.strain_rate / (A * tau * tau * tau), steps, meltable.size(), g.imbalance);
  return g;
}

// Each rate law over the window: the counts within 4 Poisson deviations (and 2 % for the sampling of the energies
// every 10 steps); the steady live fraction within 4 standard deviations of the balance; the ledger closed.
void expect_balance(const BalancePoint& g) {
  EXPECT_NEAR(g.melts, g.melts_expected, 4.0 * std::sqrt(g.melts_expected) + 0.02 * g.melts_expected)
      << "tau " << g.tau;
  EXPECT_NEAR(g.refreezes, g.refreezes_expected, 4.0 * std::sqrt(g.refreezes_expected) + 0.02 * g.refreezes_expected)
      << "tau " << g.tau;
  EXPECT_NEAR(g.live_fraction, g.predicted, 4.0 * g.fraction_sigma) << "tau " << g.tau;
  EXPECT_LT(g.imbalance, 1e-5) << "tau " << g.tau;
}

TEST(Melting, BondBalanceOfMeltingAndRefreezingGivesItsLiveFractionAndGlensExponent2D) {
  std::vector<GlenPoint> points;
  for (const double tau : {2.5e5, 5.0e5}) {
    const BalancePoint g = bond_balance<2>(tau);
    expect_balance(g);
    points.push_back({g.tau, g.strain_rate, 0.0, g.imbalance});
  }
  const GlenFit c = fit(points);
  std::printf("Bond balance 2D: D = %.4g tau^%.4f; at b = 3, a = %.4f A\n", c.a, c.b, c.a3 / (kAScale * kA));
  EXPECT_NEAR(c.b, 3.0, 0.15);
}

TEST(Melting, BondBalanceOfMeltingAndRefreezingGivesItsLiveFractionAndGlensExponent3D) {
  std::vector<GlenPoint> points;
  for (const double tau : {2.5e5, 5.0e5, 1.0e6}) {
    const BalancePoint g = bond_balance<3>(tau);
    expect_balance(g);
    points.push_back({g.tau, g.strain_rate, 0.0, g.imbalance});
  }
  const GlenFit c = fit(points);
  std::printf("Bond balance 3D: D = %.4g tau^%.4f; at b = 3, a = %.4f A\n", c.a, c.b, c.a3 / (kAScale * kA));
  EXPECT_NEAR(c.b, 3.0, 0.15);
}

TEST(Melting, BadRefreezingIsOneClearMessage) {
  const std::string key = "materials.ice.rheology.refreeze_rate";
  expect_refused(plate_2d(false, 0.0, 0.3, rheology("A = 2.4e-24\nrefreeze_rate = 0.0\n")),
                 {"test.toml", key + "'", "positive number (1/s"});
  expect_refused(
      plate_2d(false, 0.0, 0.3,
               rheology("A = 2.4e-24\nrefreeze_rate = 10.0\n") + "[contacts]\nmodel = \"linear\"\nstiffness = 1.0e6\n"),
      {key + "'", "[contacts]"});
  expect_refused(plate_2d(false, 0.0, 0.3,
                          rheology("A = 2.4e-24\nrefreeze_rate = 10.0\n") + "[materials.ice.freezing]\nrate = 10.0\n" +
                              "[contacts]\nmodel = \"linear\"\nstiffness = 1.0e6\n"),
                 {key + "'", "[materials.ice.freezing]", "second bond"});
  expect_refused("dimension = 2\n" + ice("1.0e9", "0.3", rheology("A = 2.4e-24\nrefreeze_rate = 10.0\n")) +
                     rock("[materials.rock.rheology]\nA = 2.4e-24\n") + lattice_table("triangular", "0.1") +
                     "material = \"ice\"\n" + box_geometry("0.0, 0.0", "1.2, 0.7") + auto_steps(1) + no_snapshots(),
                 {"materials.rock.rheology.refreeze_rate'", "missing", "every material with a rheology"});
}

// The command line: a bad rheology exits with status 2 and one message naming the file and key; the two Glen
// scenes are accepted, and a run of one writes the melting columns and closes its ledger.
using numfrac::testing::CommandResult;
using numfrac::testing::run_numfrac;

TEST(Melting, CommandLineRefusesBadRheologyWithStatusTwo) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("numfrac_melting_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const std::string scene = std::string(NUMFRAC_SOURCE_DIR) + "/scenes/glen_shear_2d.toml";
  for (const std::string& set :
       {std::string("materials.ice.rheology.A=-1.0"), std::string("materials.ice.rheology.n=0.0"),
        std::string("bonding.law=lennard_jones")}) {
    const CommandResult r = run_numfrac("check " + scene + " --set " + set);
    EXPECT_EQ(r.status, 2) << set << ": " << r.output;
    EXPECT_NE(r.output.find("numfrac: error: " + scene), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("materials.ice.rheology"), std::string::npos) << r.output;
  }
  for (const char* name : {"glen_shear_2d.toml", "glen_shear_3d.toml"}) {
    const CommandResult r = run_numfrac("check " + std::string(NUMFRAC_SOURCE_DIR) + "/scenes/" + name);
    EXPECT_EQ(r.status, 0) << name << ": " << r.output;
  }
  const CommandResult r = run_numfrac("run " + scene + " --steps 1000 --quiet --out " + dir.string());
  ASSERT_EQ(r.status, 0) << r.output;
  std::ifstream in(dir / "diagnostics.csv");
  std::string header;
  std::getline(in, header);
  EXPECT_NE(header.find(",melted_energy,bonds_melted"), std::string::npos) << header;
  std::ifstream summary_file(dir / "summary.json");
  std::stringstream summary;
  summary << summary_file.rdbuf();
  EXPECT_NE(summary.str().find("\"bonds_melted\""), std::string::npos);
  EXPECT_NE(summary.str().find("\"melted_energy\""), std::string::npos);
  std::filesystem::remove_all(dir);
}

}  // namespace

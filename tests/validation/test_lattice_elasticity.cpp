// Lattice elasticity (docs/models/calibration.md): a FREE sample pulled by equal and opposite
// end forces and damped to static equilibrium has the Young's modulus and Poisson ratio of the lattice formula
// that calibrated its bonds, within the 1-2 % a free sample of 30+ particles allows (surface layers are
// stiffer or softer than the bulk; the periodic 1e-10 check is the calibration's own). Measured (2D plate of
// 41 x 25 rows): E -0.4 to -1.0 %, nu -0.001 to -0.003, both halving when the plate is doubled (80 x 49 rows:
// -0.2 to -0.5 %), so a surface effect ~ 1 / rows.
//
// Strains: least-squares fit of the displacement field u = u0 + grad(u) (x - xbar) of the particles away from
// the loaded ends and the free edges. Stress: total end force over the cross-section that a lattice of
// central springs carries EXACTLY under a uniform strain, so that the Lennard-Jones (central) cases are a
// control of the measurement itself:
//   2D: height = rows * row spacing (the distance between the outer rows plus one row spacing), times
//       lattice.thickness;
//   3D FCC [100]: bonds crossing a (100) plane of an n x n-cell section number 8 n^2 + 4 n, and a periodic
//       lattice has 8 / a^2 of them per area, so A = (n a)^2 + n a^2 / 2 (a = cubic cell = sqrt 2 spacing).
// In 3D the bar's edges are not in equilibrium under a uniform strain even with central forces, so the 3D cases
// carry a measured surface tolerance.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>

#include "scene/elastic_probe.hpp"
#include "support/scenes.hpp"

using namespace numfrac;
using namespace numfrac::testing;

namespace {

// Least-squares affine fit of the displacement of the particles inside [lo, hi]: grad[c][k] = du_c / dx_k.
template <int D>
std::array<std::array<double, D>, D> displacement_gradient(const Particles<D>& p, const Vec<D>& lo, const Vec<D>& hi,
                                                           std::size_t* used) {
  std::vector<std::size_t> chosen;
  Vec<D> mean{};
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    bool inside = true;
    for (int k = 0; k < D; ++k)
      inside = inside && p.initial_position[a][k] >= lo[k] && p.initial_position[a][k] <= hi[k];
    if (!inside) continue;
    chosen.push_back(a);
    mean += p.initial_position[a];
  }
  *used = chosen.size();
  mean *= 1.0 / static_cast<double>(chosen.size());
  // Normal equations in centred coordinates: the constant term decouples, leaving M g_c = b_c per component.
  std::array<std::array<double, D>, D> M{};
  std::array<std::array<double, D>, D> b{};  // b[c][k] = sum u_c dx_k
  for (const std::size_t a : chosen) {
    const Vec<D> dx = p.initial_position[a] - mean;
    const Vec<D> u = p.position[a] - p.initial_position[a];
    for (int k = 0; k < D; ++k) {
      for (int l = 0; l < D; ++l) M[k][l] += dx[k] * dx[l];
      for (int c = 0; c < D; ++c) b[c][k] += u[c] * dx[k];
    }
  }
  // Gauss-Jordan on the small symmetric positive-definite M, all right-hand sides at once.
  for (int k = 0; k < D; ++k) {
    const double pivot = M[k][k];
    for (int l = 0; l < D; ++l) M[k][l] /= pivot;
    for (int c = 0; c < D; ++c) b[c][k] /= pivot;
    for (int r = 0; r < D; ++r) {
      if (r == k) continue;
      const double f = M[r][k];
      for (int l = 0; l < D; ++l) M[r][l] -= f * M[k][l];
      for (int c = 0; c < D; ++c) b[c][r] -= f * b[c][k];
    }
  }
  return b;
}

struct Measured {
  double young = 0.0, poisson = 0.0;
  long steps = 0;
  std::size_t fitted = 0;
};

// Steps the damped, end-loaded sample until the fitted strains stop changing (1e-7 of the axial strain over
// a block), then returns E = stress / eps_xx and nu = -eps_yy / eps_xx (3D: the mean of eps_yy and eps_zz).
template <int D>
Measured relax_and_measure(TestRun<D>& run, double stress, const Vec<D>& lo, const Vec<D>& hi, long max_steps,
                           double settle = 1e-7) {
  const StepBound bound = run.sim.step_bound(true);
  run.sim.set_dt(0.9 * bound.lanczos);
  Measured m;
  double previous_xx = 0.0, previous_lateral = 0.0;
  const long block = 500;
  for (long n = 0; n < max_steps; n += block) {
    for (long k = 0; k < block; ++k) run.sim.step(false);
    m.steps = n + block;
    const auto g = displacement_gradient(run.sim.particles(), lo, hi, &m.fitted);
    double lateral = 0.0;
    for (int k = 1; k < D; ++k) lateral += g[k][k] / (D - 1);
    const double xx = g[0][0];
    const bool settled = std::fabs(xx - previous_xx) < settle * std::fabs(xx) &&
                         std::fabs(lateral - previous_lateral) < settle * std::fabs(xx);
    previous_xx = xx;
    previous_lateral = lateral;
    m.young = stress / xx;
    m.poisson = -lateral / xx;
    if (settled) return m;
  }
  ADD_FAILURE() << "not at static equilibrium after " << max_steps << " steps";
  return m;
}

// 2D: a free triangular plate of `columns` spacings by `row_gaps` row spacings (row_gaps even, so that the plate
// is mirror-symmetric in both axes and the end loads exert no torque), pulled by +-F on its two end columns.
struct Plate {
  double spacing = 0.01, density = 1000.0, young = 1.0e9, strain = 1e-6;
  int columns = 40, row_gaps = 24;
  double row() const { return spacing * std::sqrt(3.0) / 2.0; }
  double length() const { return columns * spacing; }
  double height() const { return (row_gaps + 1) * row(); }              // outer rows' distance plus one row spacing
  double force() const { return strain * young * height() * spacing; }  // thickness = spacing (the default)
  // Mass-proportional damping near the slowest loaded mode, the plate's first axial mode pi c / L.
  double damping() const { return M_PI * std::sqrt(young / density) / length(); }

  std::string toml(double poisson, const std::string& bonding) const {
    const double d = spacing, L = length(), top = row_gaps * row() + 1e-3 * d;
    std::ostringstream s;
    s << "dimension = 2\n[materials.solid]\ndensity = " << toml_number(density) << "\nyoung = " << toml_number(young)
      << "\npoisson = " << toml_number(poisson) << "\ndamping = " << toml_number(damping())
      << "\n[lattice]\ntype = \"triangular\"\nspacing = " << toml_number(d)
      << "\n[geometry]\nshape = { type = \"box\", min = [0.0, 0.0], max = [" << toml_number(L + 1e-3 * d) << ", "
      << toml_number(top) << "] }\n[bonding]\n"
      << bonding
      // Each end column: the row ends at x = 0 and x = d/2 (and their mirror images).
      << "\n[groups.pull_left]\nregion = { type = \"box\", min = [-1.0, -1.0], max = [" << toml_number(0.75 * d)
      << ", 1.0] }\nforce = [" << toml_number(-force())
      << ", 0.0]\n[groups.pull_right]\nregion = { type = \"box\", min = [" << toml_number(L - 0.75 * d)
      << ", -1.0], max = [1.0, 1.0] }\nforce = [" << toml_number(force())
      << ", 0.0]\n[time]\ndt = \"auto\"\nsteps = 1\n[output]\nsnapshots = false\n";
    return s.str();
  }
};

void check_plate(const std::string& label, double poisson, const std::string& bonding, double tolerance_young,
                 double tolerance_poisson) {
  const Plate plate;
  TestRun<2> run(plate.toml(poisson, bonding));
  const BondCalibration& c = run.sim.body().calibration[0];
  // Central region: the middle half of the length (Saint-Venant end zones) and all but 3 rows at each edge.
  const double d = plate.spacing;
  const Vec2 lo{{0.25 * plate.length() - 1e-6, 3 * plate.row() - 1e-6}};
  const Vec2 hi{{0.75 * plate.length() + 1e-6, (plate.row_gaps - 3) * plate.row() + 1e-6}};
  const Measured m = relax_and_measure(run, plate.force() / (plate.height() * d), lo, hi, 40000);
  std::printf(
      "2D %-16s %zu particles, alpha %.4f: E %.5g Pa (lattice %.5g, %+.3f %%), nu %.4f (lattice %.4f); "
      "%ld steps, %zu fitted\n",
      label.c_str(), run.sim.particles().n_owned, c.alpha, m.young, c.predicted_young,
      100.0 * (m.young / c.predicted_young - 1.0), m.poisson, c.predicted_poisson, m.steps, m.fitted);
  EXPECT_NEAR(m.young, c.predicted_young, tolerance_young * c.predicted_young) << label;
  EXPECT_NEAR(m.poisson, c.predicted_poisson, tolerance_poisson) << label;
}

TEST(LatticeElasticity, TriangularShearBeam) {
  check_plate("shear_beam", 0.2, "law = \"shear_beam\"", 0.02, 0.02 * 0.2);
}

TEST(LatticeElasticity, TriangularEulerBernoulli) {
  // The section is sized so that the lattice gives nu = 0.1 (alpha = 0.636).
  check_plate("euler_bernoulli", 0.1, "law = \"euler_bernoulli\"", 0.02, 0.01);
}

TEST(LatticeElasticity, TriangularTimoshenko) {
  check_plate("timoshenko", 0.25, "law = \"timoshenko\"", 0.02, 0.02 * 0.25);
}

// Central springs: a uniform strain is an exact equilibrium of the free plate (the diagonal bonds carry no
// force at nu = 1/3), so this checks the measurement itself, to the potential's anharmonicity (10.5 x strain).
TEST(LatticeElasticity, TriangularLennardJonesControl) {
  check_plate("lennard_jones", 0.2, "law = \"lennard_jones\"", 1e-4, 1e-4);
}

// 3D: a free FCC bar of 2n x n x n cubic cells pulled by +-F on its two (100) end faces. A bar, not an n^3 cube:
// in a cube the middle half of the length lies within the end zones, a quarter of the width from the loaded
// faces (8^3 cube, shear beam: E_100 +2.7 %, nu_100 -0.009, against -0.8 % and +0.005 for the 16 x 8 x 8 bar).
struct Bar {
  double spacing = 0.01, density = 1000.0, young = 1.0e9, strain = 1e-6;
  int cells = 8, cells_long = 16;
  double edge() const { return spacing * std::sqrt(2.0); }  // cubic cell a
  double length() const { return cells_long * edge(); }
  double width() const { return cells * edge(); }
  double area() const { return width() * width() + cells * edge() * edge() / 2.0; }  // see the file comment
  double damping() const { return M_PI * std::sqrt(young / density) / length(); }

  std::string toml(double poisson, const std::string& bonding, double force) const {
    const double a = edge(), L = length() + 1e-3 * spacing, W = width() + 1e-3 * spacing;
    std::ostringstream s;
    s << "dimension = 3\n[materials.solid]\ndensity = " << toml_number(density) << "\nyoung = " << toml_number(young)
      << "\npoisson = " << toml_number(poisson) << "\ndamping = " << toml_number(damping())
      << "\n[lattice]\ntype = \"fcc\"\nspacing = " << toml_number(spacing)
      << "\n[geometry]\nshape = { type = \"box\", min = [0.0, 0.0, 0.0], max = [" << toml_number(L) << ", "
      << toml_number(W) << ", " << toml_number(W) << "] }\n[bonding]\n"
      << bonding << "\n[groups.pull_left]\nregion = { type = \"box\", min = [-1.0, -1.0, -1.0], max = ["
      << toml_number(0.25 * a) << ", 1.0, 1.0] }\nforce = [" << toml_number(-force)
      << ", 0.0, 0.0]\n[groups.pull_right]\nregion = { type = \"box\", min = [" << toml_number(length() - 0.25 * a)
      << ", -1.0, -1.0], max = [1.0, 1.0, 1.0] }\nforce = [" << toml_number(force)
      << ", 0.0, 0.0]\n[time]\ndt = \"auto\"\nsteps = 1\n[output]\nsnapshots = false\n";
    return s.str();
  }
};

struct CubicReference {
  double young_100, poisson_100;
};

// E and nu along [100] of the FCC lattice (docs/models/calibration.md): C11 = sqrt2 (kn + ks) / l,
// C12 = (kn - ks) / (sqrt2 l), E_100 = (C11 - C12)(C11 + 2 C12) / (C11 + C12), nu_100 = C12 / (C11 + C12).
CubicReference fcc_100(const BondCalibration& c, double spacing) {
  const double kn = c.type.beam.k_n, ks = c.alpha * kn, l = spacing;
  const double c11 = std::sqrt(2.0) * (kn + ks) / l, c12 = (kn - ks) / (std::sqrt(2.0) * l);
  return {(c11 - c12) * (c11 + 2.0 * c12) / (c11 + c12), (kn - ks) / (3.0 * kn + ks)};
}

void check_bar(const std::string& label, double poisson, const std::string& bonding, double tolerance_young,
               double tolerance_poisson) {
  const Bar bar;
  const double force = bar.strain * bar.young * bar.area();  // strain ~ 1e-6: linear response
  TestRun<3> run(bar.toml(poisson, bonding, force));
  const BondCalibration& c = run.sim.body().calibration[0];
  const CubicReference ref = fcc_100(c, bar.spacing);
  // Central region: the middle half of the length, and all but 3 (100) planes (1.5 a) at each side face.
  const double a = bar.edge(), L = bar.length(), W = bar.width();
  const Vec3 lo{{0.25 * L - 1e-6, 1.5 * a - 1e-6, 1.5 * a - 1e-6}};
  const Vec3 hi{{0.75 * L + 1e-6, W - 1.5 * a + 1e-6, W - 1.5 * a + 1e-6}};
  const Measured m = relax_and_measure(run, force / bar.area(), lo, hi, 20000);
  std::printf(
      "3D FCC [100] %-10s %zu particles, alpha %.4f: E_100 %.5g Pa (lattice %.5g, %+.3f %%), nu_100 %.4f "
      "(lattice %.4f); isotropic-average E %.5g, nu %.4f; %ld steps, %zu fitted\n",
      label.c_str(), run.sim.particles().n_owned, c.alpha, m.young, ref.young_100,
      100.0 * (m.young / ref.young_100 - 1.0), m.poisson, ref.poisson_100, c.predicted_young, c.predicted_poisson,
      m.steps, m.fitted);
  EXPECT_NEAR(m.young, ref.young_100, tolerance_young * ref.young_100) << label;
  EXPECT_NEAR(m.poisson, ref.poisson_100, tolerance_poisson) << label;
}

// Measured: E_100 -0.78 %, nu_100 +0.0048 (12-cell section: -0.55 %, +0.0039).
TEST(LatticeElasticity, FccShearBeam100) { check_bar("shear_beam", 0.2, "law = \"shear_beam\"", 0.02, 0.01); }

// Central springs (nu_100 = 1/3): here the surface effect is larger, E_100 -2.4 %, nu_100 +0.012 (12-cell
// section: -1.5 %, +0.009), from the bar's edges, whose sites a uniform strain leaves out of balance.
TEST(LatticeElasticity, FccLennardJones100) { check_bar("lennard_jones", 0.2, "law = \"lennard_jones\"", 0.035, 0.02); }

// Random dense packings (docs/models/random-packing.md): a free block pulled by end forces, solved statically
// (conjugate gradients on the linearised bond forces; the damped dynamics of the lattice cases gives the same
// E and nu to 3 digits but needs ~1e5 steps). The bonds are calibrated by the affine estimate
// (docs/models/random-packing.md), which a relaxed random network does not reach: the measured
// E and nu are reported against it, and asserted within bands around the measured values. The stress is the end
// force over the nominal box section; the strain is fitted away from the ends and the free faces.
struct RandomBlock {
  int dim = 2;
  double radius_min = 0.0008, radius_max = 0.0012, density = 2000.0, young = 1.0e9, strain = 1e-6;
  double length = 0.096, height = 0.048, thickness = 0.002;  // 2D: thickness = the mean diameter
  double section() const { return dim == 2 ? height * thickness : height * height; }
  double force() const { return strain * young * section(); }
  double damping() const { return M_PI * std::sqrt(young / (0.7 * density)) / length; }

  std::string toml(double poisson, const std::string& bonding) const {
    std::ostringstream s;
    // A TOML array of the first `dim` of x, y, zz (built by appending: GCC 12 warns falsely on "[" + s).
    auto v = [&](double x, double y, double zz) {
      std::string text = "[";
      text += toml_number(x);
      text += ", ";
      text += toml_number(y);
      if (dim == 3) {
        text += ", ";
        text += toml_number(zz);
      }
      return text += "]";
    };
    s << "dimension = " << dim << "\n[materials.solid]\ndensity = " << toml_number(density)
      << "\nyoung = " << toml_number(young) << "\npoisson = " << toml_number(poisson)
      << "\ndamping = " << toml_number(damping())
      << "\n[packing]\nradius = { distribution = \"uniform\", min = " << toml_number(radius_min)
      << ", max = " << toml_number(radius_max) << " }\nseed = 5\n"
      << (dim == 2 ? "thickness = " + toml_number(thickness) + "\n" : "")
      << "[geometry]\nshape = { type = \"box\", min = " << v(0, 0, 0) << ", max = " << v(length, height, height)
      << " }\n[bonding]\n"
      << bonding << "\n[groups.pull_left]\nregion = { type = \"box\", min = " << v(-1, -1, -1)
      << ", max = " << v(0.003, 1, 1) << " }\nforce = " << v(-force(), 0, 0)
      << "\n[groups.pull_right]\nregion = { type = \"box\", min = " << v(length - 0.003, -1, -1)
      << ", max = " << v(1, 1, 1) << " }\nforce = " << v(force(), 0, 0)
      << "\n[time]\ndt = \"auto\"\nsteps = 1\n[output]\nsnapshots = false\n";
    return s.str();
  }
};

template <int D>
void check_random(double poisson, const std::string& bonding, double young_lo, double young_hi, double poisson_lo,
                  double poisson_hi, const std::string& calibration = "affine") {
  RandomBlock block;
  block.dim = D;
  if (D == 3) {
    block.length = 0.048;
    block.height = 0.024;
  }
  // NUMFRAC_RANDOM_BLOCK_SCALE=2 doubles the block's edges (the size study in docs/models/random-packing.md).
  const double scale =
      std::getenv("NUMFRAC_RANDOM_BLOCK_SCALE") ? std::atof(std::getenv("NUMFRAC_RANDOM_BLOCK_SCALE")) : 1.0;
  block.length *= scale;
  block.height *= scale;
  TestRun<D> run(block.toml(poisson, bonding), {"packing.calibration=\"" + calibration + "\""});
  const PackingReport& r = *run.sim.body().packing;
  // The ratios are against E as the material gives it; with "affine" the bonds give it in the affine estimate.
  const double reference = calibration == "affine" ? r.affine_young : block.young;
  const double margin = 0.004;  // two mean diameters off the free faces
  Vec<D> lo, hi;
  lo[0] = 0.25 * block.length;
  hi[0] = 0.75 * block.length;
  for (int k = 1; k < D; ++k) {
    lo[k] = margin;
    hi[k] = block.height - margin;
  }
  const ElasticProbe probe = probe_elasticity(run.sim.body(), block.force(), block.section(), 0.003, margin);
  Measured m;
  m.young = probe.young;
  m.poisson = probe.poisson;
  m.steps = probe.iterations;
  m.fitted = probe.fitted;
  std::printf(
      "%dD random, %s calibration, %s: %zu particles, fraction %.4f, bulk coordination %.3f: E %.5g Pa = %.3f x "
      "the calibration's, nu %.4f (target %.3f); %ld CG iterations, %zu fitted\n",
      D, calibration.c_str(), bonding.c_str(), run.sim.particles().n_owned, r.packing_fraction,
      r.mean_coordination_interior, m.young, m.young / reference, m.poisson, poisson, m.steps, m.fitted);
  if (r.measured)
    std::printf("  sample %zu particles: affine bonds E %.4g nu %.4f; rotation x %.4f, stiffness x %.4f (%d solves)\n",
                r.sample_particles, r.sample_young_affine, r.sample_poisson_affine, r.rotation_factor,
                r.stiffness_factor, r.sample_probes);
  EXPECT_GE(m.young / reference, young_lo);
  EXPECT_LE(m.young / reference, young_hi);
  EXPECT_GE(m.poisson, poisson_lo);
  EXPECT_LE(m.poisson, poisson_hi);
}

// Measured (shear beams, nu = 0.2 targeted, radii uniform in 0.8..1.2 mm, cutoff 1.02), block edges x1, x1.5, x2:
//   2D (1200, 2727, 4758 discs):     E / affine 0.796, 0.826, 0.774;  nu 0.235, 0.241, 0.247
//   3D (4028, 13407, 31832 spheres): E / affine 0.695, 0.698, 0.714;  nu 0.220, 0.227, 0.231
// so the relaxed network is about 20 % (2D) and 29 % (3D) softer than the affine estimate and its nu rises by
// 0.03-0.05: the bands below hold the shipped size's values with room for round-off and platform differences.
TEST(RandomPackingElasticity, Dense2DShearBeam) {
  check_random<2>(0.2, "law = \"shear_beam\"", 0.74, 0.86, 0.215, 0.26);
}

TEST(RandomPackingElasticity, Dense3DShearBeam) {
  check_random<3>(0.2, "law = \"shear_beam\"", 0.66, 0.75, 0.20, 0.245);
}

// calibration = "measured": the bonds are corrected on a sample block of another seed; this block (seed 5)
// then has the material's E within 4 % and nu within 0.015: what carries over from one packing to another.
TEST(RandomPackingElasticity, MeasuredCalibration2D) {
  check_random<2>(0.2, "law = \"shear_beam\"", 0.96, 1.04, 0.185, 0.215, "measured");
}

TEST(RandomPackingElasticity, MeasuredCalibration3D) {
  check_random<3>(0.2, "law = \"shear_beam\"", 0.96, 1.04, 0.185, 0.215, "measured");
}

TEST(RandomPackingElasticity, MeasuredCalibration3DEulerBernoulli) {
  check_random<3>(0.15, "law = \"euler_bernoulli\"", 0.96, 1.04, 0.135, 0.165, "measured");
}

}  // namespace

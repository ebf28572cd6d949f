// Random packings (docs/models/random-packing.md): packing fraction and coordination of dense and loose
// packings in 2D and 3D within stated ranges, no overlap beyond the tolerance (seams of repeated tiles
// included), reproducibility with a seed and across thread counts, the size distributions, per-particle
// factors, and the particle-file round trip with its errors.
#include <gtest/gtest.h>
#include <omp.h>

#include <unistd.h>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "io/particle_file.hpp"
#include "run/run_loop.hpp"
#include "support/scenes.hpp"

using namespace numfrac;

namespace {

// The material of the packings: "[materials.grain]", 2000 kg/m^3, E = 1 GPa, nu = 0.2.
std::string grain(const std::string& more = "") {
  return numfrac::testing::material_table("grain", "2000.0", "1.0e9", "0.2", more);
}

// A box of `n` x `n/2` (x n/2 in 3D) mean diameters of particles with radii uniform in [0.8, 1.2] mm.
std::string packing_scene(int dim, double length_diameters, const std::string& packing_extra = "",
                          const std::string& material_extra = "") {
  const double d = 2e-3, L = length_diameters * d, H = 0.5 * L;
  std::ostringstream s;
  s << "dimension = " << dim << "\n"
    << grain(material_extra)
    << "\n[packing]\nradius = { distribution = \"uniform\", min = 0.0008, max = 0.0012 }\nseed = 3\n"
    << packing_extra << "\n[geometry]\nshape = { type = \"box\", min = [0.0, 0.0" << (dim == 3 ? ", 0.0" : "")
    << "], max = [" << L << ", " << H << (dim == 3 ? ", " + std::to_string(H) : std::string()) << "] }\n"
    << numfrac::testing::auto_steps(1) << numfrac::testing::no_snapshots();
  return s.str();
}

template <int D>
bool same(const Vec<D>& a, const Vec<D>& b) {
  for (int k = 0; k < D; ++k)
    if (a[k] != b[k]) return false;
  return true;
}

template <int D>
Body<D> build(const std::string& toml, const std::vector<std::string>& overrides = {}) {
  const Scene scene = read_scene_text(toml, "packing.toml", overrides);
  return build_body<D>(scene);
}

// Largest overlap / (r_i + r_j) over every pair of the body (not only the bonded ones).
template <int D>
double largest_overlap(const Particles<D>& p) {
  std::vector<Vec3> x(p.n_owned);
  for (std::size_t a = 0; a < p.n_owned; ++a)
    for (int k = 0; k < D; ++k) x[a][k] = p.position[a][k];
  const std::vector<double> r(p.radius.begin(), p.radius.begin() + static_cast<std::ptrdiff_t>(p.n_owned));
  double worst = 0.0;
  for (const auto& [a, b] : proximity_pairs(x, r, 1.0)) {
    const double contact = r[a] + r[b];
    worst = std::max(worst, (contact - norm(x[b] - x[a])) / contact);
  }
  return worst;
}

template <int D>
void expect_packing(const Body<D>& body, double fraction_lo, double fraction_hi, double z_lo, double z_hi,
                    double tolerance) {
  ASSERT_TRUE(body.packing);
  const PackingReport& r = *body.packing;
  std::printf(
      "%dD: %zu particles, fraction %.4f (tile %.4f), bulk coordination %.3f (%zu bulk particles), overall %.3f, "
      "largest overlap %.4f %%, removed %zu + %zu, %ld sweeps, %.2f s\n",
      D, body.particles.n_owned, r.packing_fraction, r.periodic_fraction, r.mean_coordination_interior,
      r.interior_particles, r.mean_coordination, 100.0 * r.max_overlap, r.removed_diluted, r.removed_unconnected,
      r.sweeps, r.generation_seconds);
  EXPECT_GE(r.packing_fraction, fraction_lo);
  EXPECT_LE(r.packing_fraction, fraction_hi);
  EXPECT_GE(r.mean_coordination_interior, z_lo);
  EXPECT_LE(r.mean_coordination_interior, z_hi);
  EXPECT_GT(r.interior_particles, 100u);
  EXPECT_LE(largest_overlap(body.particles), tolerance * (1.0 + 1e-9));
}

}  // namespace

// Ranges: random close packing of moderately polydisperse discs ~0.84 and spheres ~0.64 (O'Hern et al. 2003),
// a quickly jammed state a little below; isostatic coordination 2D (4, 6) plus near neighbours within 2 %.
TEST(Packing, Dense2D) {
  const Body<2> body = build<2>(packing_scene(2, 50));
  expect_packing(body, 0.80, 0.86, 4.0, 5.5, 0.005);
}

TEST(Packing, Dense3D) {
  const Body<3> body = build<3>(packing_scene(3, 24));
  expect_packing(body, 0.60, 0.66, 6.0, 8.0, 0.005);
}

TEST(Packing, Loose2DHitsItsTarget) {
  const Body<2> body = build<2>(packing_scene(2, 50, "mode = \"loose\"\npacking_fraction = 0.7\n"));
  expect_packing(body, 0.69, 0.71, 2.0, 5.0, 0.005);
  EXPECT_GT(body.packing->removed_diluted, 0u);
}

TEST(Packing, Loose3DHitsItsTarget) {
  const Body<3> body = build<3>(packing_scene(3, 24, "mode = \"loose\"\npacking_fraction = 0.5\n"));
  expect_packing(body, 0.49, 0.51, 3.0, 7.0, 0.005);
}

// A "loose" target above the jammed fraction cannot be made by dilution, and says so.
TEST(Packing, LooseAboveJammingIsAnError) {
  try {
    build<3>(packing_scene(3, 16, "mode = \"loose\"\npacking_fraction = 0.75\n"));
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("packing.packing_fraction"), std::string::npos) << e.what();
  }
}

TEST(Packing, ReproducibleWithASeedAndAnyThreadCount) {
  const std::string toml = packing_scene(3, 14);
  omp_set_num_threads(1);
  const Body<3> one = build<3>(toml);
  omp_set_num_threads(2);
  const Body<3> two = build<3>(toml);
  const Body<3> other = build<3>(toml, {"packing.seed=4"});
  omp_set_num_threads(1);
  ASSERT_EQ(one.particles.n_owned, two.particles.n_owned);
  for (std::size_t a = 0; a < one.particles.n_owned; ++a) {
    ASSERT_TRUE(same(one.particles.position[a], two.particles.position[a])) << a;  // bit for bit
    ASSERT_EQ(one.particles.radius[a], two.particles.radius[a]) << a;
  }
  ASSERT_EQ(one.bonds.size(), two.bonds.size());
  bool differs = other.particles.n_owned != one.particles.n_owned;
  for (std::size_t a = 0; !differs && a < one.particles.n_owned; ++a)
    differs = !same(other.particles.position[a], one.particles.position[a]);
  EXPECT_TRUE(differs);
}

// A body larger than the tile repeats it: the seams match (no overlap beyond the tolerance anywhere), and the
// bulk statistics stay those of one tile.
TEST(Packing, RepeatedTilesHaveNoSeams) {
  const Body<2> body = build<2>(packing_scene(2, 70, "tile_particles = 1200\n"));
  ASSERT_TRUE(body.packing);
  EXPECT_GT(body.packing->tiles, 1u);
  expect_packing(body, 0.80, 0.86, 4.0, 5.5, 0.005);
}

// generator = "grown" (a fixed growth schedule, O(N), never tiled) against the jammed default on the same
// scene and radii: the fraction at most 1.5 % lower, the bulk coordination within 5 %, the radii's quartiles
// within 2 % (they are the same draws, cut by the same shape), no overlap beyond the tolerance, one tile
// however large the body, and the same bits on 1 and 2 threads.
template <int D>
void expect_grown_like_jammed(double length_diameters) {
  const std::string toml = packing_scene(D, length_diameters);
  const Body<D> jammed = build<D>(toml);
  omp_set_num_threads(1);
  const Body<D> grown = build<D>(toml, {"packing.generator=\"grown\""});
  omp_set_num_threads(2);
  const Body<D> grown_two = build<D>(toml, {"packing.generator=\"grown\""});
  const PackingReport &j = *jammed.packing, &g = *grown.packing;
  expect_packing(grown, 0.0, 1.0, 0.0, 100.0, 0.005);
  EXPECT_GE(g.packing_fraction, 0.985 * j.packing_fraction);
  EXPECT_GE(g.periodic_fraction, 0.985 * j.periodic_fraction);
  EXPECT_NEAR(g.mean_coordination_interior, j.mean_coordination_interior, 0.05 * j.mean_coordination_interior);
  for (int q = 1; q <= 3; ++q)
    EXPECT_NEAR(g.radius_percentiles[q], j.radius_percentiles[q], 0.02 * j.radius_percentiles[q]);
  EXPECT_EQ(g.tiles, 1u);
  ASSERT_EQ(grown.particles.n_owned, grown_two.particles.n_owned);
  for (std::size_t a = 0; a < grown.particles.n_owned; ++a)
    ASSERT_TRUE(same(grown.particles.position[a], grown_two.particles.position[a])) << a;
  EXPECT_LT(g.sweeps, j.sweeps);
}

TEST(Packing, GrownMatchesJammed2D) { expect_grown_like_jammed<2>(50); }
TEST(Packing, GrownMatchesJammed3D) { expect_grown_like_jammed<3>(24); }

TEST(Packing, GrownIsNeverTiled) {
  const std::string toml = packing_scene(2, 70, "generator = \"grown\"\n");
  const Body<2> body = build<2>(toml);
  EXPECT_EQ(body.packing->tiles, 1u);
  EXPECT_GE(body.packing->tile_particles, body.particles.n_owned);  // one box holds the whole body
  expect_packing(body, 0.80, 0.86, 4.0, 5.5, 0.005);
  try {
    build<2>(packing_scene(2, 20, "generator = \"grown\"\ntile_particles = 1200\n"));
    ADD_FAILURE() << "tile_particles with generator = grown accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("tile_particles"), std::string::npos) << e.what();
  }
  try {
    build<2>(packing_scene(2, 20, "generator = \"fast\"\n"));
    ADD_FAILURE() << "generator = fast accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("\"jammed\" or \"grown\""), std::string::npos) << e.what();
  }
}

// Any shape: a ball with a cylindrical hole through it. Every centre inside the ball and outside the hole, no
// overlaps, and the bulk as dense as in a box.
TEST(Packing, FillsAnyShape) {
  const std::string toml = "\ndimension = 3\n" + grain() + R"([packing]
radius = { distribution = "uniform", min = 0.0008, max = 0.0012 }
[geometry]
shape = { type = "sphere", center = [0.0, 0.0, 0.0], radius = 0.02 }
subtract = [ { type = "cylinder", from = [0.0, 0.0, -1.0], to = [0.0, 0.0, 1.0], radius = 0.006 } ]
)" + numfrac::testing::auto_steps(1);
  const Body<3> body = build<3>(toml);
  const Particles<3>& p = body.particles;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    const Vec3& x = p.position[a];
    ASSERT_LE(norm(x), 0.02 + 1e-12) << a;
    ASSERT_GE(std::hypot(x[0], x[1]), 0.006 - 1e-12) << a;
  }
  expect_packing(body, 0.60, 0.66, 6.0, 8.0, 0.005);
}

TEST(Packing, SizeDistributions) {
  // A table of two radii with number fractions 0.3 / 0.7.
  const Body<2> table =
      build<2>(packing_scene(2, 40),
               {"packing.radius={ distribution = \"table\", radii = [0.0008, 0.0012], fractions = [0.3, 0.7] }"});
  std::size_t small = 0;
  for (std::size_t a = 0; a < table.particles.n_owned; ++a) small += table.particles.radius[a] < 0.001;
  const double n = static_cast<double>(table.particles.n_owned);
  EXPECT_NEAR(small / n, 0.3, 4.0 * std::sqrt(0.21 / n) + 0.02);  // 4 sigma plus the carving at the surface
  // Log-normal, median 1 mm, sigma 0.2, truncated to [0.6, 1.6] mm: the median and the bounds.
  const Body<3> lognormal = build<3>(
      packing_scene(3, 16),
      {"packing.radius={ distribution = \"lognormal\", median = 0.001, sigma = 0.2, min = 0.0006, max = 0.0016 }"});
  const PackingReport& r = *lognormal.packing;
  EXPECT_NEAR(r.radius_percentiles[2], 1e-3, 0.05e-3);
  EXPECT_GE(r.radius_min, 0.6e-3);
  EXPECT_LE(r.radius_max, 1.6e-3);
  // ln r has standard deviation sigma: its quartiles are median * exp(-+0.674 sigma) (truncation is far out).
  EXPECT_NEAR(std::log(r.radius_percentiles[3] / r.radius_percentiles[1]), 2 * 0.6745 * 0.2, 0.03);
}

// Per-particle factors: a bond's k_n is the series mean of its ends' factors times the calibrated value, and its
// strength is the smaller of its ends' strength factors times the material's.
TEST(Packing, PerParticleFactors) {
  const std::string factors =
      "tensile_strength = 1.0e6\nshear_strength = 2.0e6\nyoung_factor = { distribution = \"uniform\", min = 0.5, max = "
      "1.5 }\n"
      "strength_factor = { distribution = \"weibull\", modulus = 4.0 }\n";
  const Body<3> plain = build<3>(packing_scene(3, 14, "", "tensile_strength = 1.0e6\nshear_strength = 2.0e6\n"));
  const Body<3> varied = build<3>(packing_scene(3, 14, "", factors));
  ASSERT_EQ(plain.bonds.size(), varied.bonds.size());
  double spread = 0.0, strength_mean = 0.0;
  for (std::size_t k = 0; k < plain.bonds.size(); ++k) {
    const double ratio = varied.bond_law[k].k_n / plain.bond_law[k].k_n;
    EXPECT_GT(ratio, 0.5 - 1e-12);
    EXPECT_LT(ratio, 1.5 + 1e-12);
    spread = std::max(spread, std::fabs(ratio - 1.0));
    EXPECT_NEAR(varied.bond_law[k].k_bend / plain.bond_law[k].k_bend, ratio, 1e-12 * ratio);
    EXPECT_DOUBLE_EQ(varied.bond_strength[k].shear / varied.bond_strength[k].tensile, 2.0);
    strength_mean += varied.bond_strength[k].tensile / 1.0e6 / static_cast<double>(plain.bonds.size());
  }
  EXPECT_GT(spread, 0.2);
  // The smaller of two Weibull(m = 4, mean 1) draws has mean 2^(-1/4) = 0.841.
  EXPECT_NEAR(strength_mean, std::pow(2.0, -0.25), 0.03);
  // The calibration is per material, not per particle: the same E_b.
  EXPECT_DOUBLE_EQ(plain.packing->bond_modulus[0], varied.packing->bond_modulus[0]);
}

TEST(Packing, CalibrationGivesTheAffineModulus) {
  // The bulk sum over the bonds gives back E exactly (it is how E_b is set); shear beams carry k_s/k_n from nu.
  const Body<3> body = build<3>(packing_scene(3, 16));
  EXPECT_NEAR(body.packing->affine_young, 1.0e9, 1e-9 * 1.0e9);
  for (std::size_t k = 0; k < body.bonds.size(); ++k) {
    const double L = body.bonds.rest_length[k];
    EXPECT_NEAR(2.0 * body.bond_law[k].k_bend / (body.bond_law[k].k_n * L * L), (1.0 - 0.8) / 1.2, 1e-12);
  }
}

// Lennard-Jones bonds in a packing: each bond's epsilon = k_n L0^2 / 72 from its own k_n; shaken and
// undamped, the ledger closes (the per-bond law is the one whose energy the ledger books).
TEST(Packing, LennardJonesBondsConserveEnergy) {
  const std::string toml = packing_scene(2, 24) + "[bonding]\nlaw = \"lennard_jones\"\n";
  numfrac::testing::TestRun<2> run(toml);
  const Body<2>& body = run.sim.body();
  ASSERT_FALSE(body.bond_law.empty());
  for (std::size_t k = 0; k < body.bonds.size(); ++k) {
    EXPECT_EQ(body.bond_law[k].k_bend, 0.0);
    EXPECT_NEAR(body.stiffness_of(k).axial, body.bond_law[k].k_n, 1e-12 * body.bond_law[k].k_n);
  }
  run.sim.set_dt(0.3 * run.sim.step_bound(true).lanczos);
  numfrac::testing::shake(run.sim.particles(), 1e-3, 0.0);
  double worst = 0.0;
  for (int s = 0; s < 2000; ++s) {
    run.sim.step(s % 10 == 0);
    if (s % 10 == 0) worst = std::max(worst, std::fabs(run.sim.ledger().relative_imbalance()));
  }
  std::printf("Lennard-Jones packing: %zu particles, %zu bonds, ledger %.2e over 2000 steps\n", body.particles.n_owned,
              body.bonds.size(), worst);
  EXPECT_LT(worst, 1e-3);
}

// The particle-averaged stress of a packing divides by each particle's share of space (its volume / phi):
// under a homogeneous strain eps_xx the bulk mean of sigma_xx is the affine C11 eps, C11 = (1/V) sum l^2 k_n
// (3 + 2 alpha) / 15 (3D, isotropic bond directions), within the packing's anisotropy and its bulk sampling (measured
// -2.6 %).
TEST(Packing, ParticleStressUsesTheShareOfSpace) {
  numfrac::testing::TestRun<3> run(packing_scene(3, 20));
  Particles<3>& p = run.sim.particles();
  const Body<3>& body = run.sim.body();
  const double strain = 1e-7;
  for (std::size_t a = 0; a < p.n_owned; ++a) p.position[a][0] *= 1.0 + strain;
  run.sim.compute_bond_forces(false);
  const auto& stress = run.sim.compute_particle_stresses();
  // Bulk: particles away from every face of the box by 3 mean diameters.
  Vec3 lo = p.position[0], hi = p.position[0];
  for (std::size_t a = 0; a < p.n_owned; ++a)
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], p.initial_position[a][k]);
      hi[k] = std::max(hi[k], p.initial_position[a][k]);
    }
  double sum = 0.0, weight = 0.0;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    bool bulk = true;
    for (int k = 0; k < 3; ++k)
      bulk = bulk && p.initial_position[a][k] > lo[k] + 6e-3 && p.initial_position[a][k] < hi[k] - 6e-3;
    if (!bulk) continue;
    const double v = p.mass[a];  // weights: the particle volumes (one density)
    sum += stress[a][0] * v;
    weight += v;
  }
  // C11 from the calibration's own sum: E = S_E = (1/V) sum l^2 k_n (2 + 3a)/(3 (4 + a)) is the affine E.
  const double alpha = (1.0 - 0.8) / 1.2;
  const double c11 =
      body.packing->affine_young * (3.0 + 2.0 * alpha) / 15.0 * 3.0 * (4.0 + alpha) / (2.0 + 3.0 * alpha);
  const double measured = sum / weight / strain;
  std::printf("particle stress: bulk sigma_xx / eps = %.5g Pa, affine C11 %.5g Pa (%+.2f %%)\n", measured, c11,
              100.0 * (measured / c11 - 1.0));
  EXPECT_NEAR(measured, c11, 0.04 * c11);
}

TEST(Packing, ExportAndImportRoundTrip) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("numfrac_packing_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string toml = packing_scene(3, 12);
  const Scene scene = read_scene_text(toml, "packing.toml");
  const Body<3> original = build_body<3>(scene);
  for (const std::string ext : {".csv", ".h5"}) {
    const std::string file = (dir / ("set" + ext)).string();
    std::ostringstream log;
    ASSERT_EQ(export_packing(scene, file, log), 0);
    std::string import = "dimension = 3\n" + grain() + "[packing]\nfile = \"" + file + "\"\n";
    if (ext == ".csv") import += "bonds = \"" + (dir / "set.bonds.csv").string() + "\"\n";
    import += numfrac::testing::auto_steps(1);
    const Body<3> back = build<3>(import);
    ASSERT_EQ(back.particles.n_owned, original.particles.n_owned) << ext;
    ASSERT_EQ(back.bonds.size(), original.bonds.size()) << ext;
    for (std::size_t a = 0; a < back.particles.n_owned; ++a) {
      ASSERT_TRUE(same(back.particles.position[a], original.particles.position[a]))
          << ext << " " << a;  // %.17g / binary
      ASSERT_EQ(back.particles.radius[a], original.particles.radius[a]) << ext << " " << a;
    }
    for (std::size_t k = 0; k < back.bonds.size(); ++k) {
      ASSERT_EQ(back.bonds.i[k], original.bonds.i[k]);
      ASSERT_EQ(back.bonds.j[k], original.bonds.j[k]);
    }
  }
  fs::remove_all(dir);
}

// A particle file's velocity and angular velocity columns (CSV and HDF5, written by write_particle_file and
// read back) are the particles' v(-dt/2) and spin at step 0, bit for bit; a fixed group's member starts at rest
// and an initial-velocity group's member with the group's velocity (and no spin), whatever the file says.
template <int D>
void expect_file_motion_at_step_zero() {
  namespace fs = std::filesystem;
  const fs::path dir =
      fs::temp_directory_path() / ("numfrac_motion_" + std::to_string(D) + "_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  ParticleSet set;
  set.dimension = D;
  constexpr int n = 6;  // a touching chain along x, 1 mm radii
  for (int a = 0; a < n; ++a) {
    set.position.push_back(Vec3{{0.002 * a, 0.0, 0.0}});
    set.radius.push_back(0.001);
    set.velocity.push_back(Vec3{{0.1 + a / 3.0, -0.7 * a, D == 3 ? 1.0 / (a + 7.0) : 0.0}});
    set.angular_velocity.push_back(D == 3 ? Vec3{{2.0 * a, -1.0 / 3.0, 0.25}} : Vec3{{0.0, 0.0, 5.0 / (a + 1.0)}});
  }
  const std::string dims = D == 2 ? "" : ", -1.0";
  const std::string groups = "[groups.hold]\nregion = { type = \"box\", min = [-1.0, -1.0" + dims +
                             "], max = [0.0005, 1.0" + std::string(D == 2 ? "" : ", 1.0") + "] }\nfixed = true\n" +
                             "[groups.throw]\nregion = { type = \"box\", min = [0.0095, -1.0" + dims +
                             "], max = [1.0, 1.0" + std::string(D == 2 ? "" : ", 1.0") +
                             "] }\ninitial_velocity = [3.0, 4.0" + std::string(D == 2 ? "" : ", 5.0") + "]\n";
  for (const std::string ext : {".csv", ".h5"}) {
    const std::string file = (dir / ("moving" + ext)).string();
    write_particle_file(file, set, {"grain"});
    const std::string toml = "dimension = " + std::to_string(D) + "\n" + grain() + "[packing]\nfile = \"" + file +
                             "\"\n" + groups + numfrac::testing::auto_steps(1) + numfrac::testing::no_snapshots();
    const Scene scene = read_scene_text(toml, "moving.toml");
    Simulation<D> sim(scene, build_body<D>(scene));
    const Particles<D>& p = sim.particles();
    ASSERT_EQ(p.n_owned, static_cast<std::size_t>(n)) << ext;
    for (std::size_t a = 0; a < p.n_owned; ++a) {
      const std::size_t row = static_cast<std::size_t>(p.global_id[a]);  // imported: the file's row
      for (int k = 0; k < D; ++k) {
        const double expected = row == 0 ? 0.0 : row == n - 1 ? 3.0 + k : set.velocity[row][k];
        EXPECT_EQ(p.velocity[a][k], expected) << ext << " row " << row << " component " << k;
      }
      for (int k = D == 2 ? 2 : 0; k < 3; ++k) {
        double w = 0.0;
        if constexpr (D == 2) w = p.angular_velocity[a];
        else w = p.angular_velocity[a][k];
        EXPECT_EQ(w, row == 0 || row == n - 1 ? 0.0 : set.angular_velocity[row][k]) << ext << " row " << row;
      }
    }
  }
  fs::remove_all(dir);
}

TEST(Packing, FileVelocitiesAreTheStartingMotion2D) { expect_file_motion_at_step_zero<2>(); }
TEST(Packing, FileVelocitiesAreTheStartingMotion3D) { expect_file_motion_at_step_zero<3>(); }

// Malformed particle files: one message naming the file (and line or dataset) and what was expected.
TEST(Packing, MalformedParticleFiles) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("numfrac_badpacking_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  struct Case {
    const char* name;
    std::string particles, bonds;
    std::vector<std::string> expect;
  };
  const std::vector<Case> cases = {
      {"NoRadiusColumn", "x,y,z\n0,0,0\n", "", {"bad.csv", "no column 'radius'", "x,y,z"}},
      {"NotANumber", "x,y,z,radius\n0,0,0,0.001\n0,zero,0,0.001\n", "", {"bad.csv:3", "column 'y'", "'zero'"}},
      {"NegativeRadius", "x,y,z,radius\n0,0,0,-0.001\n", "", {"bad.csv:2", "column 'radius'", "positive"}},
      {"RaggedRow", "x,y,z,radius\n0,0,0,0.001,7\n", "", {"bad.csv:2", "5 columns", "header has 4"}},
      {"UnknownMaterial", "x,y,z,radius,material\n0,0,0,0.001,cheese\n", "", {"bad.csv:2", "'cheese'", "grain"}},
      {"NoRows", "x,y,z,radius\n", "", {"bad.csv", "no particle rows"}},
      {"Duplicated",
       "x,y,z,radius\n0,0,0,0.001\n0,0,0,0.001\n",
       "",
       {"bad.csv", "particles 0 and 1", "overlapping or duplicated"}},
      {"BondOutOfRange",
       "x,y,z,radius\n0,0,0,0.001\n0.002,0,0,0.001\n",
       "i,j\n0,2\n",
       {"bad.bonds.csv:2", "row numbers 0..1"}},
      {"BondTwice",
       "x,y,z,radius\n0,0,0,0.001\n0.002,0,0,0.001\n",
       "i,j\n0,1\n1,0\n",
       {"bad.bonds.csv:3", "listed twice"}},
      {"BondNotInteger",
       "x,y,z,radius\n0,0,0,0.001\n0.002,0,0,0.001\n",
       "i,j\n0,one\n",
       {"bad.bonds.csv:2", "column 'j'", "'one'"}},
      {"BondsHeaderOnly",
       "x,y,z,radius\n0,0,0,0.001\n0.002,0,0,0.001\n",
       "i,j\n",
       {"packing.bonds", "bad.bonds.csv", "no bond rows", "bond by proximity"}},
      {"MissingFile", "", "", {"packing.file", "no such file"}},
      {"VelocityNotANumber",
       "x,y,z,radius,vx,vy,vz\n0,0,0,0.001,1,2,3\n0.002,0,0,0.001,1,fast,3\n",
       "",
       {"bad.csv:3", "column 'vy'", "finite number (m/s)", "'fast'"}},
      {"VelocityNotFinite", "x,y,z,radius,vx,vy,vz\n0,0,0,0.001,1,2,inf\n", "", {"bad.csv:2", "column 'vz'", "'inf'"}},
      {"SpinNotFinite",
       "x,y,z,radius,wx,wy,wz\n0,0,0,0.001,nan,0,0\n",
       "",
       {"bad.csv:2", "column 'wx'", "finite number (rad/s)", "'nan'"}},
      {"VelocityIncomplete", "x,y,z,radius,vx,vy\n0,0,0,0.001,1,2\n", "", {"bad.csv", "'vx', 'vy'", "not 'vz'"}},
  };
  for (const Case& c : cases) {
    const fs::path particles = dir / "bad.csv", bonds = dir / "bad.bonds.csv";
    fs::remove(particles);
    fs::remove(bonds);
    if (!c.particles.empty()) std::ofstream(particles) << c.particles;
    if (!c.bonds.empty()) std::ofstream(bonds) << c.bonds;
    std::string toml = "dimension = 3\n" + grain() + "[packing]\nfile = \"" + particles.string() + "\"\n";
    if (!c.bonds.empty()) toml += "bonds = \"" + bonds.string() + "\"\n";
    toml += numfrac::testing::auto_steps(1);
    try {
      build<3>(toml);
      ADD_FAILURE() << c.name << ": no error";
    } catch (const InputError& e) {
      for (const std::string& piece : c.expect)
        EXPECT_NE(std::string(e.what()).find(piece), std::string::npos) << c.name << ": " << e.what();
    }
  }
  // An HDF5 file without a radius dataset, and a file that is not HDF5 at all.
  {
    ParticleSet set;
    set.dimension = 3;
    set.position = {Vec3{{0, 0, 0}}};
    set.radius = {0.001};
    const std::string good = (dir / "one.h5").string();
    write_particle_file(good, set, {"grain"});
    std::ofstream(dir / "fake.h5") << "not hdf5";
    try {
      read_particle_file((dir / "fake.h5").string(), 3, {"grain"}, "scene.toml: key 'packing.file'");
      ADD_FAILURE() << "fake.h5: no error";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("not an HDF5 file"), std::string::npos) << e.what();
    }
    EXPECT_EQ(read_particle_file(good, 3, {"grain"}, "here").size(), 1u);
    set.velocity = {Vec3{{1.0, std::nan(""), 0.0}}};
    const std::string moving = (dir / "moving.h5").string();
    write_particle_file(moving, set, {"grain"});
    try {
      read_particle_file(moving, 3, {"grain"}, "scene.toml: key 'packing.file'");
      ADD_FAILURE() << "moving.h5: no error";
    } catch (const InputError& e) {
      for (const std::string piece : {"moving.h5", "dataset 'velocity', row 0, column 1", "finite number (m/s)"})
        EXPECT_NE(std::string(e.what()).find(piece), std::string::npos) << e.what();
    }
  }
  fs::remove_all(dir);
}

TEST(Packing, CheckReportsFractionCoordinationAndSizes) {
  const Scene scene = read_scene_text(packing_scene(2, 30), "packing.toml");
  std::ostringstream out;
  ASSERT_EQ(check_scene(scene, out), 0);
  for (const char* piece : {"random dense packing", "packing      fraction 0.8", "coordination mean", "bulk histogram",
                            "radii        min 0.0008", "calibration  affine"})
    EXPECT_NE(out.str().find(piece), std::string::npos) << piece << "\n" << out.str();
}

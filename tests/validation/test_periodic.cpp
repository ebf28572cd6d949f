// Periodic cells (docs/models/periodic.md). The lattice's elastic constants under an imposed homogeneous
// strain with every particle's translation and rotation relaxed, against the lattice formulas
// (docs/models/periodic.md, "Elastic constants"), to 1e-10: the 2D triangular lattice's E and nu (and its
// isotropy: C66 = (C11 - C12) / 2), the FCC lattice's C11, C12, C44. And the simple-shear cell: a sheared
// periodic plate at rest has the lattice's shear modulus to 1e-6.
//
// The constants are central differences of the stress at strains +-e and +-2e combined (Richardson) so that
// the strain's second- and third-order terms cancel: C = (4 C(e) - C(2e)) / 3, C(e) = (s(e) - s(-e)) / 2e.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <tuple>

#include "kernels/contacts.hpp"
#include "scene/elastic_probe.hpp"
#include "support/command.hpp"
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

// ---- Contacts across the periodic faces ----

// A rock strip on a fixed base, periodic along x when `periodic`, pressed 1.5 mm by a disc indenter (radius
// 0.05 m) at x = `centre` over 10 ms and held: the indenter's force at rest (N).
std::string indented_strip(double width, double centre, bool periodic) {
  const double top = 6.0 * std::sqrt(3.0) / 2.0 * 0.01;  // the seventh row
  char text[2000];
  std::snprintf(text, sizeof text, R"(dimension = 2
[materials.rock]
density = 2500.0
young = 1.0e9
poisson = 0.2
damping = 300.0
[lattice]
type = "triangular"
spacing = 0.01
[geometry]
shape = { type = "box", min = [0.0, 0.0], max = [%.17g, 0.052] }
%s
[contacts]
model = "linear"
friction = 0.3
[indenters.press]
shape = "disc"
center = [%.17g, %.17g]
radius = 0.05
x = "fixed"
y = { displacement = { type = "ramp", from = 0.0, to = -0.0015, start = 0.0, end = 0.01 } }
rz = "fixed"
[groups.base]
region = { type = "box", min = [-1.0, -1.0], max = [10.0, 0.001] }
fixed = true
[time]
dt = "auto"
steps = 1
[output]
snapshots = false
)",
                width, periodic ? "periodic = [\"x\"]" : "", centre, top + 0.0555);
  return text;
}

Vec<2> indenter_force_at_rest(const std::string& scene, double* imbalance) {
  TestRun<2> run(scene);
  Simulation<2>& sim = run.sim;
  sim.set_dt(0.5 * sim.step_bound(true).lanczos);
  while (sim.time() < 0.02) sim.step(false);
  sim.step(true);
  *imbalance = sim.ledger().relative_imbalance();
  return sim.rigid().forces()[0];
}

// A periodic strip (20 cells) pressed by an indenter over the joined faces (x = 0) feels what one over its
// middle feels, to round-off, and what a single indenter on a free strip three and five times as wide feels,
// to 1e-4 (the periodic strip has an indenter every 0.2 m; the free strip's ends are far from it).
TEST(PeriodicContacts, IndenterOverTheFacesFeelsTheForceOfOneOverTheMiddleAndOfAWideStrip) {
  double imbalance[4];
  const Vec<2> face = indenter_force_at_rest(indented_strip(0.2, 0.0, true), &imbalance[0]);
  const Vec<2> middle = indenter_force_at_rest(indented_strip(0.2, 0.1, true), &imbalance[1]);
  const Vec<2> wide = indenter_force_at_rest(indented_strip(0.6, 0.3, false), &imbalance[2]);
  const Vec<2> wider = indenter_force_at_rest(indented_strip(1.0, 0.5, false), &imbalance[3]);
  std::printf(
      "indenter force at rest: periodic 0.2 m, over the faces %.12g N, over the middle %.12g N (%.2e); "
      "free 0.6 m %.12g N (%.2e), 1.0 m %.12g N (%.2e); ledgers %.1e %.1e %.1e %.1e\n",
      face[1], middle[1], face[1] / middle[1] - 1.0, wide[1], middle[1] / wide[1] - 1.0, wider[1],
      middle[1] / wider[1] - 1.0, imbalance[0], imbalance[1], imbalance[2], imbalance[3]);
  ASSERT_GT(middle[1], 1000.0);  // pressed (about 3.4 kN per metre of thickness... of the lattice's thickness)
  EXPECT_NEAR(face[1], middle[1], 1e-10 * middle[1]);
  EXPECT_NEAR(face[0], middle[0], 1e-10 * middle[1]);
  EXPECT_NEAR(middle[1], wide[1], 1e-4 * wide[1]);
  EXPECT_NEAR(middle[1], wider[1], 1e-4 * wider[1]);
  for (const double r : imbalance) EXPECT_LT(r, 1e-8);
}

// Two discs touching across a joined face (x) of a shearing cell (its images across y move along x) feel, on
// each, the force and torque of the same pair placed side by side inside the cell, step after step: the
// pair's end j is read at its image, position and velocity (the friction spring grows with the sliding).
TEST(PeriodicContacts, PairAcrossTheFacesFeelsTheForceOfThePairInside) {
  PeriodicCell cell;
  cell.periodic = {true, true, false};
  cell.length = {{0.2, 0.1, 0.0}};
  cell.shear_rate = 2.0;
  cell.time = 0.01;  // gamma = 0.02
  auto pair = [&](const Vec<2>& xa, const Vec<2>& xb, const Vec<2>& vb) {
    Particles<2> p;
    p.n_owned = 2;
    p.resize(2);
    for (std::size_t a = 0; a < 2; ++a) {
      p.radius[a] = 0.005;
      p.mass[a] = 0.2;
      p.inertia[a] = 0.5 * 0.2 * 0.005 * 0.005;
      p.global_id[a] = static_cast<std::int64_t>(a);
    }
    p.position[0] = xa;
    p.position[1] = xb;
    p.velocity[0] = {{0.3, -0.1}};
    p.velocity[1] = vb;
    p.angular_velocity[0] = 20.0;
    p.angular_velocity[1] = -5.0;
    return p;
  };
  // Across x and y: b sits near the upper corner, its image (-1, -1) cells away touches a near the origin.
  const std::array<std::int8_t, 3> m{-1, -1, 0};
  const Vec<2> xa{{0.003, 0.002}}, xb{{0.2 - 0.0035 + 0.0017, 0.1 + 0.0018}}, vb{{-0.2, 0.4}};
  Particles<2> across = pair(xa, xb, vb);
  Particles<2> inside = pair(xa, xb + image_shift<2>(cell, m), vb + image_velocity_shift<2>(cell, m));
  ASSERT_LT(norm(inside.position[1] - xa), 0.01);  // they overlap
  const Bonds<2> bonds;
  BondAdjacency adjacency;
  adjacency.build(across, bonds);
  ContactLaw law;
  law.stiffness = law.wall_stiffness = 1.0e6;
  law.friction = 0.5;
  law.tangential_ratio = 0.8;
  law.damping_ratio = 0.1;
  const PeriodicContacts<2> periodic = periodic_contacts(across, cell, {});
  ContactList<2> list_across, list_inside;
  ContactWork<2> work_across, work_inside;
  build_contact_list(across, adjacency, bonds, 0.001, list_across, 2, &periodic);
  build_contact_list(inside, adjacency, bonds, 0.001, list_inside, 2);
  ASSERT_EQ(list_across.size(), 1u);
  ASSERT_EQ(list_inside.size(), 1u);
  EXPECT_EQ(list_across.cells[0], m);
  const double dt = 1e-6;
  double largest = 0.0;
  for (int n = 0; n < 50; ++n) {
    evaluate_contacts(across, bonds, 0, law, dt, list_across, work_across, 2, &periodic);
    evaluate_contacts(inside, bonds, 0, law, dt, list_inside, work_inside, 2);
    gather_contact_forces(list_across, 2, work_across);
    gather_contact_forces(list_inside, 2, work_inside);
    const double scale = norm(work_inside.force[0]);
    ASSERT_GT(scale, 10.0);
    for (std::size_t a = 0; a < 2; ++a) {
      largest = std::max(largest, norm(work_across.force[a] - work_inside.force[a]) / scale);
      largest = std::max(largest, std::fabs(work_across.torque[a] - work_inside.torque[a]) / (scale * 0.005));
    }
    for (Particles<2>* p : {&across, &inside})
      for (std::size_t a = 0; a < 2; ++a) p->position[a] += dt * p->velocity[a];
    cell.time += dt;  // the images across y move along x with the cell
  }
  std::printf("pair across the faces of a sheared cell: largest force difference %.2e of the force\n", largest);
  EXPECT_LT(largest, 1e-12);
}

// The Verlet list of a shaken, partly broken periodic FCC cell holds exactly the pairs a brute-force search
// over the 27 images finds within r_i + r_j + skin that no live bond joins (a live bond across a face joins
// the same pair at the same cells), each with the cells it is read at.
TEST(PeriodicContacts, CellListFindsExactlyTheBruteForcePairsAcrossTheFaces) {
  const double edge = 3.0 * std::sqrt(2.0) * 0.01;
  char box[200];
  std::snprintf(box, sizeof box, "%.17g, %.17g, %.17g", edge, edge, edge);
  TestRun<3> run("dimension = 3\n" + ice("1.0e9", "0.2") + lattice_table("fcc", "0.01") +
                 box_geometry("0.0, 0.0, 0.0", box, "periodic = [\"x\", \"y\", \"z\"]\n") + auto_steps(1) +
                 no_snapshots());
  Body<3> body = run.sim.body();
  Particles<3>& p = body.particles;
  shake(p, 1.0, 0.0, 3);
  for (std::size_t a = 0; a < p.n_owned; ++a)
    for (int c = 0; c < 3; ++c) p.position[a][c] += 0.004 * p.velocity[a][c];  // up to 4 mm off the lattice
  refresh_images(p, body.cell, body.images);
  Bonds<3>& bonds = body.bonds;
  for (std::size_t k = 0; k < bonds.size(); k += 3) bonds.alive[k] = 0;
  BondAdjacency adjacency;
  adjacency.build(p, bonds, image_origins(p, body.images));
  const PeriodicContacts<3> periodic = periodic_contacts(p, body.cell, body.images);
  const double skin = 0.002;
  ContactList<3> list;
  build_contact_list(p, adjacency, bonds, skin, list, p.n_owned, &periodic);
  using Key = std::tuple<std::uint32_t, std::uint32_t, std::array<std::int8_t, 3>>;
  std::set<Key> live;
  std::size_t live_across = 0;
  for (std::size_t k = 0; k < bonds.size(); ++k)
    if (bonds.alive[k]) {
      const auto j = static_cast<std::size_t>(bonds.j[k]);
      live.insert({bonds.i[k], periodic.origin[j], periodic.cells[j]});
      live_across += periodic.is_image(j);
    }
  std::set<Key> brute;
  std::size_t brute_bonded = 0, brute_across = 0;
  for (std::size_t a = 0; a < p.n_owned; ++a)
    for (std::size_t b = a + 1; b < p.n_owned; ++b)
      for (std::int8_t mx = -1; mx <= 1; ++mx)
        for (std::int8_t my = -1; my <= 1; ++my)
          for (std::int8_t mz = -1; mz <= 1; ++mz) {
            const std::array<std::int8_t, 3> m{mx, my, mz};
            const Vec3 xb = p.position[b] + image_shift<3>(body.cell, m);
            if (!(norm(xb - p.position[a]) < p.radius[a] + p.radius[b] + skin)) continue;
            const Key key{static_cast<std::uint32_t>(a), static_cast<std::uint32_t>(b), m};
            if (live.count(key)) {
              ++brute_bonded;
            } else {
              brute.insert(key);
              brute_across += m != std::array<std::int8_t, 3>{};
            }
          }
  std::set<Key> found;
  for (std::size_t s = 0; s < list.size(); ++s) found.insert({list.i[s], list.j[s], list.cells[s]});
  std::printf(
      "periodic cell list: %zu pairs (%zu across the faces), %zu left out for a live bond (%zu live bonds "
      "across); brute force %zu, %zu\n",
      found.size(), brute_across, list.bonded_candidates, live_across, brute.size(), brute_bonded);
  ASSERT_GT(brute_across, 10u);
  ASSERT_GT(live_across, 10u);
  EXPECT_EQ(found, brute);
  EXPECT_EQ(found.size(), list.size());
  EXPECT_EQ(list.bonded_candidates, brute_bonded);

  // A bond across a face that breaks after the build: its pair comes in at the next evaluation, at its cells.
  std::size_t k = 1;
  while (!bonds.alive[k] || !periodic.is_image(static_cast<std::size_t>(bonds.j[k]))) ++k;
  bonds.alive[k] = 0;
  ContactLaw law;
  law.stiffness = law.wall_stiffness = 1.0e6;
  ContactWork<3> work;
  const std::size_t before = list.size();
  evaluate_contacts(p, bonds, 0, law, 1e-6, list, work, p.n_owned, &periodic);
  ASSERT_EQ(list.size(), before + 1);
  const auto j = static_cast<std::size_t>(bonds.j[k]);
  EXPECT_EQ(list.i.back(), static_cast<std::uint32_t>(bonds.i[k]));
  EXPECT_EQ(list.j.back(), static_cast<std::uint32_t>(periodic.origin[j]));
  EXPECT_EQ(list.cells.back(), periodic.cells[j]);
}

}  // namespace

// ---- Random packings in a periodic cell ----

namespace {

// A dense 2D packing of discs (radii 4-6 mm) in a periodic box of edge `edge` m, tiled by jammed tiles of about
// `tile_particles` particles (the generator's tile is a whole fraction of each periodic edge).
std::string periodic_packing(double edge, int tile_particles) {
  const std::string e = toml_number(edge);
  return "dimension = 2\n" + ice("1.0e9", "0.2") +
         "[packing]\nmode = \"dense\"\nradius = { distribution = \"uniform\", min = 0.004, max = 0.006 }\nseed = "
         "3\ntile_particles = " +
         std::to_string(tile_particles) + "\n" + box_geometry("0.0, 0.0", e + ", " + e, "periodic = [\"x\", \"y\"]\n") +
         "[bonding]\nlaw = \"shear_beam\"\ncutoff = 1.02\n" + auto_steps(1) + no_snapshots();
}

// The relaxed stress (Pa) of the cell under the homogeneous strain `strain` (row-major 2 x 2).
std::array<double, 4> relaxed_stress(const Body<2>& body, const std::array<double, 4>& strain, double thickness) {
  const PeriodicStress<2> s = periodic_stress(body, strain, thickness);
  EXPECT_LT(s.residual, 1e-9) << "not relaxed: " << s.newton_steps << " Newton steps";
  return s.stress;
}

}  // namespace

// Every pair of the cell closer than cutoff (r_a + r_b), directly or across the joined faces (the nearest image,
// found by brute force over the 9 images), is a bond, and every bond is such a pair: no particle near a face
// lacks its bonds across it, and the particles within two diameters of a face have the bulk's coordination.
TEST(PeriodicPacking, EveryPairWithinTheCutoffAcrossTheFacesIsBonded) {
  const Scene scene = read_scene_text(periodic_packing(0.2, 20000), "packing.toml");
  const Body<2> body = build_body<2>(scene);
  const Particles<2>& p = body.particles;
  const std::size_t n = p.n_owned;
  ASSERT_GT(n, 300u);
  const double edge = 0.2, cutoff = scene.bonding.cutoff;
  std::set<std::tuple<std::int64_t, std::int64_t, int, int>> expected, found;
  for (std::size_t a = 0; a < n; ++a)
    for (std::size_t b = a + 1; b < n; ++b)
      for (int mx = -1; mx <= 1; ++mx)
        for (int my = -1; my <= 1; ++my) {
          const Vec2 r = p.position[b] + Vec2{mx * edge, my * edge} - p.position[a];
          if (norm(r) < cutoff * (p.radius[a] + p.radius[b])) expected.insert({p.global_id[a], p.global_id[b], mx, my});
        }
  std::size_t across = 0;
  std::vector<int> degree(n, 0);
  for (std::size_t k = 0; k < body.bonds.size(); ++k) {
    const std::int32_t i = body.bonds.i[k], j = body.bonds.j[k];
    std::int32_t origin = j;
    std::array<std::int8_t, 3> cells{};
    if (static_cast<std::size_t>(j) >= n) {
      const PeriodicImage& image = body.images[static_cast<std::size_t>(j) - n];
      ASSERT_EQ(image.slot, j);
      origin = image.origin;
      cells = image.cells;
      ++across;
    }
    std::int64_t gi = p.global_id[static_cast<std::size_t>(i)], gj = p.global_id[static_cast<std::size_t>(origin)];
    int mx = cells[0], my = cells[1];
    if (gi > gj) {
      std::swap(gi, gj);
      mx = -mx;
      my = -my;
    }
    found.insert({gi, gj, mx, my});
    ++degree[static_cast<std::size_t>(i)];
    ++degree[static_cast<std::size_t>(origin)];
  }
  EXPECT_EQ(found.size(), body.bonds.size()) << "a pair bonded twice";
  EXPECT_EQ(found, expected);
  double near = 0.0, far = 0.0;
  std::size_t n_near = 0, n_far = 0;
  for (std::size_t a = 0; a < n; ++a) {
    EXPECT_GT(degree[a], 0) << "particle " << p.global_id[a] << " has no bond";
    const double x = p.position[a][0], y = p.position[a][1];
    const double to_face = std::min({x, edge - x, y, edge - y});
    (to_face < 0.02 ? near : far) += degree[a];
    (to_face < 0.02 ? n_near : n_far) += 1;
  }
  std::printf(
      "periodic packing: %zu particles, %zu bonds, %zu across the faces; coordination %.3f within 2 "
      "diameters of a face, %.3f further in\n",
      n, body.bonds.size(), across, near / n_near, far / n_far);
  EXPECT_GT(across, 40u);
  EXPECT_NEAR(near / n_near, far / n_far, 0.15 * far / n_far);
}

// A periodic packing cell under a homogeneous strain has a homogeneous response: a 2 x 2 cell made of four
// copies of the same jammed tile has the one-tile cell's relaxed stress under each strain (to the relaxation's
// tolerance), though its bonds cross the joined faces at other particles.
TEST(PeriodicPacking, TwoByTwoCellHasTheStressOfOneTile) {
  const Scene one_scene = read_scene_text(periodic_packing(0.2, 20000), "one.toml");
  const Scene four_scene = read_scene_text(periodic_packing(0.4, 500), "four.toml");
  const Body<2> one = build_body<2>(one_scene), four = build_body<2>(four_scene);
  ASSERT_EQ(four.particles.n_owned, 4 * one.particles.n_owned);
  ASSERT_EQ(four.bonds.size(), 4 * one.bonds.size());
  const double t = one_scene.lattice.thickness, e = 1e-4;
  std::array<double, 4> stretched{};
  for (const std::array<double, 4>& strain :
       {std::array<double, 4>{e, 0.0, 0.0, 0.0}, std::array<double, 4>{0.0, 0.5 * e, 0.5 * e, 0.0}}) {
    const std::array<double, 4> s1 = relaxed_stress(one, strain, t), s4 = relaxed_stress(four, strain, t);
    double scale = 0.0;
    for (const double v : s1) scale = std::max(scale, std::fabs(v));
    std::printf("strain (%g, %g, %g): one tile (%.10g, %.10g, %.10g) Pa, 2 x 2 (%.10g, %.10g, %.10g) Pa\n", strain[0],
                strain[1], strain[3], s1[0], s1[1], s1[3], s4[0], s4[1], s4[3]);
    for (std::size_t c = 0; c < 4; ++c) EXPECT_NEAR(s4[c], s1[c], 1e-7 * scale) << "component " << c;
    if (strain[0] != 0.0) stretched = s1;
  }
  // The relaxed cell's moduli (C11 = sigma_xx / e_xx, C12 = sigma_yy / e_xx) are those of a random network:
  // below the affine estimate the calibration gave the bonds (E = 1 GPa), as docs/models/random-packing.md has it.
  const double c11 = stretched[0] / e, c12 = stretched[3] / e;
  const double young = (c11 * c11 - c12 * c12) / c11;
  std::printf("one tile: E %.4g Pa, nu %.4f (affine calibration: E 1e9 Pa, nu 0.2)\n", young, c12 / c11);
  EXPECT_GT(young, 0.6e9);
  EXPECT_LT(young, 1.0e9);
}

// The packings a periodic cell cannot take: one clear message each.
TEST(PeriodicPacking, APackingThatDoesNotTileIsRefused) {
  try {
    read_scene_text(periodic_packing(0.05, 20000), "short.toml");
    ADD_FAILURE() << "a periodic edge shorter than a jammed tile was accepted";
  } catch (const InputError& error) {
    const std::string what = error.what();
    EXPECT_NE(what.find("key 'geometry.shape': periodic axis x: the box is 0.05 m long"), std::string::npos) << what;
    EXPECT_NE(what.find("the packing does not tile this edge: make it at least 0.05999"), std::string::npos) << what;
  }
}

// `numfrac check` names the factor the periodic packing's jammed tile was scaled by to fill each periodic edge
// with a whole number of tiles. With equal radii r0 every built radius is r0 times that factor, which gives
// the value to expect.
TEST(PeriodicPacking, CheckShowsTheRadiusScaleFactor) {
  const double r0 = 0.005;
  std::string text = periodic_packing(0.2, 20000);
  const std::string distribution = "{ distribution = \"uniform\", min = 0.004, max = 0.006 }";
  text.replace(text.find(distribution), distribution.size(), toml_number(r0));
  const Body<2> body = build_body<2>(read_scene_text(text, "equal.toml"));
  const double scale = body.particles.radius[0] / r0;
  for (std::size_t a = 0; a < body.particles.n_owned; ++a)
    ASSERT_EQ(body.particles.radius[a], body.particles.radius[0]);
  const std::string path = ::testing::TempDir() + "numfrac_periodic_scale_" + std::to_string(::getpid()) + ".toml";
  std::ofstream(path) << text;
  const CommandResult r = run_numfrac("check " + path);
  std::remove(path.c_str());
  ASSERT_EQ(r.status, 0) << r.output;
  const std::string words = "radii scaled by ";
  const auto at = r.output.find(words);
  ASSERT_NE(at, std::string::npos) << r.output;
  const double shown = std::stod(r.output.substr(at + words.size()));
  std::printf("periodic packing, equal radii %g m: built radius / r0 = %.12g, check shows %.9g\n", r0, scale, shown);
  EXPECT_NEAR(shown, scale, 1e-8 * scale);
  EXPECT_NE(r.output.find("to tile the periodic edges"), std::string::npos) << r.output;
  EXPECT_GT(std::fabs(scale - 1.0), 1e-6);  // the jammed tile did need scaling: the value is the generator's
  EXPECT_LT(std::fabs(scale - 1.0), 0.05);
}

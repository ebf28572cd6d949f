// The ocean and bed forces (issue 21): hydrostatic water pressure (a floating slab's freeboard, the push on a
// grounded cliff's front), drag (a block decelerating), basal friction (steady viscous sliding; Coulomb on an
// inclined bed) and the laws themselves.
#include <gtest/gtest.h>

#include <unistd.h>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "physics/basal_friction.hpp"
#include "physics/water_pressure.hpp"
#include "run/run_loop.hpp"
#include "support/scenes.hpp"

using namespace numfrac;
using namespace numfrac::testing;

namespace {

constexpr double kG = 9.81, kIce = 910.0, kWater = 1027.0;

template <int D>
double mean_of(const Particles<D>& p, int c, bool velocity = false) {
  double m = 0.0, s = 0.0;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    m += p.mass[a];
    s += p.mass[a] * (velocity ? p.velocity[a][c] : p.position[a][c]);
  }
  return s / m;
}

// The index of a named force field of the run.
template <int D>
std::size_t field_index(const Simulation<D>& sim, const std::string& name) {
  for (std::size_t f = 0; f < sim.external_forces().size(); ++f)
    if (sim.external_forces().name(f) == name) return f;
  ADD_FAILURE() << "no force field " << name;
  return 0;
}

// ---- the laws ----

TEST(OceanLaws, PatchPressureIsTheMeanOfTheClippedProfile) {
  const HydrostaticPressure law{kWater, kG};
  EXPECT_DOUBLE_EQ(law.on_patch(1.0, 0.0, 0.0), kWater * kG);         // a horizontal patch 1 m deep
  EXPECT_DOUBLE_EQ(law.on_patch(1.0, 0.5, 0.25), kWater * kG * 0.5);  // fully wet band: the centre's depth
  EXPECT_DOUBLE_EQ(law.on_patch(0.0, 0.5, 0.25), 0.0);                // dry
  // Waterline at the band's centre: the wet half's mean depth e/2 times 1/2 of the band: rho g e / 4.
  EXPECT_NEAR(law.on_patch(0.5, 0.5, 0.2), kWater * kG * 0.2 / 4.0, 1e-9);
  // Continuous where the waterline leaves the band.
  EXPECT_NEAR(law.on_patch(0.7, 0.5, 0.2), kWater * kG * 0.2, 1e-9);
  // The band's mean downward gradient (a packing particle's buoyancy per volume): rho_w g times its submerged
  // share, -d/dz_c of the mean pressure.
  EXPECT_DOUBLE_EQ(law.downward_gradient(1.0, 0.5, 0.2), kWater * kG);
  EXPECT_DOUBLE_EQ(law.downward_gradient(0.0, 0.5, 0.2), 0.0);
  EXPECT_NEAR(law.downward_gradient(0.55, 0.5, 0.2), kWater * kG * 0.25 / 0.4, 1e-9);
  for (const double z : {0.35, 0.45, 0.6}) {
    const double dz = 1e-7;  // central differences: exact for the quadratic, ~dz rho g / e at the band's edge
    EXPECT_NEAR(law.downward_gradient(0.55, z, 0.2),
                -(law.on_patch(0.55, z + dz, 0.2) - law.on_patch(0.55, z - dz, 0.2)) / (2.0 * dz), 1e-6 * kWater * kG);
  }
}

TEST(OceanLaws, TideAndSlidingLaws) {
  const SeaLevel tide{2.0, 1.5, 100.0, 0.0};
  EXPECT_DOUBLE_EQ(tide.at(0.0), 2.0);
  EXPECT_NEAR(tide.at(25.0), 3.5, 1e-12);
  EXPECT_NEAR(tide.at(75.0), 0.5, 1e-12);
  EXPECT_DOUBLE_EQ((SeaLevel{-1.0, 0.0, 0.0, 0.0}).at(123.0), -1.0);
  EXPECT_DOUBLE_EQ((LinearSliding{2e6}).stress(0.5), 1e6);
  // Weertman, m = 3: tau = C u^(1/3) far above the floor.
  const WeertmanSliding w{1e5, 3.0, 1e-9};
  EXPECT_NEAR(w.stress(8e-3) / (1e5 * 0.2), 1.0, 1e-9);
  EXPECT_EQ(w.stress(0.0), 0.0);
}

TEST(OceanLaws, InclinedPlaneBed) {
  const double alpha = 0.3;
  // 3D: the plane through (1, 2, 3) rising along x at slope tan(alpha).
  const PlaneBed bed(Vec3{{1.0, 2.0, 3.0}}, Vec3{{-std::sin(alpha), 0.0, std::cos(alpha)}}, 3);
  EXPECT_NEAR(bed.height(2.0, 7.0), 3.0 + std::tan(alpha), 1e-12);
  // A point 0.5 m above the plane along its normal.
  const Vec3 n = bed.normal(0.0, 0.0);
  const Vec<3> above{{1.0 + 0.5 * n[0], 2.0, 3.0 + 0.5 * n[2]}};
  EXPECT_NEAR(bed.gap(above), 0.5, 1e-12);
  // 2D: the vertical is y (the second component of point and normal).
  const PlaneBed line(Vec3{{0.0, -1.0, 0.0}}, Vec3{{0.0, 2.0, 0.0}}, 2);
  EXPECT_NEAR(line.gap(Vec<2>{{5.0, 0.25}}), 1.25, 1e-12);
}

// ---- water pressure ----

// A slab of `rows` lattice rows (triangular, spacing h; in 3D fcc layers) floating in sea water, started
// `offset` of its thickness above its equilibrium, settled by damping.
std::string floating_slab(int dim, double h, int rows, double sea_level) {
  const bool three = dim == 3;
  const double layer = three ? h / std::sqrt(2.0) : h * std::sqrt(3.0) / 2.0;
  const double top = (rows - 1) * layer + 1e-3 * h;
  std::string s = std::string("dimension = ") +
                  (three ? "3\ngravity = [0.0, 0.0, -9.81]" : "2\ngravity = [0.0, -9.81]") + "\n" +
                  ice(three ? "5.0e7" : "1.0e8", three ? "0.2" : "0.3", "damping = 4.0\n") +
                  lattice_table(three ? "fcc" : "triangular", toml_number(h));
  if (three) {
    // fcc cube edge a = h sqrt(2): 5 cells along x and y.
    const double side = 5.0 * h * std::sqrt(2.0) - 0.25 * h;
    s += box_geometry("0.0, 0.0, 0.0", toml_number(side) + ", " + toml_number(side) + ", " + toml_number(top));
  } else {
    // Odd rows shifted by h/2: both kinds of row hold 30 sites.
    s += box_geometry("0.0, 0.0", toml_number(29.5 * h + 1e-3 * h) + ", " + toml_number(top));
  }
  return s + "[ocean]\nsea_level = " + toml_number(sea_level) + "\ndensity = " + toml_number(kWater) + "\n" +
         auto_steps(1) + no_snapshots();
}

template <int D>
void floating_slab_has_its_freeboard(double h, int rows, double offset, double settle) {
  const double layer = D == 3 ? h / std::sqrt(2.0) : h * std::sqrt(3.0) / 2.0;
  const double thickness = rows * layer;  // the lattice's rows, each a layer thick
  const double base = -0.5 * layer;       // the bottom row's lower face
  const double freeboard = (1.0 - kIce / kWater) * thickness;
  // Sea level `offset` of the thickness below the equilibrium: the slab starts too high and sinks to it.
  const double sea_level = base + thickness - freeboard - offset * thickness;
  TestRun<D> run(floating_slab(D, h, rows, sea_level));
  run.sim.set_dt(0.5 * run.sim.step_bound(true).lanczos);
  const Particles<D>& p = run.sim.particles();
  auto top_face = [&] {
    double top = -1e9;
    for (std::size_t a = 0; a < p.n_owned; ++a) top = std::max(top, p.position[a][D - 1]);
    double s = 0.0;
    int n = 0;
    for (std::size_t a = 0; a < p.n_owned; ++a)
      if (p.position[a][D - 1] > top - 0.25 * layer) {
        s += p.position[a][D - 1];
        ++n;
      }
    return s / n + 0.5 * layer;
  };
  // The heave's period is 2 pi sqrt(rho_i H / (rho_w g)); damping 4/s settles it as e^(-2t).
  const double watch = D == 3 ? 0.5 : 1.0;
  const int steps = static_cast<int>(settle / run.sim.dt());
  double worst = 0.0;
  for (int n = 0; n < steps; ++n) {
    run.sim.step(n % 100 == 0);
    if (n % 100 == 0) worst = std::max(worst, run.sim.ledger().relative_imbalance());
  }
  std::array<double, D> settled{};
  for (int c = 0; c < D; ++c) settled[c] = mean_of(p, c);
  const double measured = top_face() - sea_level;
  for (int n = 0; n < static_cast<int>(watch / run.sim.dt()); ++n) run.sim.step(n % 100 == 0);
  double drift = 0.0;
  for (int c = 0; c < D; ++c) drift = std::max(drift, std::fabs(mean_of(p, c) - settled[c]));
  std::printf(
      "%dD floating slab, %zu particles, H = %.4f m: freeboard %.6f m, (1 - rho_i/rho_w) H = %.6f m (%+.3f %%); "
      "drift over %.1f s %.2e m; ledger %.1e\n",
      D, p.n_owned, thickness, measured, freeboard, 100.0 * (measured / freeboard - 1.0), watch, drift, worst);
  EXPECT_NEAR(measured / freeboard, 1.0, 0.01);
  EXPECT_LT(drift, 1e-4 * thickness);
  EXPECT_LT(worst, 1e-4);
}

TEST(WaterPressure, FloatingSlabFreeboard2D) { floating_slab_has_its_freeboard<2>(0.1, 12, 0.05, 5.0); }
TEST(WaterPressure, FloatingSlabFreeboard3D) { floating_slab_has_its_freeboard<3>(0.2, 9, 0.01, 2.5); }

// Two bodies ([bodies.NAME]) on different lattices float side by side: 2D slabs of 6 rows of spacing 0.2 m and
// of 5 rows of 0.25 m, each of its own material, each started 1 % of its thickness above its equilibrium: the water
// pressure finds each particle's lattice by its material, and each slab settles at (1 - rho_i/rho_w) H above the
// sea.
TEST(WaterPressure, TwoFloatingBodiesOnDifferentLatticesEachHaveTheirFreeboard) {
  const std::array<double, 2> spacing{0.2, 0.25};
  const std::array<int, 2> rows{6, 5}, columns{15, 12};
  const double sea_level = 0.0;
  std::array<double, 2> layer{}, thickness{}, freeboard{};
  std::string scene = "dimension = 2\ngravity = [0.0, -9.81]\n" + ice("1.0e8", "0.3", "damping = 4.0\n") +
                      material_table("ice_b", toml_number(kIce), "1.0e8", "0.3", "damping = 4.0\n");
  const std::array<std::string, 2> names{"a", "b"}, materials{"ice", "ice_b"};
  for (int k = 0; k < 2; ++k) {
    layer[k] = spacing[k] * std::sqrt(3.0) / 2.0;
    thickness[k] = rows[k] * layer[k];
    freeboard[k] = (1.0 - kIce / kWater) * thickness[k];
    // The bottom row's centre, half a layer above the base; the base 1 % of H above its equilibrium.
    const double bottom = sea_level + freeboard[k] - thickness[k] + 0.01 * thickness[k] + 0.5 * layer[k];
    scene += "[bodies." + names[k] + "]\nlattice = { type = \"triangular\", spacing = " + toml_number(spacing[k]) +
             ", thickness = 0.1, material = \"" + materials[k] +
             "\" }\nshape = { type = \"box\", min = [0.0, 0.0], "
             "max = [" +
             toml_number((columns[k] - 0.5) * spacing[k] + 1e-3 * spacing[k]) + ", " +
             toml_number((rows[k] - 1) * layer[k] + 1e-3 * spacing[k]) + "] }\noffset = [" + toml_number(4.0 * k) +
             ", " + toml_number(bottom) + "]\n";
  }
  scene += "[ocean]\nsea_level = " + toml_number(sea_level) + "\ndensity = " + toml_number(kWater) + "\n" +
           auto_steps(1) + no_snapshots();
  TestRun<2> run(scene);
  run.sim.set_dt(0.5 * run.sim.step_bound(true).lanczos);
  const Particles<2>& p = run.sim.particles();
  // The heave's period is 2 pi sqrt(rho_i H / (rho_w g)), about 1.9 s; damping 4/s settles it as e^(-2t).
  const int steps = static_cast<int>(2.5 / run.sim.dt());
  for (int n = 0; n < steps; ++n) run.sim.step(false);
  for (int k = 0; k < 2; ++k) {
    auto mine = [&](std::size_t a) { return (p.position[a][0] > 3.5) == (k == 1); };
    double top = -1e9;
    for (std::size_t a = 0; a < p.n_owned; ++a)
      if (mine(a)) top = std::max(top, p.position[a][1]);
    double sum = 0.0;
    int count = 0;
    for (std::size_t a = 0; a < p.n_owned; ++a)
      if (mine(a) && p.position[a][1] > top - 0.25 * layer[k]) {
        sum += p.position[a][1];
        ++count;
      }
    const double measured = sum / count + 0.5 * layer[k] - sea_level;
    std::printf(
        "body %s (spacing %.2f m, %d rows, H = %.4f m, %zu particles in all, %d steps): freeboard %.6f m "
        "against %.6f m (%+.3f %%)\n",
        names[k].c_str(), spacing[k], rows[k], thickness[k], p.n_owned, steps, measured, freeboard[k],
        100.0 * (measured / freeboard[k] - 1.0));
    EXPECT_NEAR(measured / freeboard[k], 1.0, 0.01) << names[k];
  }
}

// A cliff (its base row fixed) standing in water of depth D (above its lower face): the horizontal water force on
// its front half (the particles beyond x = L/2; the back face takes the opposite force) is 1/2 rho_w g D^2 per
// unit width, pointing into the cliff.
template <int D>
void cliff_front_force(double depth_in_layers) {
  const double h = 0.1;
  const bool three = D == 3;
  const double layer = three ? h / std::sqrt(2.0) : h * std::sqrt(3.0) / 2.0;
  const int rows = 40;
  const double top = (rows - 1) * layer + 1e-3 * h;
  const double length = three ? 4.0 * h * std::sqrt(2.0) : 10.0 * h;
  const double width = three ? 3.0 * h * std::sqrt(2.0) : 0.0;
  const double base = -0.5 * layer;
  const double depth = depth_in_layers * layer;
  std::string s = std::string("dimension = ") +
                  (three ? "3\ngravity = [0.0, 0.0, -9.81]" : "2\ngravity = [0.0, -9.81]") + "\n" +
                  ice("1.0e9", three ? "0.2" : "0.3", "damping = 0.0\n") +
                  lattice_table(three ? "fcc" : "triangular", toml_number(h));
  if (three) {
    // Periodic across y: a front without lateral edges, width the cell's length.
    s += box_geometry("0.0, 0.0, 0.0", toml_number(length) + ", " + toml_number(width) + ", " + toml_number(top),
                      "periodic = [\"y\"]\n");
    s += fixed_group("base", "-1.0, -1.0, -1.0", "10.0, 10.0, " + toml_number(0.5 * layer));
    s += "[ocean]\n";
  } else {
    s += box_geometry("0.0, 0.0", toml_number(length) + ", " + toml_number(top));
    s += fixed_group("base", "-1.0, -1.0", "10.0, " + toml_number(0.5 * layer));
    s += "[ocean]\n";
  }
  s += "sea_level = " + toml_number(base + depth) + "\n" + auto_steps(1) + no_snapshots();
  TestRun<D> run(s);
  run.sim.set_dt(0.5 * run.sim.step_bound(true).lanczos);
  run.sim.step(true);
  const Particles<D>& p = run.sim.particles();
  const std::vector<Vec<D>>& f = run.sim.external_forces().field_force(field_index(run.sim, "water_pressure"));
  Vec<D> total{};
  for (std::size_t k = 0; k < p.n_owned; ++k)
    if (p.initial_position[k][0] > 0.5 * length) total += f[k];
  // Per unit width: 2D the thickness (the lattice's default, one spacing); 3D the periodic cell's width.
  const double per_width = three ? width : h;
  const double expected = 0.5 * kWater * kG * depth * depth;
  std::printf(
      "%dD cliff, water depth %.3f m (%.2f layers): F_x / width = %.2f N/m, 1/2 rho_w g D^2 = %.2f N/m "
      "(%+.3f %%)\n",
      D, depth, depth_in_layers, -total[0] / per_width, expected, 100.0 * (-total[0] / per_width / expected - 1.0));
  EXPECT_NEAR(-total[0] / per_width / expected, 1.0, 0.02);
}

TEST(WaterPressure, CliffFrontForce2D) {
  cliff_front_force<2>(30.0);  // the waterline between two rows' faces
  cliff_front_force<2>(29.5);  // the waterline through a row: its submerged share
}
TEST(WaterPressure, CliffFrontForce3D) {
  cliff_front_force<3>(30.0);
  cliff_front_force<3>(29.5);
}

// ---- drag ----

// A 2D block moving at v0 through still water (fully submerged, no pressure, no gravity): every particle has
// the same area and mass, so the block stays rigid and follows dv/dt = -k v^2, k = 1/2 rho_w C_d A / m:
// v(t) = v0 / (1 + k v0 t). With a linear part only, v = v0 exp(-lambda A t / m).
TEST(Drag, BlockDeceleratesAsTheQuadraticLaw) {
  const double h = 0.1, v0 = 2.0, cd = 0.8;
  const std::string block = "dimension = 2\n" + ice("1.0e8", "0.3", "damping = 0.0\n") +
                            lattice_table("triangular", toml_number(h)) + box_geometry("0.0, 0.0", "1.0, 0.5") +
                            "[groups.all]\nregion = { type = \"box\", min = [-1.0, -1.0], max = [2.0, 2.0] }\n"
                            "initial_velocity = [" +
                            toml_number(v0) + ", 0.0]\n" + auto_steps(1) + no_snapshots();
  {
    TestRun<2> run(block + "[ocean]\nsea_level = 10.0\npressure = false\ndrag = { coefficient = " + toml_number(cd) +
                   " }\n");
    run.sim.set_dt(0.5 * run.sim.step_bound(true).lanczos);
    const Particles<2>& p = run.sim.particles();
    const double area = 2.0 * p.radius[0] * h, mass = p.mass[0];
    const double k = 0.5 * kWater * cd * area / mass;
    double worst = 0.0, worst_ledger = 0.0;
    const double end = 3.0 / (k * v0);  // v falls to v0 / 4
    const int steps = static_cast<int>(end / run.sim.dt());
    for (int n = 1; n <= steps; ++n) {
      run.sim.step(n % 50 == 0);
      if (n % 50 == 0) worst_ledger = std::max(worst_ledger, run.sim.ledger().relative_imbalance());
      if (n % 200 != 0 && n != steps) continue;
      // v(t - dt/2) is in the particles after the step to t.
      const double t = (n - 0.5) * run.sim.dt();
      worst = std::max(worst, std::fabs(mean_of(p, 0, true) / (v0 / (1.0 + k * v0 * t)) - 1.0));
    }
    const EnergyLedger& l = run.sim.ledger();
    std::printf(
        "quadratic drag: v(t) against v0/(1 + k v0 t) to v0/4, worst %.2e; drag work %.4e J, "
        "kinetic energy lost %.4e J; ledger %.1e\n",
        worst, l.field_work.at(0), l.initial_total - l.kinetic() - l.elastic, worst_ledger);
    EXPECT_LT(worst, 0.02);
    ASSERT_EQ(l.field_names.at(0), "drag");
    EXPECT_LT(l.field_work[0], 0.0);
    EXPECT_NEAR(l.field_work[0], l.kinetic() + l.elastic - l.initial_total, 1e-6 * l.initial_total);
    EXPECT_LT(worst_ledger, 1e-6);
  }
  {
    const double lambda = 50.0;
    TestRun<2> run(block + "[ocean]\nsea_level = 10.0\npressure = false\ndrag = { linear = " + toml_number(lambda) +
                   " }\n");
    run.sim.set_dt(0.5 * run.sim.step_bound(true).lanczos);
    const Particles<2>& p = run.sim.particles();
    const double rate = lambda * 2.0 * p.radius[0] * h / p.mass[0];
    const int steps = static_cast<int>(1.0 / rate / run.sim.dt());
    for (int n = 1; n <= steps; ++n) run.sim.step(false);
    const double t = (steps - 0.5) * run.sim.dt();
    std::printf("linear drag: v / (v0 exp(-rate t)) = %.5f\n", mean_of(p, 0, true) / (v0 * std::exp(-rate * t)));
    EXPECT_NEAR(mean_of(p, 0, true) / (v0 * std::exp(-rate * t)), 1.0, 0.02);
  }
}

// ---- basal friction ----

// A slab on a bed with linear viscous friction, gravity tilted by alpha: it reaches the steady sliding speed
// u = rho_i g H sin(alpha) / beta (H: the slab's mass per bed area over rho_i: its rows times their spacing).
TEST(BasalFriction, LinearViscousSlidingReachesItsSteadySpeed) {
  const double h = 0.1, alpha = 5.0 * M_PI / 180.0, beta = 2.0e4;
  const int rows = 6;
  const double layer = h * std::sqrt(3.0) / 2.0;
  const double thickness = rows * layer;
  const std::string scene =
      "dimension = 2\ngravity = [" + toml_number(kG * std::sin(alpha)) + ", " + toml_number(-kG * std::cos(alpha)) +
      "]\n" + ice("1.0e8", "0.3", "damping = 0.0\n") + lattice_table("triangular", toml_number(h)) +
      box_geometry("0.0, 0.0", toml_number(19.5 * h + 1e-4) + ", " + toml_number((rows - 1) * layer + 1e-4)) +
      "[contacts]\nrestitution = 0.2\n[bed]\nplane = { point = [0.0, " + toml_number(-0.5 * h) +
      "], normal = [0.0, 1.0] }\nfriction = { law = \"linear\", beta = " + toml_number(beta) + " }\n" + auto_steps(1) +
      no_snapshots();
  TestRun<2> run(scene);
  run.sim.set_dt(0.3 * run.sim.step_bound(true).lanczos);
  const Particles<2>& p = run.sim.particles();
  const double expected = kIce * kG * thickness * std::sin(alpha) / beta;
  const double tau = kIce * thickness / beta;  // the approach's time constant
  const double t_end = 12.0 * tau;
  const int steps = static_cast<int>(t_end / run.sim.dt());
  // The mean over the last 2 tau (the elastic slab's shear vibrations average out).
  const int from = static_cast<int>((t_end - 2.0 * tau) / run.sim.dt());
  double sum = 0.0, worst = 0.0;
  int count = 0;
  for (int n = 0; n < steps; ++n) {
    run.sim.step(n % 50 == 0);
    if (n % 50 == 0) worst = std::max(worst, run.sim.ledger().relative_imbalance());
    if (n >= from) {
      sum += mean_of(p, 0, true);
      ++count;
    }
  }
  const double u = sum / count;
  const EnergyLedger& l = run.sim.ledger();
  std::printf(
      "viscous sliding: u = %.6f m/s, rho_i g H sin(alpha)/beta = %.6f m/s (%+.3f %%); basal friction work "
      "%.4e J; ledger %.1e\n",
      u, expected, 100.0 * (u / expected - 1.0), l.field_work.at(0), worst);
  EXPECT_NEAR(u / expected, 1.0, 0.02);
  EXPECT_LT(l.field_work.at(0), 0.0);
  EXPECT_LT(worst, 1e-4);
}

// The same slab on a real bed, beta = 1e10 Pa s/m, at the default step: dt beta a_b / m is far above the explicit
// bound 2, so the friction is implicit (docs/models/basal-friction.md). With mass-proportional damping g (which
// resists the sliding as well) the steady speed is u = rho_i g_n H sin(alpha) / (beta + g rho_i H); the damping
// ends the slab's elastic vibrations (their velocities are 1e4 u) within the run. Only the bottom particles that
// touch the bed (gap <= radius) take friction: their mean speed is u = M g sin(alpha) / (beta a_b n + g M) over
// the n touching (the force balance of the whole slab once it no longer accelerates). The slab above still creeps
// relative to its bottom row (rows 1 to 5 move 2.4 % to 12 % faster at 0.3 s; the strain that the bed holds
// relaxes over a time of order beta L^2 / (E H) ~ 1e2 s), so the whole slab's mean speed is +5.25 % above u at
// 0.3 s and still +5.23 % at 2 s: it is printed, not asserted.
TEST(BasalFriction, RealBetaSlidesAtItsSteadySpeedAtTheDefaultStep) {
  const double h = 0.1, alpha = 5.0 * M_PI / 180.0, beta = 1.0e10, damping = 200.0;
  const int rows = 6;
  const double layer = h * std::sqrt(3.0) / 2.0;
  const std::string scene =
      "dimension = 2\ngravity = [" + toml_number(kG * std::sin(alpha)) + ", " + toml_number(-kG * std::cos(alpha)) +
      "]\n" + ice("1.0e8", "0.3", "damping = " + toml_number(damping) + "\n") +
      lattice_table("triangular", toml_number(h)) +
      box_geometry("0.0, 0.0", toml_number(19.5 * h + 1e-4) + ", " + toml_number((rows - 1) * layer + 1e-4)) +
      "[contacts]\nrestitution = 0.2\n[bed]\nplane = { point = [0.0, " + toml_number(-0.5 * h) +
      "], normal = [0.0, 1.0] }\nfriction = { law = \"linear\", beta = " + toml_number(beta) + " }\n" + auto_steps(1) +
      no_snapshots();
  TestRun<2> run(scene);
  run.sim.set_dt(0.5 * run.sim.step_bound(true).lanczos);  // dt = "auto": time.safety 0.5 x the critical step
  const Particles<2>& p = run.sim.particles();
  const double dt = run.sim.dt();
  // A bottom particle's x = dt beta a_b / m, a_b = h (per unit thickness), m = rho_i h layer.
  const double x = dt * beta / (kIce * layer);
  const int steps = static_cast<int>(0.3 / dt);
  double worst = 0.0, fastest = 0.0;
  for (int n = 0; n < steps; ++n) {
    run.sim.step(n % 50 == 0);
    if (n % 50 == 0) worst = std::max(worst, run.sim.ledger().relative_imbalance());
  }
  double total_mass = 0.0, touching_mass = 0.0, touching_momentum = 0.0;
  int touching = 0;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    fastest = std::max(fastest, norm(p.velocity[a]));
    total_mass += p.mass[a];
    if (p.position[a][1] + 0.5 * h <= p.radius[a]) {
      ++touching;
      touching_mass += p.mass[a];
      touching_momentum += p.mass[a] * p.velocity[a][0];
    }
  }
  // a_b = h t per bottom particle, t the 2D lattice's thickness: m = rho_i h layer t (all lattice particles have
  // the same mass, so the touching particles' mean is the mean of theirs).
  const double basal_area = p.mass[0] / (kIce * layer);
  const double expected = total_mass * kG * std::sin(alpha) / (beta * basal_area * touching + damping * total_mass);
  const double u = touching_momentum / touching_mass, slab = mean_of(p, 0, true);
  const EnergyLedger& l = run.sim.ledger();
  std::printf(
      "real beta: dt = %.3e s, x = dt beta a_b / m = %.3e; %d particles touch the bed; their mean speed u = %.6e "
      "m/s, expected %.6e m/s (%+.2e); the whole slab's mean %.6e m/s (%+.3f %%, still creeping); fastest "
      "particle %.3e m/s; basal friction work %.4e J; ledger %.1e\n",
      dt, x, touching, u, expected, u / expected - 1.0, slab, 100.0 * (slab / expected - 1.0), fastest,
      l.field_work.at(0), worst);
  EXPECT_GT(x, 100.0);      // the explicit law's bound is x < 2
  EXPECT_GE(touching, 19);  // of the bottom row's 20
  EXPECT_NEAR(u / expected, 1.0, 1e-4);
  EXPECT_LT(fastest, 10.0 * expected);  // an unstable step would reach g dt = 1e4 u in one step
  EXPECT_LT(l.field_work.at(0), 0.0);
  EXPECT_LT(worst, 1e-6);
}

// Weertman sliding, tau_b = C |u|^(1/m - 1) u (C = 2e4 Pa (s/m)^(1/3), m = 3, a floor u_f = 1e-9 m/s far below u),
// of the same slab (E = 1e9 Pa, so that its shear along the bed relaxes within the run) at the default step: at the
// steady speed u = 8.2e-6 m/s the law's secant is tau_b / u = 4.9e7 Pa s/m, so a bottom particle's
// x = dt (tau_b / u) a_b / m is 19, far above the explicit bound 2. The implicit update takes the secant at the
// previous step's speed, a fixed-point iteration u_n = (F / (C a_b)) u_(n-1)^(1 - 1/m) that contracts by 1 - 1/m
// per step. Steady: the touching particles' friction and the damping on all carry the slab's weight along the
// bed, n a_b tau_b(u) + g M u = M g sin(alpha) (solved for u by bisection); the bottom row's speeds spread by
// +-60 % at 0.03 s as the slab shears and settle to +-2e-5 by 0.25 s.
TEST(BasalFriction, WeertmanSlidesAtItsSteadySpeedAtTheDefaultStep) {
  const double h = 0.1, alpha = 5.0 * M_PI / 180.0, c = 2.0e4, m = 3.0, floor = 1e-9, damping = 200.0;
  const int rows = 6;
  const double layer = h * std::sqrt(3.0) / 2.0;
  const std::string scene =
      "dimension = 2\ngravity = [" + toml_number(kG * std::sin(alpha)) + ", " + toml_number(-kG * std::cos(alpha)) +
      "]\n" + ice("1.0e9", "0.3", "damping = " + toml_number(damping) + "\n") +
      lattice_table("triangular", toml_number(h)) +
      box_geometry("0.0, 0.0", toml_number(19.5 * h + 1e-4) + ", " + toml_number((rows - 1) * layer + 1e-4)) +
      "[contacts]\nrestitution = 0.2\n[bed]\nplane = { point = [0.0, " + toml_number(-0.5 * h) +
      "], normal = [0.0, 1.0] }\nfriction = { law = \"weertman\", c = " + toml_number(c) + ", m = " + toml_number(m) +
      ", velocity_floor = " + toml_number(floor) + " }\n" + auto_steps(1) + no_snapshots();
  TestRun<2> run(scene);
  run.sim.set_dt(0.5 * run.sim.step_bound(true).lanczos);  // dt = "auto"
  const Particles<2>& p = run.sim.particles();
  const double dt = run.sim.dt();
  const int steps = static_cast<int>(0.25 / dt);
  double worst = 0.0;
  for (int n = 0; n < steps; ++n) {
    run.sim.step(n % 50 == 0);
    if (n % 50 == 0) worst = std::max(worst, run.sim.ledger().relative_imbalance());
  }
  double total_mass = 0.0, touching_mass = 0.0, touching_momentum = 0.0, slowest = 1e300, fastest = 0.0;
  int touching = 0;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    total_mass += p.mass[a];
    if (p.position[a][1] + 0.5 * h <= p.radius[a]) {
      ++touching;
      touching_mass += p.mass[a];
      touching_momentum += p.mass[a] * p.velocity[a][0];
      slowest = std::min(slowest, p.velocity[a][0]);
      fastest = std::max(fastest, p.velocity[a][0]);
    }
  }
  const double basal_area = p.mass[0] / (kIce * layer);  // h t: each bottom particle's share of the bed
  const WeertmanSliding law{c, m, floor};
  // n a_b tau_b(u) + g M u rises with u: bisection between 0 and the speed at which friction alone would carry it.
  const double weight = total_mass * kG * std::sin(alpha);
  double lo = 0.0, hi = 2.0 * std::pow(weight / (touching * basal_area * c), m);
  for (int k = 0; k < 200; ++k) {
    const double mid = 0.5 * (lo + hi);
    (touching * basal_area * law.stress(mid) + damping * total_mass * mid < weight ? lo : hi) = mid;
  }
  const double expected = 0.5 * (lo + hi);
  const double u = touching_momentum / touching_mass;
  // The explicit law's measure of stiffness at the steady speed: x = dt (tau_b / u) a_b / m.
  const double x = dt * law.stress_over_speed(expected) * basal_area / p.mass[0];
  const EnergyLedger& l = run.sim.ledger();
  std::printf(
      "weertman: dt = %.3e s, x = dt (tau_b/u) a_b / m = %.3e at the steady speed; %d particles touch the bed; "
      "their mean speed u = %.6e m/s (%.6e to %.6e), expected %.6e m/s (%+.2e); the whole slab's mean %.6e m/s "
      "(%+.3f %%); basal friction work %.4e J; ledger %.1e\n",
      dt, x, touching, u, slowest, fastest, expected, u / expected - 1.0, mean_of(p, 0, true),
      100.0 * (mean_of(p, 0, true) / expected - 1.0), l.field_work.at(0), worst);
  EXPECT_GT(x, 10.0);       // the explicit law's bound is x < 2
  EXPECT_GE(touching, 19);  // of the bottom row's 20
  EXPECT_NEAR(u / expected, 1.0, 1e-4);
  EXPECT_NEAR(mean_of(p, 0, true) / expected, 1.0, 1e-3);
  EXPECT_LT(l.field_work.at(0), 0.0);
  EXPECT_LT(worst, 1e-6);
}

// One disc that cannot turn, on a bed inclined by alpha with Coulomb friction mu: it sticks when
// tan(alpha) < mu and slides with a = g (sin(alpha) - mu cos(alpha)) when tan(alpha) > mu.
TEST(BasalFriction, CoulombOnAnInclinedBedSticksOrSlides) {
  const double mu = 0.4, r = 0.005;
  for (const double alpha_deg : {15.0, 30.0}) {
    const double alpha = alpha_deg * M_PI / 180.0;
    // The bed through (0, -r) falling towards +x; the disc at the origin touches it.
    const std::string scene =
        "dimension = 2\ngravity = [0.0, -9.81]\n" + rock() + lattice_table("triangular", "0.01") +
        box_geometry("0.0, 0.0", "0.001, 0.001") +
        "[contacts]\nstiffness = 1.0e5\nrestitution = 0.2\n[bed]\nplane = { point = [" +
        toml_number(-r * std::sin(alpha)) + ", " + toml_number(-r * std::cos(alpha)) + "], normal = [" +
        toml_number(std::sin(alpha)) + ", " + toml_number(std::cos(alpha)) +
        "] }\nfriction = { law = \"coulomb\", coefficient = " + toml_number(mu) +
        " }\n[groups.disc]\nregion = { type = \"box\", min = [-1.0, -1.0], max = [1.0, 1.0] }\nrz = \"fixed\"\n"
        "rotation_about = \"particle\"\n" +
        auto_steps(1) + no_snapshots();
    TestRun<2> run(scene);
    run.sim.set_dt(0.1 * run.sim.step_bound(true).lanczos);
    const Particles<2>& p = run.sim.particles();
    const double t1 = 0.02, t2 = 0.1;
    const int n1 = static_cast<int>(t1 / run.sim.dt()), n2 = static_cast<int>(t2 / run.sim.dt());
    // The speed along the slope, down it.
    auto along = [&] { return p.velocity[0][0] * std::cos(alpha) - p.velocity[0][1] * std::sin(alpha); };
    double v1 = 0.0;
    for (int n = 0; n < n2; ++n) {
      run.sim.step(false);
      if (n + 1 == n1) v1 = along();
    }
    const double a = (along() - v1) / ((n2 - n1) * run.sim.dt());
    const bool slides = std::tan(alpha) > mu;
    const double expected = slides ? kG * (std::sin(alpha) - mu * std::cos(alpha)) : 0.0;
    std::printf("Coulomb bed %.0f deg (tan %.3f, mu %.2f): a = %.5f m/s^2, expected %.5f\n", alpha_deg, std::tan(alpha),
                mu, a, expected);
    if (slides) EXPECT_NEAR(a / expected, 1.0, 0.02);
    else EXPECT_LT(std::fabs(along()), 1e-3 * kG * std::sin(alpha) * t2);
  }
}

// The bed of a flow-line profile as the contact surface ([bed] surface = "raster"): a bonded block of ice on a bed
// that falls by alpha = 20 degrees (the profile's bed column) moves as on the plane bed through the same points,
// lowered by a particle radius along its normal, to round-off, whether it slides (Coulomb mu = 0.2 < tan alpha)
// or holds (mu = 0.5). (The lattice's bottom is a staircase on the slope, so the block lands, rocks and rings
// rather than sliding as one rigid body: the analytic law of a sliding particle is the plane bed's test above.)
TEST(BasalFriction, RasterBedUnderAnInclinedBlockActsAsItsPlane) {
  const double alpha = 20.0 * M_PI / 180.0, spacing = 0.05, r = 0.5 * spacing;
  const std::filesystem::path profile =
      std::filesystem::temp_directory_path() / ("numfrac_incline_" + std::to_string(::getpid()) + ".csv");
  {
    // Ice 0.2 m thick over x in [0, 0.5]; beyond, the bed goes on without ice, for the block to slide onto.
    std::ofstream csv(profile);
    csv << "x,surface,bed\n";
    for (const double x : {0.0, 0.25, 0.5, 0.5001, 2.0}) {
      const double bed = -x * std::tan(alpha);
      csv << toml_number(x) << "," << toml_number(bed + (x <= 0.5 ? 0.2 : 0.0)) << "," << toml_number(bed) << "\n";
    }
  }
  const std::string head = "dimension = 2\ngravity = [0.0, -9.81]\n" + material_table("ice", "910.0", "2.0e7", "0.3") +
                           lattice_table("triangular", toml_number(spacing)) + "[geometry]\nprofile = \"" +
                           profile.string() + "\"\n[contacts]\nmodel = \"linear\"\nrestitution = 0.2\n";
  const std::string tail = auto_steps(1) + no_snapshots();
  std::vector<double> speed;
  for (const double mu : {0.2, 0.5}) {
    const std::string friction = "friction = { law = \"coulomb\", coefficient = " + toml_number(mu) + " }\n";
    TestRun<2> raster(head + "[bed]\nsurface = \"raster\"\n" + friction + tail);
    TestRun<2> plane(head + "[bed]\nplane = { point = [0.0, " + toml_number(-r / std::cos(alpha)) + "], normal = [" +
                     toml_number(std::sin(alpha)) + ", " + toml_number(std::cos(alpha)) + "] }\n" + friction + tail);
    const double dt = 0.3 * raster.sim.step_bound(true).lanczos;
    raster.sim.set_dt(dt);
    plane.sim.set_dt(dt);
    // The block's mean speed down the slope after 0.15 s.
    auto along = [&](const Particles<2>& p) {
      return mean_of(p, 0, true) * std::cos(alpha) - mean_of(p, 1, true) * std::sin(alpha);
    };
    std::size_t touching = 0;
    for (int n = 0; n < static_cast<int>(0.15 / dt); ++n) {
      raster.sim.step(false);
      plane.sim.step(false);
      touching = std::max(touching, raster.sim.contacts_touching());
    }
    const double v = along(raster.sim.particles());
    speed.push_back(v);
    std::printf(
        "raster bed, %zu particles, 20 deg, mu %.2f: speed down the slope %.5f m/s (plane bed %+.2e), up "
        "to %zu particles on the bed\n",
        raster.sim.particles().n_owned, mu, v, along(plane.sim.particles()) - v, touching);
    EXPECT_GE(touching, 3u);
    EXPECT_NEAR(along(plane.sim.particles()), v, 1e-9 + 1e-9 * std::fabs(v));
    const Particles<2>& a = raster.sim.particles();
    const Particles<2>& b = plane.sim.particles();
    double worst = 0.0;
    for (std::size_t k = 0; k < a.n_owned; ++k) worst = std::max(worst, norm(a.position[k] - b.position[k]));
    EXPECT_LT(worst, 1e-9) << "m: the largest distance between the two runs' particles";
  }
  // It slides with mu = 0.2, and faster than with mu = 0.5.
  EXPECT_GT(speed[0], 0.5 * kG * (std::sin(alpha) - 0.2 * std::cos(alpha)) * 0.1);
  EXPECT_GT(speed[0], 2.0 * speed[1]);
  std::filesystem::remove(profile);
}

// An Esri ASCII grid (GDAL's AAIGrid, no coordinate system): nx x ny nodes from (x0, y0) at spacing `cell`, node
// (i, j) at (x0 + i cell, y0 + j cell) holding value(x, y) (NaN: no data).
template <class F>
void write_ascii_grid(const std::filesystem::path& path, double x0, double y0, double cell, int nx, int ny, F value) {
  // GDAL reads a grid with decimals as Float32 unless told otherwise (a configuration option it takes from the
  // environment): these tests want the values to the last bit.
  ::setenv("AAIGRID_DATATYPE", "Float64", 1);
  std::ofstream out(path);
  out << "ncols " << nx << "\nnrows " << ny << "\nxllcorner " << toml_number(x0 - 0.5 * cell) << "\nyllcorner "
      << toml_number(y0 - 0.5 * cell) << "\ncellsize " << toml_number(cell) << "\nNODATA_value -9999\n";
  for (int j = ny - 1; j >= 0; --j) {
    for (int i = 0; i < nx; ++i) {
      const double v = value(x0 + i * cell, y0 + j * cell);
      out << (std::isnan(v) ? std::string("-9999") : toml_number(v)) << (i + 1 < nx ? " " : "\n");
    }
  }
}

// beta from a map raster ([bed] friction.beta = "NAME", a [geometry.fields] field): a 3D slab on a flat raster bed,
// gravity tilted by alpha along x, cut along the flow into two halves (a strip of no-data nodes of the surface
// raster between them) whose beta differs (1e5 Pa s/m for y < 0, 2e5 for y > 0): each half reaches its own
// steady speed u = rho_i g H sin(alpha) / beta.
TEST(BasalFriction, BetaFromARasterGivesEachHalfItsSlidingSpeed) {
  const double h = 0.1, alpha = 5.0 * M_PI / 180.0, beta_low = 1.0e5, beta_high = 2.0e5;
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("numfrac_beta_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  // Nodes every h over x in [-0.2, 1.2], y in [-0.7, 0.7]; ice 0.35 m thick on a bed at 0 over x in [0, 1],
  // except the nodes |y| <= 0.1 (their cells, |y| < 0.2, hold none).
  const int nx = 15, ny = 15;
  const double x0 = -0.2, y0 = -0.7;
  auto ice_at = [&](double x, double y) { return x > -1e-9 && x < 1.0 + 1e-9 && std::fabs(y) > 0.15; };
  write_ascii_grid(dir / "surface.asc", x0, y0, h, nx, ny,
                   [&](double x, double y) { return ice_at(x, y) ? 0.35 : NAN; });
  write_ascii_grid(dir / "bed.asc", x0, y0, h, nx, ny, [](double, double) { return 0.0; });
  write_ascii_grid(dir / "beta.asc", x0, y0, h, nx, ny, [&](double, double y) {
    return y < -0.05 ? beta_low : y > 0.05 ? beta_high : 0.0;
  });
  const std::string scene =
      "dimension = 3\ngravity = [" + toml_number(kG * std::sin(alpha)) + ", 0.0, " +
      toml_number(-kG * std::cos(alpha)) + "]\n" + ice("1.0e8", "0.3", "damping = 0.0\n") +
      lattice_table("simple_cubic", toml_number(h)) + "[geometry]\nraster = { surface = \"" +
      (dir / "surface.asc").string() + "\", bed = \"" + (dir / "bed.asc").string() +
      "\", window = [-0.2, -0.7, 1.2, 0.7] }\n[geometry.fields]\nbeta = \"" + (dir / "beta.asc").string() +
      "\"\n[contacts]\nrestitution = 0.2\n[bed]\nsurface = \"raster\"\nfriction = { law = \"linear\", beta = "
      "\"beta\" }\n" +
      auto_steps(1) + no_snapshots();
  TestRun<3> run(scene);
  run.sim.set_dt(0.3 * run.sim.step_bound(true).lanczos);
  const Particles<3>& p = run.sim.particles();
  // Per half (0: y < 0, 1: y > 0): its mass, its particles in the bottom layer (each on h^2 of bed) and H, the
  // mass per bed area over rho_i.
  double bottom_z = 1e300;
  for (std::size_t a = 0; a < p.n_owned; ++a) bottom_z = std::min(bottom_z, p.position[a][2]);
  std::array<double, 2> mass{}, on_bed{}, height{}, expected{}, sum{};
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    const int half = p.position[a][1] > 0.0 ? 1 : 0;
    mass[half] += p.mass[a];
    if (p.position[a][2] < bottom_z + 0.5 * h) on_bed[half] += 1.0;
  }
  const std::array<double, 2> beta{beta_low, beta_high};
  for (int k = 0; k < 2; ++k) {
    height[k] = mass[k] / (kIce * on_bed[k] * h * h);
    expected[k] = kIce * kG * height[k] * std::sin(alpha) / beta[k];
  }
  const double tau = kIce * std::max(height[0], height[1]) / beta_low;  // the slower approach's time constant
  const double t_end = 12.0 * tau;
  const int steps = static_cast<int>(t_end / run.sim.dt());
  const int from = static_cast<int>((t_end - 2.0 * tau) / run.sim.dt());
  int count = 0;
  for (int n = 0; n < steps; ++n) {
    run.sim.step(false);
    if (n < from) continue;
    std::array<double, 2> momentum{};
    for (std::size_t a = 0; a < p.n_owned; ++a)
      momentum[p.position[a][1] > 0.0 ? 1 : 0] += p.mass[a] * p.velocity[a][0];
    for (int k = 0; k < 2; ++k) sum[k] += momentum[k] / mass[k];
    ++count;
  }
  for (int k = 0; k < 2; ++k) {
    const double u = sum[k] / count;
    std::printf(
        "beta from a raster, half %d (%zu particles in all, %d steps, H = %.4f m, beta %.0f): u = %.6f m/s, "
        "rho_i g H sin(alpha)/beta = %.6f m/s (%+.3f %%)\n",
        k, p.n_owned, steps, height[k], beta[k], u, expected[k], 100.0 * (u / expected[k] - 1.0));
    EXPECT_NEAR(u / expected[k], 1.0, 0.02) << "half " << k;
  }
  std::filesystem::remove_all(dir);
}

// Velocities from map rasters: an inflow group (velocity_fields) holds each of its particles at the field's velocity
// at its initial map point, plus the group's constant; an initial-velocity group (initial_velocity_fields) starts
// its particles at the field's value plus initial_velocity. The field varies across the flow, u = 0.01 + 0.02 y
// (m/s; bilinear, so interpolation gives it exactly).
TEST(Inflow, VelocityFromARasterHoldsTheUpstreamEnd) {
  const double h = 0.1;
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("numfrac_inflow_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const int nx = 25, ny = 11;
  const double x0 = -0.2, y0 = -0.5;
  auto speed = [](double y) { return 0.01 + 0.02 * y; };
  write_ascii_grid(dir / "surface.asc", x0, y0, h, nx, ny, [](double, double) { return 0.25; });
  write_ascii_grid(dir / "bed.asc", x0, y0, h, nx, ny, [](double, double) { return 0.0; });
  write_ascii_grid(dir / "u.asc", x0, y0, h, nx, ny, [&](double, double y) { return speed(y); });
  const std::string scene =
      "dimension = 3\n" + ice("1.0e8", "0.3", "damping = 0.0\n") + lattice_table("simple_cubic", toml_number(h)) +
      "[geometry]\nraster = { surface = \"" + (dir / "surface.asc").string() + "\", bed = \"" +
      (dir / "bed.asc").string() + "\", window = [0.0, -0.4, 2.0, 0.4] }\n[geometry.fields]\nu = \"" +
      (dir / "u.asc").string() +
      "\"\n[groups.inflow]\nregion = { type = \"box\", min = [-1.0, -1.0, -1.0], max = [0.15, 1.0, 1.0] }\n"
      "velocity = [0.0, 0.0, 0.001]\nvelocity_fields = { x = \"u\" }\n"
      "[groups.moving]\nregion = { type = \"box\", min = [1.5, -1.0, -1.0], max = [3.0, 1.0, 1.0] }\n"
      "initial_velocity = [0.0, 0.002, 0.0]\ninitial_velocity_fields = { x = \"u\" }\n" +
      auto_steps(1) + no_snapshots();
  TestRun<3> run(scene);
  const Particles<3>& p = run.sim.particles();
  std::size_t held = 0, started = 0;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    if (p.position[a][0] < 1.5) continue;
    ++started;
    EXPECT_NEAR(p.velocity[a][0], speed(p.position[a][1]), 1e-15);
    EXPECT_NEAR(p.velocity[a][1], 0.002, 1e-15);
  }
  std::vector<Vec<3>> start(p.position.begin(), p.position.begin() + static_cast<std::ptrdiff_t>(p.n_owned));
  run.sim.set_dt(0.3 * run.sim.step_bound(true).lanczos);
  const int steps = 200;
  for (int n = 0; n < steps; ++n) run.sim.step(false);
  const double t = steps * run.sim.dt();
  double worst = 0.0;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    if (start[a][0] > 0.15) continue;
    ++held;
    const Vec<3> expected{{speed(start[a][1]) * t, 0.0, 0.001 * t}};
    worst = std::max(worst, norm(p.position[a] - start[a] - expected));
  }
  std::printf(
      "inflow from a raster: %zu particles held, %zu started moving; largest distance from x0 + u(y0) t "
      "after %d steps: %.2e m\n",
      held, started, steps, worst);
  EXPECT_GE(held, 9u * 3u);
  EXPECT_GE(started, 9u * 3u);
  EXPECT_LT(worst, 1e-12);
  std::filesystem::remove_all(dir);
}

// The shipped 3D terminus (scenes/glacier_terminus_3d.toml) at twice its spacing (about 6000 particles), 100
// steps (1.45 s): it sets up with every ocean and bed force (water pressure, drag, basal friction with beta from a
// raster, the raster bed as its contact surface, the inflow from a raster) and runs stably: the base (its lattice
// rows up to a layer above the sloping bed) starts landing on the bed, the water's vertical total is the uplift
// rho_w g V_sub of the submerged ice (V_sub counted by particle centres, within 10 %), the front is pushed
// upstream, drag and basal friction dissipate, and the inflow end moves at its speed.
TEST(GlacierScenes, Terminus3DRunsWithEveryOceanAndBedForce) {
  const Scene scene =
      read_scene_file(std::string(NUMFRAC_SOURCE_DIR) + "/scenes/glacier_terminus_3d.toml", {"lattice.spacing=60.0"});
  Simulation<3> sim(scene, build_body<3>(scene));
  sim.set_dt(scene.time.safety * sim.step_bound(true).lanczos);
  const ExternalForces<3>& fields = sim.external_forces();
  const std::size_t pressure = field_index(sim, "water_pressure"), drag = field_index(sim, "drag"),
                    friction = field_index(sim, "basal_friction");
  const Particles<3>& p = sim.particles();
  std::vector<Vec<3>> start(p.position.begin(), p.position.begin() + static_cast<std::ptrdiff_t>(p.n_owned));
  double submerged_volume = 0.0;
  for (std::size_t a = 0; a < p.n_owned; ++a)
    if (p.position[a][2] < 0.0) submerged_volume += p.mass[a] / kIce;
  const int steps = 100;
  std::size_t touching = 0;
  for (int n = 0; n < steps; ++n) {
    sim.step(n % 20 == 0);
    touching = std::max(touching, sim.contacts_touching());
  }
  Vec<3> water{};
  for (const Vec<3>& f : fields.field_force(pressure)) water += f;
  const std::vector<double> works = fields.works(sim.dt());
  const double archimedes = kWater * kG * submerged_volume;
  // The inflow particles (the first 30 m along flow) move at their raster speed, 5e-6 (0.3 + 0.7 c) m/s.
  double inflow_error = 0.0;
  std::size_t inflow = 0;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    if (start[a][0] > -181970.0) continue;
    ++inflow;
    const double v = start[a][1] + 2272000.0, c = 1.0 - ((v - 750.0) / 750.0) * ((v - 750.0) / 750.0);
    inflow_error = std::max(inflow_error, std::fabs(p.velocity[a][0] - 5e-6 * (0.3 + 0.7 * c)));
  }
  std::printf(
      "terminus (spacing 60 m): %zu particles, %d steps of %.3e s; water force (%.3e, %.3e, %.3e) N against "
      "Archimedes %.3e N; up to %zu contacts touching; works: pressure %.3e, drag %.3e, basal friction %.3e J; "
      "%zu inflow particles, worst speed error %.1e m/s; ledger %.1e\n",
      p.n_owned, steps, sim.dt(), water[0], water[1], water[2], archimedes, touching, works[pressure], works[drag],
      works[friction], inflow, inflow_error, sim.ledger().relative_imbalance());
  EXPECT_GT(p.n_owned, 4000u);
  EXPECT_GE(touching, 10u) << "the base lands on the raster bed";
  EXPECT_NEAR(water[2] / archimedes, 1.0, 0.1);
  EXPECT_LT(water[0], 0.0) << "the sea pushes the front upstream";
  EXPECT_LE(works[drag], 0.0);
  EXPECT_LE(works[friction], 0.0);
  EXPECT_GT(inflow, 20u);
  // Bilinear between 50 m nodes of a profile quadratic across flow: within (50 m)^2 / 8 |d2c/dv2| 3.5e-6 m/s
  // = 3.9e-9 m/s.
  EXPECT_LT(inflow_error, 4e-9);
  EXPECT_LT(sim.ledger().relative_imbalance(), 1e-3);
}

// ---- water pressure on random packings ----

// A block of a random packing (discs of radius 0.02-0.03 m, 2D, thickness 0.1 m; or spheres of 0.04-0.06 m,
// 3D) filling the box [0, L] x [0, H] (3D: [0, L]^2 x [0, H]), in the sea at `sea_level`.
std::string packed_block(int dim, double length, double height, double sea_level,
                         const std::string& radii_3d = "min = 0.04, max = 0.06") {
  const bool three = dim == 3;
  const std::string lo = three ? "0.0, 0.0, 0.0" : "0.0, 0.0";
  const std::string hi = three ? toml_number(length) + ", " + toml_number(length) + ", " + toml_number(height)
                               : toml_number(length) + ", " + toml_number(height);
  return std::string("dimension = ") + (three ? "3\ngravity = [0.0, 0.0, -9.81]" : "2\ngravity = [0.0, -9.81]") + "\n" +
         ice("1.0e7", "0.2", "damping = 4.0\n") + "[packing]\nradius = { distribution = \"uniform\", " +
         (three ? radii_3d : std::string("min = 0.02, max = 0.03")) + " }\nseed = 3\n" +
         (three ? "" : "thickness = 0.1\n") + box_geometry(lo, hi) + "[ocean]\nsea_level = " + toml_number(sea_level) +
         "\ndensity = " + toml_number(kWater) + "\n" + auto_steps(1) + no_snapshots();
}

// Fully submerged (the top 5 m below the sea): the pressure's resultant is rho_w g V upwards, V = sum m / rho_i
// the particles' volume (exact by construction of the bond-sum patches: to round-off), nothing sideways. Also
// printed, not asserted: the push along -x on the half of the block beyond x = L/2 (the force its particles take,
// carried by the bonds cut at L/2) against the pressure at mid-depth on the box's face, rho_w g (z_w - H/2) H w
// (w the thickness in 2D, L in 3D) (docs/models/water-pressure.md, Limits).
template <int D>
void submerged_packing_feels_archimedes() {
  const double length = D == 2 ? 1.0 : 0.8, height = D == 2 ? 0.6 : 0.6, sea_level = height + 5.0;
  TestRun<D> run(packed_block(D, length, height, sea_level));
  run.sim.set_dt(1e-6);
  run.sim.step(false);  // the fields are evaluated at the built state
  const Particles<D>& p = run.sim.particles();
  const std::vector<Vec<D>>& force = run.sim.external_forces().field_force(field_index(run.sim, "water_pressure"));
  Vec<D> total{}, right{};
  double volume = 0.0;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    total += force[a];
    volume += p.mass[a] / kIce;
    if (p.initial_position[a][0] > 0.5 * length) right += force[a];
  }
  const double archimedes = kWater * kG * volume;
  const double width = D == 2 ? 0.1 : length;
  const double face = kWater * kG * (sea_level - 0.5 * height) * height * width;
  std::printf(
      "%dD packed block, %zu particles, V = %.6f m^3: pressure resultant %+.3e N vertical (rho_w g V = %.6e N, "
      "%+.2e relative), %+.2e N sideways; half beyond L/2: %+.6e N along x against -%.6e N (%+.2f %%)\n",
      D, p.n_owned, volume, total[D - 1], archimedes, total[D - 1] / archimedes - 1.0, total[0], right[0], face,
      100.0 * (-right[0] / face - 1.0));
  EXPECT_GT(p.n_owned, 200u);
  EXPECT_NEAR(total[D - 1] / archimedes, 1.0, 1e-12);
  for (int c = 0; c < D - 1; ++c) EXPECT_LT(std::fabs(total[c]), 1e-12 * archimedes);
  EXPECT_LT(right[0], 0.0) << "the water outside pushes the half towards the block's middle";
}

TEST(WaterPressure, SubmergedPackedBlockFeelsArchimedes2D) { submerged_packing_feels_archimedes<2>(); }
TEST(WaterPressure, SubmergedPackedBlockFeelsArchimedes3D) { submerged_packing_feels_archimedes<3>(); }

// A packed block started 5 % of H above its Archimedes draft, settled by damping (4/s): its draft (the sea level
// above the box's base, moved with the centre of mass) against (rho_i / rho_w) H, and its freeboard against
// (1 - rho_i / rho_w) H (the particles' centres fill the box [0, H], so their volume is spread evenly over it). The
// pressure's resultant is rho_w g times the submerged share of each particle's volume (a column of height 2r), so
// at rest that share is rho_i / rho_w (asserted), whatever the layers' numbers of bonds.
template <int D>
void floating_packing_has_its_draft(double settle, double draft_tolerance, double freeboard_tolerance) {
  const double length = D == 2 ? 2.0 : 0.8, height = D == 2 ? 1.0 : 0.6;
  const double draft = kIce / kWater * height, sea_level = draft - 0.05 * height;
  TestRun<D> run(packed_block(D, length, height, sea_level, "min = 0.03, max = 0.045"));
  run.sim.set_dt(0.5 * run.sim.step_bound(true).lanczos);
  const Particles<D>& p = run.sim.particles();
  const double start = mean_of(p, D - 1);
  const int steps = static_cast<int>(settle / run.sim.dt());
  double worst = 0.0;
  for (int n = 0; n < steps; ++n) {
    run.sim.step(n % 200 == 0);
    if (n % 200 == 0) worst = std::max(worst, run.sim.ledger().relative_imbalance());
  }
  const double settled = mean_of(p, D - 1);
  const double measured = sea_level - (settled - start);
  double volume = 0.0, wet = 0.0;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    const double r = p.radius[a], v = p.mass[a] / kIce;
    volume += v;
    wet += v * std::clamp((sea_level - (p.position[a][D - 1] - r)) / (2.0 * r), 0.0, 1.0);
  }
  const double freeboard = height - draft, measured_freeboard = height - measured;
  std::printf(
      "%dD floating packed block, %zu particles, H = %.2f m, %d steps: submerged share %.6f against rho_i/rho_w = "
      "%.6f (%+.3f %%); draft %.6f m against (rho_i/rho_w) H = %.6f m (%+.3f %%); freeboard %.6f m against "
      "(1 - rho_i/rho_w) H = %.6f m (%+.3f %%); vertical speed %.1e m/s; ledger %.1e\n",
      D, p.n_owned, height, steps, wet / volume, kIce / kWater, 100.0 * (wet / volume * kWater / kIce - 1.0), measured,
      draft, 100.0 * (measured / draft - 1.0), measured_freeboard, freeboard,
      100.0 * (measured_freeboard / freeboard - 1.0), mean_of(p, D - 1, true), worst);
  EXPECT_NEAR(wet / volume, kIce / kWater, 1e-3 * kIce / kWater);
  EXPECT_NEAR(measured / draft, 1.0, draft_tolerance);
  EXPECT_NEAR(measured_freeboard / freeboard, 1.0, freeboard_tolerance);
  EXPECT_LT(std::fabs(mean_of(p, D - 1, true)), 1e-3 * height);
  EXPECT_LT(worst, 1e-4);
}

TEST(WaterPressure, FloatingPackedBlockHasItsDraft2D) { floating_packing_has_its_draft<2>(5.0, 0.01, 0.01); }
TEST(WaterPressure, FloatingPackedBlockHasItsDraft3D) { floating_packing_has_its_draft<3>(4.0, 0.01, 0.01); }

// `numfrac check` says what a raster bed is: its file, nodes and extent, the window, the bed heights' range, the
// lowering, and the friction law with its coefficient's source (the field, its file and range).
TEST(BasalFriction, CheckDescribesARasterBedAndItsFriction) {
  const double h = 0.1;
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("numfrac_bed_check_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  // Nodes every 0.1 m over [0, 1] x [0, 0.6]; a bed falling from 0.1 to -0.4 m along x, ice up to 0.4 m.
  write_ascii_grid(dir / "surface.asc", 0.0, 0.0, h, 11, 7, [](double, double) { return 0.4; });
  write_ascii_grid(dir / "bed.asc", 0.0, 0.0, h, 11, 7, [](double x, double) { return 0.1 - 0.5 * x; });
  write_ascii_grid(dir / "beta.asc", 0.0, 0.0, h, 11, 7, [](double x, double) { return 1.0e5 * (1.0 + x); });
  const std::string scene = "dimension = 3\ngravity = [0.0, 0.0, -9.81]\n" + ice("1.0e8", "0.3") +
                            lattice_table("simple_cubic", toml_number(h)) + "[geometry]\nraster = { surface = \"" +
                            (dir / "surface.asc").string() + "\", bed = \"" + (dir / "bed.asc").string() +
                            "\", window = [0.0, 0.0, 1.0, 0.6] }\n[geometry.fields]\nbeta = \"" +
                            (dir / "beta.asc").string() +
                            "\"\n[contacts]\n[bed]\nsurface = \"raster\"\nfriction = { law = \"linear\", beta = "
                            "\"beta\" }\n" +
                            auto_steps(1) + no_snapshots();
  std::ostringstream out;
  EXPECT_EQ(check_scene(read_scene_text(scene, "bed_check"), out), 0);
  const std::string text = out.str();
  std::filesystem::remove_all(dir);
  std::printf("%s",
              text.substr(text.find("bed   "), text.find('\n', text.find("bed   ")) - text.find("bed   ") + 1).c_str());
  EXPECT_EQ(text.find("wall         bed"), std::string::npos) << "the bed is not printed as a plane wall";
  for (const std::string& expected :
       {"bed          raster " + (dir / "bed.asc").string() + " (11 x 7 nodes, x 0 to 1 m, y ",
        std::string(" to 0.6 m; cut to the window x 0 to 1, y 0 to 0.6 m), heights -0.4 to 0.1 m, lowered 0.05 m"),
        "friction linear, beta = field 'beta' (" + (dir / "beta.asc").string() + "), 100000 to 200000 Pa s/m"})
    EXPECT_NE(text.find(expected), std::string::npos) << "missing: " << expected << "\nin:\n" << text;
}

}  // namespace

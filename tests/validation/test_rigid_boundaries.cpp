// Rigid boundaries (docs/models/rigid-boundaries.md): an indenter's contact force against the contact law, a
// force-controlled indenter holding its force, a free indenter conserving momentum with the body (ledger
// closed), start-overlap and control errors; the stability guard letting fast rigid motion through; the
// contact-bound warning of fast Hertz impacts.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "support/command.hpp"
#include "support/scenes.hpp"

using namespace numfrac;
using namespace numfrac::testing;

namespace {

// One fixed sphere (r = 5 mm, simple cubic site) under a rigid sphere indenter of radius 20 mm that starts
// touching it and is driven down 0.5 mm over 1 ms, frictionless and without dashpot.
std::string sphere_under_indenter() {
  return "dimension = 3\n" + rock() + lattice_table("simple_cubic", "0.01") +
         box_geometry("0.0, 0.0, 0.0", "0.001, 0.001, 0.001") + R"([contacts]
model = "hertz"
friction = 0.0
restitution = 1.0
[indenters.tip]
shape = "sphere"
center = [0.0, 0.0, 0.025]
radius = 0.02
z = { displacement = { type = "ramp", to = -0.0005, end = 0.001 } }
[groups.all]
region = { type = "box", min = [-1.0, -1.0, -1.0], max = [1.0, 1.0, 1.0] }
fixed = true
[time]
dt = 1.0e-6
steps = 1000
)" + no_snapshots();
}

// A 2D block (triangular, spacing 0.01 m, 0.1 m x 0.05 m) on a fixed bottom row, with a disc indenter above it.
std::string block_with_disc(const std::string& indenter, double damping, bool clamped = true) {
  std::string s =
      "dimension = 2\n" + ice("1.0e9", "0.2", "damping = " + std::to_string(damping) + "\n") +
      lattice_table("triangular", "0.01") + box_geometry("0.0, 0.0", "0.1, 0.05") +
      "[contacts]\nmodel = \"linear\"\nfriction = 0.3\n[indenters.press]\nshape = \"disc\"\nradius = 0.03\n" +
      indenter + auto_steps(100) + no_snapshots();
  if (clamped) s += fixed_group("base", "-1.0, -1.0", "1.0, 0.001");
  return s;
}
// The top row of that block is at y = 5 * 0.01 * sqrt(3)/2 = 0.0433 m; a disc of 0.03 m over its middle,
// `gap` above the particles' tops.
std::string disc_center(double gap) {
  return "center = [0.05, " + std::to_string(0.025 * std::sqrt(3.0) + 0.005 + 0.03 + gap) + "]\n";
}

}  // namespace

// The indenter's force is the Hertz law of the particle against a rigid sphere: 4/3 E* sqrt(R*) delta^(3/2),
// E* = E / (1 - nu^2), R* = R r / (R + r), at every step to round-off; it is displaced exactly as prescribed.
TEST(RigidBoundaries, SphereIndenterForceIsTheHertzLawOfOneParticle) {
  TestRun<3> run(sphere_under_indenter());
  run.sim.set_dt(1.0e-6);
  const double e_star = 3.0e9 / (1.0 - 0.04), r = 0.005, big = 0.02, r_eff = big * r / (big + r);
  double worst = 0.0, deepest = 0.0;
  for (int n = 0; n <= 1000; ++n) {
    run.sim.step(true);
    const RigidBoundaries<3>& rigid = run.sim.rigid();
    const double z = rigid.positions()[0][2];
    // The ramp: the centre at t_n = n dt is 0.025 - 0.0005 t/1 ms.
    EXPECT_NEAR(z, 0.025 - 0.0005 * std::min(1.0, n * 1e-3), 1e-15);
    const double delta = big + r - z;
    const double hertz = delta > 0.0 ? (4.0 / 3.0) * e_star * std::sqrt(r_eff) * std::pow(delta, 1.5) : 0.0;
    if (hertz > 0.0) worst = std::max(worst, std::fabs(rigid.forces()[0][2] - hertz) / hertz);
    deepest = std::max(deepest, delta);
    EXPECT_NEAR(rigid.forces()[0][0], 0.0, 1e-9 * (1.0 + hertz));
  }
  std::printf("hertz indenter: depth %.4g m, worst relative force error %.2e\n", deepest, worst);
  EXPECT_NEAR(deepest, 0.0005, 1e-9);
  EXPECT_LT(worst, 1e-12);
}

// A force-controlled disc (mass 5 g, a few particles' mass) pushed down with 200 N onto a damped block: at rest its
// contact force balances the applied force within 1e-6 relative, while x (fixed) stays where it was.
TEST(RigidBoundaries, ForceControlledIndenterHoldsItsForceAtSteadyState) {
  TestRun<2> run(block_with_disc(disc_center(0.0) + "x = \"fixed\"\ny = { force = -200.0 }\nmass = 0.005\n", 2000.0));
  run.sim.set_dt(0.5 * run.sim.step_bound(true).lanczos);
  for (int n = 0; n < 40000; ++n) run.sim.step(n % 100 == 0);
  run.sim.step(true);
  const RigidBoundaries<2>& rigid = run.sim.rigid();
  std::printf("force control: contact force %.12g N on the disc (applied -200 N), x %.6g m, vy %.3g m/s\n",
              rigid.forces()[0][1], rigid.positions()[0][0], rigid.velocities()[0][1]);
  EXPECT_NEAR(rigid.forces()[0][1] / 200.0, 1.0, 1e-6);
  EXPECT_EQ(rigid.positions()[0][0], 0.05);
}

// A free disc (mass 0.05 kg, rotation free) thrown at 2 m/s at a free block with no gravity: the total momentum
// of block and disc stays what the disc had, and the ledger (the disc's kinetic energy and contact work in it)
// closes.
TEST(RigidBoundaries, FreeIndenterConservesMomentumWithTheBodyAndTheLedgerCloses) {
  TestRun<2> run(block_with_disc(disc_center(0.001) + "x = \"free\"\ny = \"free\"\nrz = \"free\"\nmass = 0.05\n"
                                                      "initial_velocity = [0.3, -2.0]\n",
                                 0.0, false));
  run.sim.set_dt(0.5 * run.sim.step_bound(true).lanczos);
  const Vec2 p0{0.05 * 0.3, 0.05 * -2.0};
  double worst_momentum = 0.0, worst_ledger = 0.0, peak_force = 0.0;
  for (int n = 0; n < 4000; ++n) {
    run.sim.step(n % 10 == 0);
    const Particles<2>& p = run.sim.particles();
    Vec2 total = 0.05 * run.sim.rigid().surfaces()[0].velocity;
    for (std::size_t a = 0; a < p.n_owned; ++a) total += p.mass[a] * p.velocity[a];
    worst_momentum = std::max(worst_momentum, norm(total - p0) / norm(p0));
    if (n % 10 == 0) {
      worst_ledger = std::max(worst_ledger, std::fabs(run.sim.ledger().relative_imbalance()));
      peak_force = std::max(peak_force, norm(run.sim.rigid().forces()[0]));
    }
  }
  std::printf("free disc: momentum drift %.2e, ledger %.2e, peak contact force %.4g N, disc v = (%.4g, %.4g)\n",
              worst_momentum, worst_ledger, peak_force, run.sim.rigid().surfaces()[0].velocity[0],
              run.sim.rigid().surfaces()[0].velocity[1]);
  EXPECT_GT(peak_force, 1.0);  // it hit the block
  EXPECT_LT(worst_momentum, 1e-12);
  EXPECT_LT(worst_ledger, 1e-6);
}

TEST(RigidBoundaries, BadInputGetsOneClearMessage) {
  auto message = [](const std::string& text) {
    try {
      TestRun<2> run(text);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  // Starts 2 mm inside the top row (0.4 of a particle radius).
  const std::string inside = message(block_with_disc(disc_center(-0.002), 0.0));
  EXPECT_NE(inside.find("key 'indenters.press': the indenter starts overlapping the body"), std::string::npos)
      << inside;
  EXPECT_NE(inside.find("at most 0.01"), std::string::npos) << inside;
  EXPECT_TRUE(message(block_with_disc(disc_center(0.0005), 0.0)).empty());
  const std::string no_mass = message(block_with_disc(disc_center(0.001) + "y = { force = -1.0 }\n", 0.0));
  EXPECT_NE(no_mass.find("key 'indenters.press.mass': missing"), std::string::npos) << no_mass;
  const std::string unused = message(block_with_disc(disc_center(0.001) + "mass = 1.0\n", 0.0));
  EXPECT_NE(unused.find("indenters.press.mass"), std::string::npos) << unused;
  const std::string twice =
      message("dimension = 2\n" + ice() + lattice_table("triangular", "0.01") + box_geometry("0.0, 0.0", "0.1, 0.05") +
              "[contacts]\n[walls.top]\npoint = [0.0, 0.1]\nnormal = [0.0, -1.0]\n"
              "velocity = [0.0, -1.0]\ny = \"free\"\nmass = 1.0\n" +
              auto_steps(10));
  EXPECT_NE(twice.find("controlled twice"), std::string::npos) << twice;
}

// The guard watches dt |v(t+dt/2) - v(t-dt/2)| against the radius, not the speed: a bonded plate translating
// by 3 radii per step, or spinning with its rim moving 0.6 of a radius per step, runs on.
TEST(StabilityGuard, FastRigidTranslationAndSpinAreNotStopped) {
  for (const bool spin : {false, true}) {
    TestRun<2> run(plate_2d(false));
    const double dt = 0.5 * run.sim.step_bound(true).lanczos, r = 0.05;
    run.sim.set_dt(dt);
    Particles<2>& p = run.sim.particles();
    const Vec2 c{0.6, 0.35};
    double rim = 0.0;
    for (std::size_t a = 0; a < p.n_owned; ++a) rim = std::max(rim, norm(p.position[a] - c));
    const double omega = 0.6 * r / (rim * dt);
    for (std::size_t a = 0; a < p.n_owned; ++a) {
      const Vec2 d = p.position[a] - c;
      p.velocity[a] = spin ? Vec2{-omega * d[1], omega * d[0]} : Vec2{3.0 * r / dt, 0.0};
      p.angular_velocity[a] = spin ? omega : 0.0;
    }
    std::string failure;
    try {
      for (int n = 0; n < 200; ++n) run.sim.step(false);
    } catch (const UnstableError& e) {
      failure = e.what();
    }
    EXPECT_TRUE(failure.empty()) << (spin ? "spin: " : "translation: ") << failure;
  }
}

// A Hertz sphere hitting a wall at 30 m/s overlaps it by about 0.12 of its radius, beyond the 0.05 the contact
// bound assumes: the run warns once, naming the overlap and the step that covers it; at 1 m/s (0.008 r) not.
TEST(ContactBound, FastHertzImpactWarnsAndASlowOneDoesNot) {
  for (const double speed : {1.0, 30.0}) {
    const std::string scene = "dimension = 3\n" + rock() + lattice_table("simple_cubic", "0.01") +
                              box_geometry("0.0, 0.0, 0.0", "0.001, 0.001, 0.001") +
                              "[contacts]\nmodel = \"hertz\"\nfriction = 0.0\nrestitution = 1.0\n"
                              "[walls.floor]\npoint = [0.0, 0.0, -0.0051]\nnormal = [0.0, 0.0, 1.0]\n"
                              "[groups.all]\nregion = { type = \"box\", min = [-1.0, -1.0, -1.0], max = [1.0, 1.0, "
                              "1.0] }\ninitial_velocity = [0.0, 0.0, -" +
                              std::to_string(speed) + "]\n" + auto_steps(10) + no_snapshots();
    TestRun<3> run(scene);
    run.sim.set_dt(2.0e-8);
    for (int n = 0; n < 20000 && run.sim.particles().velocity[0][2] < 0.0; ++n) run.sim.step(n % 10 == 0);
    run.sim.step(true);
    std::printf("%.0f m/s: '%s'\n", speed, run.sim.contact_warning().c_str());
    if (speed < 10.0) {
      EXPECT_TRUE(run.sim.contact_warning().empty());
    } else {
      EXPECT_NE(run.sim.contact_warning().find("a Hertz contact overlap reached 0.1"), std::string::npos)
          << run.sim.contact_warning();
      EXPECT_NE(run.sim.contact_warning().find("critical step is"), std::string::npos);
    }
  }
}

// Hertz on a lattice: a rigid sphere (R = 0.1 m) pressed 4.2 mm into an FCC block (spacing 1 cm, 0.17 x 0.17 x
// 0.07 m on a fixed base, about 3200 particles; E = 1 GPa, nu = 0, the FCC lattice's isotropic case: E* = E)
// through stiff linear contacts (10 k_n, so that the contact springs add little compliance), the depth ramped
// over 2 ms with damping. Over a/l = sqrt(R d)/l from 1.2 to 2 the force follows d^(3/2) (fitted exponent
// 1.505, asserted 1.5 +- 0.1); its level is above Hertz's (4/3) E* sqrt(R) d^(3/2) for a half-space by the
// block's finite size (depth 3.5 a): 1.44 x at the deepest (asserted between 1.0 and 1.6). The study of larger
// blocks (bench/hertz_lattice/run.sh) gives 1.37 and 1.17 for blocks 0.1 and 0.2 m deep under R = 0.2 m.
TEST(RigidBoundaries, SphereIndenterOnAnFccBlockFollowsHertzForceDepth) {
  const std::string scene =
      "dimension = 3\n" + material_table("rock", "2500.0", "1.0e9", "0.0", "damping = 300.0\n") +
      lattice_table("fcc", "0.01") +
      box_geometry("-0.0848528137, -0.0848528137, 0.0", "0.0848528137, 0.0848528137, 0.0708") +
      "[contacts]\nmodel = \"linear\"\nstiffness = 3.5e7\nfriction = 0.0\n"
      "[indenters.press]\nshape = \"sphere\"\ncenter = [0.0, 0.0, 0.1759107]\nradius = 0.1\nx = \"fixed\"\ny = "
      "\"fixed\"\nz = { displacement = { type = \"ramp\", to = -0.0042, end = 0.002 } }\n"
      "[groups.base]\nregion = { type = \"box\", min = [-1.0, -1.0, -1.0], max = [1.0, 1.0, 0.001] }\nfixed = "
      "true\n" +
      auto_steps(10) + no_snapshots();
  TestRun<3> run(scene);
  run.sim.set_dt(0.5 * run.sim.step_bound(true).lanczos);
  // The top layer (10 layers of a / 2 = 7.07 mm) is at z = 0.0707107 m, a particle at its centre; the sphere
  // starts 0.2 mm above its particles' tops (radius 5 mm).
  const double top = 0.0707107, R = 0.1, l = 0.01, young = 1.0e9, start = top + 0.005 + R;
  std::vector<double> log_depth, log_force;
  double last_ratio = 0.0;
  for (long n = 0; n < 100000 && run.sim.time() < 0.002; ++n) {
    const bool measure = n % 20 == 0;
    run.sim.step(measure);
    if (!measure) continue;
    const double depth = start - run.sim.rigid().positions()[0][2], force = run.sim.rigid().forces()[0][2];
    const double a = std::sqrt(R * std::max(depth, 0.0));
    if (a < 1.2 * l || a > 2.05 * l) continue;
    log_depth.push_back(std::log(depth));
    log_force.push_back(std::log(force));
    last_ratio = force / ((4.0 / 3.0) * young * std::sqrt(R) * std::pow(depth, 1.5));
  }
  ASSERT_GE(log_depth.size(), 10u);
  double mx = 0.0, my = 0.0;
  for (std::size_t k = 0; k < log_depth.size(); ++k) {
    mx += log_depth[k] / static_cast<double>(log_depth.size());
    my += log_force[k] / static_cast<double>(log_depth.size());
  }
  double sxy = 0.0, sxx = 0.0;
  for (std::size_t k = 0; k < log_depth.size(); ++k) {
    sxy += (log_depth[k] - mx) * (log_force[k] - my);
    sxx += (log_depth[k] - mx) * (log_depth[k] - mx);
  }
  const double exponent = sxy / sxx;
  std::printf("lattice Hertz: %zu samples over a/l 1.2 to 2, exponent %.4f, force / Hertz at the deepest %.4f\n",
              log_depth.size(), exponent, last_ratio);
  EXPECT_NEAR(exponent, 1.5, 0.1);
  EXPECT_GT(last_ratio, 1.0);
  EXPECT_LT(last_ratio, 1.6);
}

namespace {

// A 3D cylinder indenter (axis along x, R = 20 mm) pressed 0.5 mm into a row of four fixed spheres (r = 5 mm)
// along its axis: each carries the Hertz force of the cylinder-sphere contact, R* = sqrt(r R r / (R + r))
// (docs/models/rigid-boundaries.md), wherever it lies along the axis, so the total is four times it.
TEST(RigidBoundaries, CylinderIndenterPressesEverySphereAlongItsAxisWithHertzForce) {
  std::string scene = sphere_under_indenter();
  scene.replace(scene.find("max = [0.001, 0.001, 0.001]"), 27, "max = [0.031, 0.001, 0.001]");
  scene.replace(scene.find("shape = \"sphere\""), 16, "shape = \"cylinder\"\naxis = [1.0, 0.0, 0.0]");
  TestRun<3> run(scene);
  ASSERT_EQ(run.sim.particles().n_owned, 4u);
  run.sim.set_dt(1.0e-6);
  const double e_star = 3.0e9 / (1.0 - 0.04), big = 0.02;
  double worst = 0.0;
  for (int n = 0; n <= 1000; ++n) {
    run.sim.step(true);
    const RigidBoundaries<3>& rigid = run.sim.rigid();
    const double r = run.sim.particles().radius[0];
    const double r_star = std::sqrt(r * big * r / (big + r));
    const double delta = big + r - rigid.positions()[0][2];
    const double hertz = delta > 0.0 ? (4.0 / 3.0) * e_star * std::sqrt(r_star) * std::pow(delta, 1.5) : 0.0;
    if (hertz > 0.0) worst = std::max(worst, std::fabs(rigid.forces()[0][2] - 4.0 * hertz) / (4.0 * hertz));
    EXPECT_NEAR(rigid.forces()[0][0], 0.0, 1e-9 * (1.0 + hertz));
    EXPECT_NEAR(rigid.forces()[0][1], 0.0, 1e-9 * (1.0 + hertz));
  }
  std::printf("cylinder indenter: worst relative force error %.2e (four spheres)\n", worst);
  EXPECT_LT(worst, 1e-12);
}

// diagnostics.csv of `numfrac run` reports each rigid boundary's reference point, velocity, contact force and
// moment (docs/scene-file.md): the sphere pressed on one particle, every 100 steps: tip.z follows the ramp,
// tip.vz is its speed, tip.fz the Hertz force at that depth, the other force and every moment component 0.
TEST(RigidBoundaries, DiagnosticsReportTheIndentersPositionForceAndMoment) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("numfrac_indenter_columns_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  {
    std::ofstream scene(dir / "tip.toml");
    scene << sphere_under_indenter() << "diagnostics_every = 100\n";
  }
  const numfrac::testing::CommandResult r =
      numfrac::testing::run_numfrac("run " + (dir / "tip.toml").string() + " --quiet --out " + (dir / "out").string());
  ASSERT_EQ(r.status, 0) << r.output;
  std::ifstream in(dir / "out" / "diagnostics.csv");
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  std::stringstream cells(line);
  for (std::string c; std::getline(cells, c, ',');) header.push_back(c);
  auto column = [&](const std::string& name) {
    const auto at = std::find(header.begin(), header.end(), name);
    EXPECT_NE(at, header.end()) << name << " in " << line;
    return static_cast<std::size_t>(at - header.begin());
  };
  const std::size_t step = column("step"), z = column("tip.z"), vz = column("tip.vz"), fx = column("tip.fx"),
                    fz = column("tip.fz"), mx = column("tip.mx"), my = column("tip.my"), mz = column("tip.mz");
  const double e_star = 3.0e9 / (1.0 - 0.04), radius = 0.005, big = 0.02, r_eff = big * radius / (big + radius);
  int rows = 0;
  while (std::getline(in, line)) {
    std::vector<double> v;
    std::stringstream row(line);
    for (std::string c; std::getline(row, c, ',');) v.push_back(std::strtod(c.c_str(), nullptr));
    ASSERT_EQ(v.size(), header.size());
    const double t = v[step] * 1e-6;
    EXPECT_NEAR(v[z], 0.025 - 0.0005 * std::min(1.0, t / 1e-3), 1e-15) << "step " << v[step];
    if (v[step] > 0.0 && t <= 1e-3) {
      EXPECT_NEAR(v[vz], -0.5, 1e-9) << "step " << v[step];  // 0.5 mm per ms
    }
    const double depth = big + radius - v[z];
    const double hertz = depth > 0.0 ? (4.0 / 3.0) * e_star * std::sqrt(r_eff) * std::pow(depth, 1.5) : 0.0;
    EXPECT_NEAR(v[fz], hertz, 1e-12 * (1.0 + hertz)) << "step " << v[step];
    for (const std::size_t c : {fx, mx, my, mz}) EXPECT_NEAR(v[c], 0.0, 1e-9 * (1.0 + hertz)) << header[c];
    ++rows;
  }
  EXPECT_EQ(rows, 11);  // steps 0, 100, ..., 1000
  std::filesystem::remove_all(dir);
}

}  // namespace

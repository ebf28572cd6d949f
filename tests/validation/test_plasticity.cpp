// Plasticity (docs/models/plasticity.md, docs/validation.md, "Plastic yield"):
//  - the yield measure is the elliptical criterion with the yield strengths, the compressive fibre against
//    yield_compressive;
//  - a yielded bond re-forms stress-free at its geometry, and a bond that reaches its fracture ellipse breaks;
//  - a bar under cyclic tension-compression past yield: a hysteresis loop at the yield stresses set (+- 10 %),
//    residual strain after unloading, and the ledger closes with plastic_work (no bond energy created);
//  - bad plasticity input: one clear message each.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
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

constexpr double kYoung = 1.0e9;         // Pa, the ice of the test scenes
constexpr double kYieldTensile = 1.0e6;  // Pa
constexpr double kYieldShear = 2.0e6;
constexpr double kYieldCompressive = 0.75e6;

std::string plasticity(const std::string& more) { return "[materials.ice.plasticity]\n" + more; }

// ---------------------------------------------------------------------------------------------------------
// The yield measure: hand-made loads on one bond of a plate.

TEST(Plasticity, YieldMeasureIsTheEllipticalCriterionWithYieldStrengths) {
  TestRun<2> run(plate_2d(false, 0.0, 0.3,
                          plasticity("yield_tensile = 1.0e6\nyield_shear = 2.0e6\nyield_compressive = 0.75e6\n")));
  const Body<2>& body = run.sim.body();
  const Particles<2>& p = body.particles;
  const std::size_t k = 0;
  const Vec2 d = p.position[body.bonds.j[k]] - p.position[body.bonds.i[k]];
  const Vec2 e = (1.0 / norm(d)) * d, n{{-e[1], e[0]}};
  const StressSection& s = body.section_of(k);
  const Plasticity<2>& plastic = run.sim.plasticity();
  auto measure = [&](const Vec2& force_j, double torque) {
    return plastic.yield_measure(body, k, BondLoad<2>{force_j, torque, torque});
  };
  const double N = 0.5 * kYieldTensile * s.area;                     // half the tensile yield load
  EXPECT_NEAR(measure(-N * e, 0.0), 0.25, 1e-12);                    // tension
  EXPECT_NEAR(measure(N * e, 0.0), std::pow(0.5 / 0.75, 2), 1e-12);  // compression
  EXPECT_NEAR(measure(N * n, 0.0), std::pow(0.5 * kYieldTensile / kYieldShear, 2), 1e-12);  // shear
  EXPECT_NEAR(measure(-N * e + N * n, 0.0), 0.25 + std::pow(0.5 * kYieldTensile / kYieldShear, 2), 1e-12);
  // Bending: |M| c / I at both fibres, the compressive one against the lower yield_compressive.
  const double M = 0.5 * kYieldTensile * s.inertia / s.fiber;
  EXPECT_NEAR(measure(Vec2{}, M), std::pow(0.5 / 0.75, 2), 1e-12);
  // Without [materials.ice.plasticity] there is no part and no measure.
  TestRun<2> plain(plate_2d(false, 0.0, 0.3));
  EXPECT_FALSE(plain.sim.plasticity_enabled());
  EXPECT_EQ(plain.sim.plasticity().yield_measure(plain.sim.body(), k, BondLoad<2>{-N * e, 0.0, 0.0}), 0.0);
}

// ---------------------------------------------------------------------------------------------------------
// The bar: a chain of discs along x (one lattice row, spacing 1 cm), its left end fixed and its right end
// displaced along x (held in y) by u(t) = u_a sin(2 pi f t). Each bond carries the bar's axial stress sigma =
// N / (d t), so the bar yields where its bonds' tensile or compressive fibre reaches the yield strength.

constexpr int kBonds = 40;
constexpr double kSpacing = 0.01;          // m
constexpr double kStrainAmplitude = 3e-3;  // three times the tensile yield strain
constexpr double kFrequency = 10.0;        // Hz: quasi-static (a wave crosses the bar in 0.4 ms)
constexpr double kDamping = 300.0;         // 1/s: the bar rings down between yield events

std::string bar_scene(const std::string& more) {
  const double length = kBonds * kSpacing;
  return "dimension = 2\n" + ice("1.0e9", "0.3", "damping = " + toml_number(kDamping) + "\n" + more) +
         lattice_table("triangular", toml_number(kSpacing)) + "thickness = 0.01\n" +
         box_geometry("0.0, 0.0", toml_number(length + 1e-6) + ", 0.001") +
         fixed_group("left", "-1.0, -1.0", "0.001, 1.0") + "[groups.right]\nregion = { type = \"box\", min = [" +
         toml_number(length - 0.001) +
         ", -1.0], max = [1.0, 1.0] }\nx = { displacement = { type = \"sine\", "
         "amplitude = " +
         toml_number(kStrainAmplitude * length) + ", frequency = " + toml_number(kFrequency) + " } }\ny = \"fixed\"\n" +
         auto_steps(1) + no_snapshots();
}

struct LoopPoint {
  double strain = 0.0, stress = 0.0;  // the bar's: end displacement / length, mean bond axial stress (Pa)
};

// The bar's axial stress: the mean over its bonds of N / A (tension positive).
double bar_stress(const Simulation<2>& sim) {
  const Body<2>& body = sim.body();
  const Particles<2>& p = body.particles;
  const Bonds<2>& b = body.bonds;
  double sum = 0.0;
  double live = 0.0;
  for (std::size_t k = 0; k < b.size(); ++k) {
    if (!b.alive[k]) continue;
    live += 1.0;
    const auto i = b.i[k], j = b.j[k];
    const BondResult<2> r = body.with_law_of(k, [&](const auto& law) {
      return law.evaluate(p.position[i], p.position[j], p.orientation[i], p.orientation[j], b.frame_of(k),
                          b.rest_length[k]);
    });
    const Vec2 d = p.position[j] - p.position[i];
    sum += -dot(r.force_j, (1.0 / norm(d)) * d) / body.section_of(k).area;
  }
  return live > 0.0 ? sum / live : 0.0;
}

struct BarRun {
  std::vector<LoopPoint> loop;
  EnergyLedger ledger;
  std::int64_t yields = 0;
  std::size_t live_bonds = 0, bonds = 0;
};

BarRun cyclic_bar(const std::string& more, double cycles) {
  TestRun<2> run(bar_scene(more));
  Simulation<2>& sim = run.sim;
  sim.set_dt(0.5 * sim.step_bound(true, false).lanczos);
  const Particles<2>& p = sim.particles();
  std::size_t end = 0;
  for (std::size_t a = 0; a < p.n_owned; ++a)
    if (p.initial_position[a][0] > p.initial_position[end][0]) end = a;
  const double length = p.initial_position[end][0];
  const auto steps = static_cast<long>(std::ceil(cycles / kFrequency / sim.dt()));
  BarRun out;
  for (long n = 0; n < steps; ++n) {
    sim.step(n % 100 == 0 || n + 1 == steps);
    if (n % 10 == 0) out.loop.push_back({(p.position[end][0] - p.initial_position[end][0]) / length, bar_stress(sim)});
  }
  out.ledger = sim.ledger();
  out.yields = sim.bonds_yielded();
  out.live_bonds = sim.live_bonds();
  out.bonds = sim.bonds().size();
  return out;
}

TEST(Plasticity, CyclicBarShowsAHysteresisLoopAtTheYieldStressesWithResidualStrain) {
  const BarRun bar =
      cyclic_bar(plasticity("yield_tensile = 1.0e6\nyield_shear = 2.0e6\nyield_compressive = 0.75e6\n"), 1.75);
  ASSERT_EQ(bar.bonds, static_cast<std::size_t>(kBonds));
  // The loop's extremes: the stress never passes the yield stresses by more than the per-step overshoot.
  double highest = 0.0, lowest = 0.0;
  for (const LoopPoint& q : bar.loop) {
    highest = std::max(highest, q.stress);
    lowest = std::min(lowest, q.stress);
  }
  // The flow stresses: the mean stress while the bar is strained beyond 1.5 yield strains (it flows there).
  double tension = 0.0, compression = 0.0;
  int n_tension = 0, n_compression = 0;
  for (const LoopPoint& q : bar.loop) {
    if (q.strain > 1.5 * kYieldTensile / kYoung && q.stress > 0.0) tension += q.stress, ++n_tension;
    if (q.strain < -1.5 * kYieldTensile / kYoung && q.stress < 0.0) compression += q.stress, ++n_compression;
  }
  ASSERT_GT(n_tension, 10);
  ASSERT_GT(n_compression, 10);
  tension /= n_tension;
  compression /= n_compression;
  // Residual strains: where the stress crosses zero after the first tensile peak (unloaded from tension) and
  // after the compressive one.
  double residual_tension = 0.0, residual_compression = 0.0;
  bool loaded = false, compressed = false;
  for (std::size_t m = 1; m < bar.loop.size(); ++m) {
    const LoopPoint& a = bar.loop[m - 1];
    const LoopPoint& b = bar.loop[m];
    if (b.stress > 0.9 * kYieldTensile) loaded = true;
    if (b.stress < -0.9 * kYieldCompressive) compressed = true;
    const double at = a.strain + (b.strain - a.strain) * a.stress / (a.stress - b.stress);
    if (loaded && !compressed && residual_tension == 0.0 && a.stress > 0.0 && b.stress <= 0.0) residual_tension = at;
    if (compressed && residual_compression == 0.0 && a.stress < 0.0 && b.stress >= 0.0) residual_compression = at;
  }
  std::printf(
      "cyclic bar: peak %.4f sigma_y, tensile flow stress %.4f sigma_y, trough %.4f sigma_yc, compressive flow %.4f "
      "sigma_yc; residual strain %.4g after tension, %.4g after compression (amplitude %.3g); %lld yields; plastic "
      "work %.4g J of external work %.4g J; ledger %.2g\n",
      highest / kYieldTensile, tension / kYieldTensile, -lowest / kYieldCompressive, -compression / kYieldCompressive,
      residual_tension, residual_compression, kStrainAmplitude, static_cast<long long>(bar.yields),
      bar.ledger.plastic_work, bar.ledger.external_work, bar.ledger.relative_imbalance());
  // The bar yields at the yield stresses set, in tension and in compression.
  EXPECT_NEAR(highest / kYieldTensile, 1.0, 0.1);
  EXPECT_NEAR(-lowest / kYieldCompressive, 1.0, 0.1);
  // Beyond yield it flows by stick-slip: a bond re-formed stress-free releases its elastic energy at once, its
  // neighbours spring back and stretch it past yield again, so the bar unloads through it before it reloads
  // (docs/models/plasticity.md, Limits): the flow stress swings between 0 and the yield stress, about half of
  // it on average.
  EXPECT_GT(tension / kYieldTensile, 0.3);
  EXPECT_LT(tension / kYieldTensile, 0.7);
  EXPECT_GT(-compression / kYieldCompressive, 0.3);
  EXPECT_LT(-compression / kYieldCompressive, 0.7);
  // Unloaded from a strain amplitude of 3 yield strains, the bar keeps about 2 of them (the elastic part
  // springs back), and after compression about the same the other way.
  EXPECT_GT(residual_tension, 0.5 * (kStrainAmplitude - kYieldTensile / kYoung));
  EXPECT_LT(residual_tension, kStrainAmplitude);
  EXPECT_LT(residual_compression, -0.5 * (kStrainAmplitude - kYieldCompressive / kYoung));
  EXPECT_EQ(bar.live_bonds, bar.bonds);  // yielded bonds re-form, none breaks
  EXPECT_GT(bar.yields, 10);
  // No bond energy created: the work done on the bar goes into plastic work, damping and what it stores, and
  // the ledger closes with plastic_work.
  EXPECT_GT(bar.ledger.plastic_work, 0.0);
  EXPECT_LT(bar.ledger.relative_imbalance(), 1e-5);
}

// ---------------------------------------------------------------------------------------------------------
// Yield and fracture together: the ellipse a bond reaches first decides. Below the fracture strength the bar
// flows and never breaks; with the yield strength above it, it breaks at the fracture strength and never
// yields. A bond beyond both ellipses in one step breaks (its energy goes to broken_bonds).

TEST(Plasticity, TheFirstEllipseReachedDecidesBetweenYieldAndFracture) {
  const std::string fracture = "tensile_strength = 2.0e6\nshear_strength = 4.0e6\n";
  const BarRun ductile = cyclic_bar(fracture + plasticity("yield_tensile = 1.0e6\n"), 0.25);
  EXPECT_EQ(ductile.live_bonds, ductile.bonds);
  EXPECT_GT(ductile.yields, 10);
  const BarRun brittle =
      cyclic_bar("tensile_strength = 1.0e6\nshear_strength = 4.0e6\n" + plasticity("yield_tensile = 2.0e6\n"), 0.25);
  EXPECT_LT(brittle.live_bonds, brittle.bonds);
  EXPECT_EQ(brittle.yields, 0);
  EXPECT_EQ(brittle.ledger.plastic_work, 0.0);
  EXPECT_GT(brittle.ledger.broken_bonds, 0.0);

  // Every bond stretched beyond both ellipses at step 0: they break and none yields.
  TestRun<2> run(bar_scene(fracture + plasticity("yield_tensile = 1.0e6\n")));
  Particles<2>& p = run.sim.particles();
  for (std::size_t a = 0; a < p.n_owned; ++a) p.position[a][0] *= 1.0 + 3.0 * 2.0e6 / kYoung;
  run.sim.set_dt(0.5 * run.sim.step_bound(true, false).lanczos);
  run.sim.step(true);
  run.sim.step(true);
  EXPECT_EQ(run.sim.live_bonds(), 0u);
  EXPECT_EQ(run.sim.bonds_yielded(), 0);
  EXPECT_EQ(run.sim.ledger().plastic_work, 0.0);
  EXPECT_GT(run.sim.ledger().broken_bonds, 0.0);
}

// ---------------------------------------------------------------------------------------------------------
// Checkpoints: a bar whose bonds yield in most steps around the checkpoint (its re-formed rest states, the
// re-forms booked at the write and plasticity's sums must all carry over) continues bit for bit.

std::string read_text(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// diagnostics.csv without its wall-clock columns.
std::vector<std::string> diagnostics_rows(const std::filesystem::path& dir) {
  std::istringstream in(read_text(dir / "diagnostics.csv"));
  std::string header;
  std::getline(in, header);
  std::vector<bool> keep;
  std::istringstream names(header);
  for (std::string name; std::getline(names, name, ',');)
    keep.push_back(name != "wall_seconds" && name.rfind("seconds_", 0) != 0);
  std::vector<std::string> rows{header};
  for (std::string line; std::getline(in, line);) {
    std::istringstream cells(line);
    std::string row;
    std::size_t c = 0;
    for (std::string cell; std::getline(cells, cell, ','); ++c)
      if (c < keep.size() && keep[c]) row += cell + ",";
    rows.push_back(row);
  }
  return rows;
}

TEST(Plasticity, RestartFromACheckpointContinuesBitForBit) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("numfrac_plasticity_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  {
    std::ofstream scene(dir / "bar.toml");
    scene << bar_scene(plasticity("yield_tensile = 1.0e6\n"));
  }
  const fs::path whole = dir / "whole";
  const CommandResult w =
      run_numfrac("run " + (dir / "bar.toml").string() + " --out " + whole.string() +
                  " --steps 4000 --checkpoint-every 2000 --quiet --set output.diagnostics_every=100");
  ASSERT_EQ(w.status, 0) << w.output;
  const std::vector<std::string> rows = diagnostics_rows(whole);
  ASSERT_GT(rows.size(), 30u);
  EXPECT_NE(rows[0].find(",plastic_work,bonds_yielded"), std::string::npos) << rows[0];
  const std::string summary = read_text(whole / "summary.json");
  EXPECT_NE(summary.find("\"bonds_yielded\""), std::string::npos);
  EXPECT_NE(summary.find("\"plastic_work\""), std::string::npos);
  const fs::path again = dir / "again";
  fs::copy(whole, again, fs::copy_options::recursive);
  const CommandResult r =
      run_numfrac("run --restart " + (again / "checkpoints" / "checkpoint_000000002000.h5").string() + " --quiet");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(diagnostics_rows(again), rows);
  fs::remove_all(dir);
}

// ---------------------------------------------------------------------------------------------------------
// Bad input: one clear message each (the command line turns InputError into exit status 2).

TEST(Plasticity, BadPlasticityIsOneClearMessage) {
  const std::string key = "materials.ice.plasticity";
  expect_refused(plate_2d(false, 0.0, 0.3, plasticity("yield_tensile = -1.0e6\n")),
                 {"test.toml", key + ".yield_tensile'", "expected a positive number (Pa"});
  expect_refused(plate_2d(false, 0.0, 0.3, plasticity("yield_shear = 0.0\n")), {key + ".yield_shear'", "positive"});
  expect_refused(plate_2d(false, 0.0, 0.3, plasticity("yield_tensile = 1.0e6\nyield_compressive = -2.0\n")),
                 {key + ".yield_compressive'", "positive"});
  expect_refused(plate_2d(false, 0.0, 0.3, plasticity("yield_compressive = 1.0e6\n")),
                 {key + ".yield_tensile'", "missing"});
  expect_refused(plate_2d(false, 0.0, 0.3, plasticity("yield_tensile = 1.0e6\nyield = 1.0\n")),
                 {key + ".yield'", "unknown key"});
  expect_refused(
      plate_2d(false, 0.0, 0.3, plasticity("yield_tensile = 1.0e6\n") + "[bonding]\nlaw = \"lennard_jones\"\n"),
      {key + "'", "beam law"});
  expect_refused(plate_2d(false, 0.0, 0.3, plasticity("yield_tensile = 1.0e6\n") + "[bonding]\nloads = \"streamed\"\n"),
                 {key + "'", "stored"});
}

TEST(Plasticity, CommandLineRefusesBadPlasticityWithStatusTwo) {
  const std::string scene = std::string(NUMFRAC_SOURCE_DIR) + "/scenes/glen_shear_2d.toml";
  const CommandResult r = run_numfrac("check " + scene + " --set materials.ice.plasticity.yield_tensile=-1.0");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("materials.ice.plasticity.yield_tensile"), std::string::npos) << r.output;
}

}  // namespace

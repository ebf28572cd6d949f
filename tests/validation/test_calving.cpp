// Calving ([calving], src/run/parts/calving.hpp): a hand-built strip of four blocks whose joining bonds are cut
// at known steps gives exactly the expected catalogue (ids, parents, sizes, volumes, steps); bad [calving]
// keys are refused naming the key; the maximum-likelihood fits (src/analysis/calving.hpp) recover the exponent
// of synthetic samples drawn from a known power law within their stated uncertainty.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "analysis/calving.hpp"
#include "model/errors.hpp"
#include "physics/basal_friction.hpp"
#include "support/calving_strip.hpp"
#include "support/scenes.hpp"

namespace numfrac {
namespace {

using testing::TestRun;

// The particles whose initial x lies in [low, high): their count, 1 + their smallest global id, their volume.
struct Block {
  std::int64_t particles = 0, id = 0;
  double volume = 0.0;
};
Block block(const Particles<2>& p, double low, double high) {
  Block b;
  std::int64_t smallest = std::numeric_limits<std::int64_t>::max();
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    const double x = p.initial_position[a][0];
    if (x < low || x >= high) continue;
    ++b.particles;
    smallest = std::min(smallest, p.global_id[a]);
    b.volume += p.mass[a] / 910.0;
  }
  b.id = smallest + 1;
  return b;
}

TEST(Calving, CutBlocksGiveTheExpectedCatalogue) {
  TestRun<2> run(testing::calving_strip_scene());
  Simulation<2>& sim = run.sim;
  sim.set_dt(1e-5);
  const std::int64_t debris_gid = testing::strip_debris_particle(sim.particles());
  testing::run_calving_strip(sim, debris_gid);
  const Particles<2>& p = sim.particles();
  const Block glacier = block(p, -1.0, testing::kStripCuts[1]);
  const Block middle = block(p, testing::kStripCuts[1], testing::kStripCuts[0]);   // cut free at step 17
  const Block seaward = block(p, testing::kStripCuts[0], testing::kStripCuts[2]);  // cut free at step 7
  const Block tip = block(p, testing::kStripCuts[2], 10.0);                        // split off the seaward block
  ASSERT_GE(tip.particles, 4);
  ASSERT_LT(seaward.id, tip.id);  // the seaward block keeps its id: it holds the smaller global id

  const std::vector<std::vector<double>> icebergs = sim.calving().take_iceberg_rows();
  ASSERT_EQ(icebergs.size(), 3u);
  // step, time, id, parent, particles, volume
  const std::vector<std::vector<double>> expected = {
      {10.0, 10 * 1e-5, double(seaward.id), 0.0, double(seaward.particles + tip.particles),
       seaward.volume + tip.volume},
      {20.0, 20 * 1e-5, double(middle.id), 0.0, double(middle.particles), middle.volume},
      {30.0, 30 * 1e-5, double(tip.id), double(seaward.id), double(tip.particles), tip.volume}};
  for (std::size_t r = 0; r < 3; ++r) {
    EXPECT_EQ(icebergs[r][0], expected[r][0]) << "row " << r;
    EXPECT_DOUBLE_EQ(icebergs[r][1], expected[r][1]) << "row " << r;
    EXPECT_EQ(icebergs[r][2], expected[r][2]) << "row " << r;
    EXPECT_EQ(icebergs[r][3], expected[r][3]) << "row " << r;
    EXPECT_EQ(icebergs[r][4], expected[r][4]) << "row " << r;
    EXPECT_NEAR(icebergs[r][5], expected[r][5], 1e-12 * expected[r][5]) << "row " << r;
    // Nothing moves: the box lies within the blocks' initial extent and floats on no ocean.
    EXPECT_EQ(icebergs[r][20], 0.0);
  }

  // calving.csv: a row per detection (steps 5 .. 40); at the last, three icebergs and one particle of debris.
  const std::vector<std::vector<double>> rows = sim.calving().take_calving_rows();
  ASSERT_EQ(rows.size(), 8u);
  const std::vector<double>& last = rows.back();
  EXPECT_EQ(last[0], 40.0);
  EXPECT_EQ(last[2], double(glacier.particles));
  EXPECT_EQ(last[3], 3.0);  // icebergs now
  EXPECT_EQ(last[4], 3.0);  // icebergs reported
  double debris_volume = 0.0;
  for (std::size_t a = 0; a < p.n_owned; ++a)
    if (p.global_id[a] == debris_gid) debris_volume = p.mass[a] / 910.0;
  EXPECT_NEAR(last[7], debris_volume, 1e-12 * debris_volume);
  EXPECT_NEAR(last[5], middle.volume + seaward.volume + tip.volume, 1e-12 * last[5]);
  EXPECT_NEAR(last[6], middle.volume - debris_volume + seaward.volume + tip.volume, 1e-12 * last[6]);
  // The front: the glacier's most seaward particle centre.
  double front = -HUGE_VAL;
  for (std::size_t a = 0; a < p.n_owned; ++a)
    if (p.initial_position[a][0] < testing::kStripCuts[1]) front = std::max(front, p.position[a][0]);
  EXPECT_EQ(last[9], front);
  EXPECT_EQ(rows[0][3], 0.0);  // no iceberg before the first cut
  // Labels: glacier 0, each iceberg its id, the isolated particle debris.
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    const double x = p.initial_position[a][0];
    const std::int64_t label = sim.calving().labels()[a];
    if (p.global_id[a] == debris_gid) EXPECT_EQ(label, kCalvingDebris);
    else if (x < testing::kStripCuts[1]) EXPECT_EQ(label, kCalvingGlacier);
    else if (x < testing::kStripCuts[0]) EXPECT_EQ(label, middle.id);
    else if (x < testing::kStripCuts[2]) EXPECT_EQ(label, seaward.id);
    else EXPECT_EQ(label, tip.id);
  }
}

TEST(Calving, PrincipalExtentsOfARectangleOfPointsAreItsSides) {
  // Points uniform on an a x b grid: the variances (n^2 - 1)/12 h^2 -> sides as n grows; here exactly.
  const double a = 3.0, b = 1.0;
  const double sxx = a * a / 12.0, syy = b * b / 12.0;
  // Rotated by 30 degrees: the extents do not depend on the axes.
  const double c = std::cos(M_PI / 6.0), s = std::sin(M_PI / 6.0);
  const std::array<double, 6> m = {
      c * c * sxx + s * s * syy, s * s * sxx + c * c * syy, 0.0, c * s * (sxx - syy), 0.0, 0.0};
  const Vec3 e = principal_extents(m);
  EXPECT_NEAR(e[0], a, 1e-12);
  EXPECT_NEAR(e[1], b, 1e-12);
  EXPECT_NEAR(e[2], 0.0, 1e-12);
}

TEST(Calving, BadKeysAreRefusedNamingTheKey) {
  const std::string base = testing::calving_strip_scene();
  auto message = [&](const std::vector<std::string>& overrides) -> std::string {
    try {
      read_scene_text(base, "strip.toml", overrides);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(message({"calving.every=0"}).find("calving.every"), std::string::npos);
  EXPECT_NE(message({"calving.min_particles=-3"}).find("calving.min_particles"), std::string::npos);
  EXPECT_NE(message({"calving.glacier_group=\"nowhere\""}).find("no scene group is named 'nowhere'"),
            std::string::npos);
  EXPECT_NE(message({"calving.floating_fraction=1.5"}).find("calving.floating_fraction"), std::string::npos);
  EXPECT_NE(message({"calving.seaward=[0.0, 1.0]"}).find("calving.seaward"), std::string::npos);
  EXPECT_NE(message({"calving.size=3"}).find("calving.size"), std::string::npos);
  EXPECT_NE(message({"calving.front_bin_width=10.0"}).find("for 3D scenes"), std::string::npos);  // a 2D strip
  EXPECT_NE(message({"calving.front_excludes_glacier_group=1"}).find("calving.front_excludes_glacier_group"),
            std::string::npos);
  // The strip is a box: no raster base for its lattice to follow.
  EXPECT_NE(message({"lattice.follows_base=true"}).find("key 'lattice.follows_base'"), std::string::npos);
}

// calving_front.csv's rows (3D): a block whose seaward half is cut away on one side has a stepped front; each
// across-flow bin reports the largest x of its glacier particles, computed here from the particles.
TEST(Calving, FrontPerAcrossFlowBinFollowsAStep) {
  const std::string scene =
      "dimension = 3\n" + testing::rock() + testing::lattice_table("simple_cubic", "0.1") +
      testing::box_geometry("0.0, 0.0, 0.0", "1.0, 0.39, 0.2",
                            "subtract = [ { type = \"box\", min = [0.55, -1.0, -1.0], max = [2.0, 0.15, 1.0] } ]\n") +
      testing::fixed_group("anchor", "-1.0, -1.0, -1.0", "0.15, 1.0, 1.0") + testing::auto_steps(2) +
      testing::no_snapshots() + "[calving]\nevery = 1\nglacier_group = \"anchor\"\nfront_bin_width = 0.2\n";
  TestRun<3> run(scene);
  run.sim.step(false);
  run.sim.step(false);  // the detection at step 1 runs in the second step
  const Particles<3>& p = run.sim.particles();
  std::map<std::int64_t, double> expected;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    const auto bin = static_cast<std::int64_t>(std::floor(p.position[a][1] / 0.2));
    const auto [at, added] = expected.emplace(bin, p.position[a][0]);
    if (!added) at->second = std::max(at->second, p.position[a][0]);
  }
  ASSERT_EQ(expected.size(), 2u);
  const std::vector<std::vector<double>> rows = run.sim.calving().take_front_rows();
  ASSERT_EQ(rows.size(), 2u);  // one detection (step 1), two bins
  std::size_t r = 0;
  for (const auto& [bin, front] : expected) {
    EXPECT_EQ(rows[r][0], 1.0);
    EXPECT_EQ(rows[r][2], double(bin));
    EXPECT_DOUBLE_EQ(rows[r][3], 0.2 * double(bin));
    EXPECT_DOUBLE_EQ(rows[r][4], 0.2 * double(bin + 1));
    EXPECT_EQ(rows[r][5], front);
    ++r;
  }
  EXPECT_NEAR(rows[0][5], 0.5, 1e-6);  // the cut side: sites up to x = 0.5
  EXPECT_NEAR(rows[1][5], 1.0, 1e-6);  // the whole length
}

// calving.front_excludes_glacier_group: a held bottom layer (the glacier group) reaching 0.4 past the ice above
// it, as a raster body's held bed layer does at a calving front, is the front unless it is left out: then the
// front is the ice's, at x = 0.6, in calving.csv and in every across-flow bin.
TEST(Calving, FrontExcludingTheGlacierGroupIsTheIceAboveIt) {
  const auto rows_of = [](bool excludes) {
    const std::string scene =
        "dimension = 3\n" + testing::rock() + testing::lattice_table("simple_cubic", "0.1") +
        testing::box_geometry("0.0, 0.0, 0.0", "1.0, 0.39, 0.2",
                              "subtract = [ { type = \"box\", min = [0.65, -1.0, 0.05], max = [2.0, 1.0, 1.0] } ]\n") +
        testing::fixed_group("bed", "-1.0, -1.0, -1.0", "2.0, 1.0, 0.05") + testing::auto_steps(2) +
        testing::no_snapshots() + "[calving]\nevery = 1\nglacier_group = \"bed\"\nfront_bin_width = 0.2\n" +
        "front_excludes_glacier_group = " + (excludes ? "true" : "false") + "\n";
    TestRun<3> run(scene);
    run.sim.step(false);
    run.sim.step(false);  // the detection at step 1 runs in the second step
    std::vector<std::vector<double>> rows = run.sim.calving().take_front_rows();
    const std::vector<std::vector<double>> calving = run.sim.calving().take_calving_rows();
    EXPECT_EQ(calving.size(), 1u);
    if (!calving.empty()) rows.push_back({calving.back()[9]});  // calving.csv's front, last
    return rows;
  };
  for (const bool excludes : {false, true}) {
    const std::vector<std::vector<double>> rows = rows_of(excludes);
    ASSERT_EQ(rows.size(), 3u);  // two bins and calving.csv's front
    const double expected = excludes ? 0.6 : 1.0;
    EXPECT_NEAR(rows[0][5], expected, 1e-6) << "excludes = " << excludes;
    EXPECT_NEAR(rows[1][5], expected, 1e-6) << "excludes = " << excludes;
    EXPECT_NEAR(rows[2][0], expected, 1e-6) << "excludes = " << excludes;
  }
}

// Synthetic sizes v = v_min (1 - u)^(-1/(tau - 1)) for u uniform on [0, 1) (the inverse of the power law's
// distribution function), u from a fixed 64-bit generator (splitmix64), so that the samples are the same on
// every machine.
std::vector<double> power_law_samples(double tau, double v_min, std::size_t n, std::uint64_t seed,
                                      double cutoff = HUGE_VAL) {
  std::vector<double> out;
  std::uint64_t state = seed;
  auto uniform = [&] {
    std::uint64_t z = (state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return double((z ^ (z >> 31)) >> 11) * 0x1p-53;
  };
  while (out.size() < n) {
    const double v = v_min * std::pow(1.0 - uniform(), -1.0 / (tau - 1.0));
    // The cut-off by rejection: kept with probability exp(-(v - v_min) / v_c).
    if (cutoff == HUGE_VAL || uniform() < std::exp(-(v - v_min) / cutoff)) out.push_back(v);
  }
  return out;
}

TEST(Calving, PowerLawFitRecoversTheExponentWithinItsUncertainty) {
  for (const double tau : {1.5, 1.8, 2.2}) {
    const std::vector<double> v = power_law_samples(tau, 2.0, 3000, 7 + static_cast<std::uint64_t>(10 * tau));
    const PowerLawMle fit = fit_power_law_mle(v, 2.0);
    EXPECT_EQ(fit.samples, 3000);
    // The stated error (tau - 1)/sqrt(n): 0.009 to 0.022 here; within 3 of them.
    EXPECT_NEAR(fit.uncertainty, (tau - 1.0) / std::sqrt(3000.0), 0.1 * fit.uncertainty);
    EXPECT_LT(std::fabs(fit.exponent - tau), 3.0 * fit.uncertainty) << "tau " << tau << " fitted " << fit.exponent;
  }
}

TEST(Calving, CutoffFitRecoversExponentAndCutoffWithinTheirUncertainty) {
  const double tau = 1.6, v_min = 1.0, v_c = 200.0;
  const std::vector<double> v = power_law_samples(tau, v_min, 5000, 11, v_c);
  const CutoffFit fit = fit_power_law_cutoff(v, v_min);
  ASSERT_TRUE(fit.converged);
  EXPECT_GT(fit.exponent_uncertainty, 0.0);
  EXPECT_LT(std::fabs(fit.exponent - tau), 3.0 * fit.exponent_uncertainty) << "fitted " << fit.exponent;
  EXPECT_LT(std::fabs(fit.cutoff - v_c), 3.0 * fit.cutoff_uncertainty) << "fitted " << fit.cutoff;
  // The cut-off model explains these samples better than the pure power law.
  EXPECT_GT(fit.log_likelihood, fit.power_law_log_likelihood + 10.0);
  // On a pure power law it finds a cut-off far beyond the samples (no cut-off).
  const std::vector<double> pure = power_law_samples(tau, v_min, 5000, 13);
  const CutoffFit none = fit_power_law_cutoff(pure, v_min);
  EXPECT_GT(none.cutoff, *std::max_element(pure.begin(), pure.end()) / 10.0);
  EXPECT_LT(std::fabs(none.exponent - tau), 3.0 * std::max(none.exponent_uncertainty, 0.01));
}

TEST(Calving, CommandFitsTheCatalogueItReads) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("numfrac_calving_command_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::vector<double> v = power_law_samples(1.8, 5.0, 200, 3);
  {
    std::ofstream icebergs(dir / "icebergs.csv");
    icebergs.precision(17);
    icebergs << "step,time,id,parent,particles,volume\n";
    for (std::size_t k = 0; k < v.size(); ++k) icebergs << 10 * (k + 1) << ",1.0," << k + 1 << ",0,10," << v[k] << "\n";
    std::ofstream rows(dir / "calving.csv");
    rows << "step,time,glacier_particles,icebergs,icebergs_calved,calved_volume\n10,1.0,100,1,1,5.0\n";
  }
  // The figures are python/tests' business: an interpreter that fails leaves them out (a warning) quickly.
  const char* python = std::getenv("NUMFRAC_PYTHON");
  const std::string saved = python ? python : "";
  ::setenv("NUMFRAC_PYTHON", "/bin/false", 1);
  EXPECT_EQ(calving_command(dir.string(), 5), 0);
  if (python) ::setenv("NUMFRAC_PYTHON", saved.c_str(), 1);
  else ::unsetenv("NUMFRAC_PYTHON");
  std::ifstream fits(dir / "calving_fit.csv");
  std::string header, power_law;
  std::getline(fits, header);
  std::getline(fits, power_law);
  const PowerLawMle expected = fit_power_law_mle(v, *std::min_element(v.begin(), v.end()));
  std::stringstream cells(power_law);
  std::vector<std::string> cell;
  for (std::string c; std::getline(cells, c, ',');) cell.push_back(c);
  ASSERT_GE(cell.size(), 5u);
  EXPECT_EQ(cell[0], "power_law");
  EXPECT_EQ(std::stoll(cell[1]), 200);
  // The same fit (the command sums the sizes in ascending order: the last bits may differ).
  EXPECT_DOUBLE_EQ(std::strtod(cell[3].c_str(), nullptr), expected.exponent);
  EXPECT_DOUBLE_EQ(std::strtod(cell[4].c_str(), nullptr), expected.uncertainty);
  // A run without the catalogue is named.
  fs::remove(dir / "icebergs.csv");
  EXPECT_THROW(calving_command(dir.string(), 5), InputError);
  fs::remove_all(dir);
}

// The footloose mechanism (scenes/footloose_tongue_2d.toml, docs/calving.md): a floating tongue whose front is a
// submerged foot 50 m long calves one berg, floating, whose length is where the bending moment of an elastic
// beam on the water's foundation under the foot's buoyancy peaks: s* = pi / (2 sqrt 2) l + f / 2 from the
// front (the end-load solution's peak, the foot's load at its middle), l = (E h^3 / (12 rho_w g))^(1/4) the
// flexural length of the plane-stress tongue. Stated: within a factor 1.25 (the lattice's break point against
// the continuous beam's peak, a 5 m lattice across 52 m of ice).
TEST(Calving, FootlooseTongueCalvesABergOfTheFlexuralLength) {
  const Scene scene = read_scene_file(std::string(NUMFRAC_SOURCE_DIR) + "/scenes/footloose_tongue_2d.toml");
  Simulation<2> sim(scene, build_body<2>(scene));
  sim.set_dt(scene.time.safety * sim.step_bound(true).lanczos);
  ASSERT_EQ(sim.particles().n_owned, 2376u);
  const double young = 1.0e9, water = 1027.0, g = 9.81, foot = 50.0;
  const double thickness = 12 * 5.0 * std::sqrt(3.0) / 2.0;  // 12 rows 4.33 m apart
  const double flexural = std::pow(young * thickness * thickness * thickness / (12.0 * water * g), 0.25);
  const double predicted = M_PI / (2.0 * std::sqrt(2.0)) * flexural + 0.5 * foot;  // 230 m
  std::vector<std::vector<double>> icebergs;
  while (icebergs.empty() && sim.time() < 30.0) {
    sim.step(false);
    icebergs = sim.calving().take_iceberg_rows();
  }
  ASSERT_EQ(icebergs.size(), 1u) << "one berg calves by t = 30 s";
  const std::vector<double>& berg = icebergs[0];
  const double length = berg[13] - berg[10];  // max_x - min_x, centres +- radius
  std::printf("footloose: berg at t = %.2f s, %g particles, length %.1f m, predicted %.1f m (l = %.1f m)\n", berg[1],
              berg[4], length, predicted, flexural);
  EXPECT_EQ(berg[3], 0.0);      // off the glacier
  EXPECT_EQ(berg[20], 1.0);     // floating
  EXPECT_GT(berg[13], 1000.0);  // it holds the front (the foot): the tongue broke, not the foot
  EXPECT_GT(length, predicted / 1.25);
  EXPECT_LT(length, predicted * 1.25);
}

// [gravity_ramp]: a free plate (no damping, nothing but gravity) falls by the ramp's double integral, g T^2 (1/4 -
// 1/pi^2) at t = T for r(t) = (1 - cos(pi t / T)) / 2, and afterwards at g's full rate, its velocity g (t - T/2).
// Stated: 1e-3 relative (the leapfrog's error at 100 steps or more per T is O(dt^2 / T^2)).
TEST(Calving, GravityRampLetsAFreePlateFallByTheRampsIntegral) {
  const double g = 9.81, ramp = 0.01;
  const Scene scene = read_scene_text(
      "gravity = [0.0, -9.81]\n" + testing::plate_2d(false) + "\n[gravity_ramp]\ntime = " + std::to_string(ramp) + "\n",
      "ramp.toml");
  Simulation<2> sim(scene, build_body<2>(scene));
  // A whole number of steps per ramp, at most half the critical step.
  const int steps = static_cast<int>(std::ceil(ramp / (0.5 * sim.step_bound(true).lanczos)));
  ASSERT_GE(steps, 100);
  sim.set_dt(ramp / steps);
  const Particles<2>& p = sim.particles();
  const auto mean_drop = [&] {
    double sum = 0.0;
    for (std::size_t a = 0; a < p.n_owned; ++a) sum += p.initial_position[a][1] - p.position[a][1];
    return sum / double(p.n_owned);
  };
  for (int n = 0; n < steps; ++n) sim.step(false);
  const double drop = g * ramp * ramp * (0.25 - 1.0 / (M_PI * M_PI));
  EXPECT_NEAR(mean_drop(), drop, 1e-3 * drop);
  for (int n = 0; n < steps; ++n) sim.step(false);
  // The velocity after the step from 2 T - dt is v(2 T - dt/2) = g (2 T - dt/2 - T/2).
  const double expected_speed = g * (1.5 * ramp - 0.5 * sim.dt());
  for (std::size_t a = 0; a < p.n_owned; ++a) ASSERT_NEAR(-p.velocity[a][1], expected_speed, 1e-3 * expected_speed);
  // Without the table the plate falls at g from the first step: the ramp field is the only difference.
  const Scene whole = read_scene_text("gravity = [0.0, -9.81]\n" + testing::plate_2d(false), "whole.toml");
  Simulation<2> falling(whole, build_body<2>(whole));
  EXPECT_EQ(falling.external_forces().size(), 0u);
  EXPECT_EQ(sim.external_forces().size(), 1u);
  EXPECT_STREQ(sim.external_forces().name(0), "gravity_ramp");
  // A settling time that is not positive, or a missing one, is refused naming the key.
  testing::expect_refused(testing::plate_2d(false) + "\n[gravity_ramp]\ntime = 0.0\n",
                          {"gravity_ramp.time", "a positive number"});
  testing::expect_refused(testing::plate_2d(false) + "\n[gravity_ramp]\n", {"gravity_ramp.time"});
}

// The terminus resting on its bed raster (scenes/calving_terminus_resting_3d.toml at 60 m, 6338 particles):
// no layer held, the lattice following the bed, gravity and the sea's pressure ramped up over 2 s, a broken
// bond's pair touching at its rest length. At the ramp's end (t = 2 s) fewer than 10 % of the bonds are broken
// (measured 3.9 %; without the contact key 53 %, without the ramp 12 %, the held-layer scene at 60 m 32 %:
// docs/calving.md), and the lowest layer, which starts touching the bed, still rests on it: every such
// particle's gap to the contact surface within 0.05 of its radius of touching (none sunk in or lifted off;
// measured from 0.375 m in to touching, of a 30 m radius).
TEST(Calving, TerminusRestingOnItsBedSettlesWithoutShattering) {
  const Scene scene = read_scene_file(std::string(NUMFRAC_SOURCE_DIR) + "/scenes/calving_terminus_resting_3d.toml",
                                      {"lattice.spacing=60.0"});
  Simulation<3> sim(scene, build_body<3>(scene));
  sim.set_dt(scene.time.safety * sim.step_bound(true).lanczos);
  const Particles<3>& p = sim.particles();
  ASSERT_EQ(p.n_owned, 6338u);
  const BedSurface& bed = *scene.bed.raster;
  std::vector<std::size_t> on_bed;  // the lowest layer: touching the contact surface at the start
  for (std::size_t a = 0; a < p.n_owned; ++a)
    if (std::abs(bed.gap<3>(p.position[a]) - p.radius[a]) < 1e-6 * p.radius[a]) on_bed.push_back(a);
  ASSERT_GT(on_bed.size(), 800u);
  while (sim.time() < scene.gravity_ramp.time) sim.step(false);
  std::size_t broken = 0;
  for (std::size_t k = 0; k < sim.bonds().size(); ++k) broken += sim.bonds().alive[k] ? 0 : 1;
  const double broken_fraction = double(broken) / double(sim.bonds().size());
  double deepest = 0.0, highest = 0.0;  // m: the lowest layer's gap less its radius, most negative and positive
  for (const std::size_t a : on_bed) {
    const double off = bed.gap<3>(p.position[a]) - p.radius[a];
    deepest = std::min(deepest, off);
    highest = std::max(highest, off);
  }
  std::printf(
      "resting terminus at t = %.2f s: %zu of %zu bonds broken (%.2f %%); lowest layer (%zu) from %.3f to %.3f m "
      "of touching the bed\n",
      sim.time(), broken, sim.bonds().size(), 100.0 * broken_fraction, on_bed.size(), deepest, highest);
  EXPECT_LT(broken_fraction, 0.10);
  const double radius = 30.0;  // half the spacing
  EXPECT_GT(deepest, -0.05 * radius);
  EXPECT_LT(highest, 0.05 * radius);
}

}  // namespace
}  // namespace numfrac

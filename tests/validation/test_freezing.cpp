// Freezing at a distance (docs/models/melting-freezing.md, "Freezing at a distance"):
//  - the freezing rate law: of N0 candidate pairs held within the freezing distance, N0 (1 - exp(-lambda_f t))
//    have frozen by time t (4 binomial standard deviations), each new bond stress-free where it formed, joining a
//    candidate pair once, and the ledger closes;
//  - a new bond leaves the contact list and carries load: a refrozen pair pulled apart feels the bond's axial
//    stiffness;
//  - a run with new bonds continues bit for bit from a checkpoint, and gives the same bits on 1 and 2 threads;
//  - bad input: one clear message each.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "support/command.hpp"
#include "support/scenes.hpp"
#include "support/thrown_disc.hpp"

using namespace numfrac;
using namespace numfrac::testing;

namespace {

// A 2D triangular plate (spacing 0.1 m, about 350 discs) with contacts of a negligible stiffness (the pairs
// stay where they are) and freezing at `rate` (1/s).
std::string frozen_plate(double rate, const std::string& contacts = "stiffness = 1.0e-6\n") {
  return "\ndimension = 2\n" + ice("1.0e9", "0.3") + "[materials.ice.freezing]\nrate = " + toml_number(rate) +
         "\ndistance = 1.0\nseed = 7\n" + lattice_table("triangular", "0.1") + box_geometry("0.0, 0.0", "2.0, 1.5") +
         "[contacts]\nmodel = \"linear\"\n" + contacts + auto_steps(100) + no_snapshots();
}

// Every bond broken, then the plate shrunk by 1 % about the origin: every former bond's pair is 0.099 m apart,
// within the freezing distance r_i + r_j = 0.1 m, and no other pair is (next neighbours are 0.171 m apart).
template <int D>
std::size_t break_and_shrink(TestRun<D>& run) {
  const std::size_t n = run.sim.bonds().size();
  for (std::size_t k = 0; k < n; ++k) run.sim.break_bond(k);
  Particles<D>& p = run.sim.particles();
  for (std::size_t a = 0; a < p.n_owned; ++a) p.position[a] = 0.99 * p.position[a];
  return n;
}

// The rate law on a body whose former bonds' pairs (spacing a, now 0.99 a apart) are the candidates: the frozen
// count after 25 and 100 steps of lambda_f dt = 0.02 (lambda_f t = 0.5, 2) is N0 (1 - exp(-lambda_f t)) within 4
// binomial standard deviations; each new bond joins a former pair once, stress-free at 0.99 a; the ledger closes.
template <int D>
void check_rate_law(TestRun<D>& run, double dt, double spacing, std::size_t at_least) {
  const double rate = 1.0 / (50.0 * dt);
  run.sim.set_dt(dt);
  const std::size_t candidates = break_and_shrink(run);
  ASSERT_GT(candidates, at_least);
  const Particles<D>& p = run.sim.particles();
  std::set<std::pair<std::int64_t, std::int64_t>> former;
  for (std::size_t k = 0; k < candidates; ++k) {
    const std::int64_t gi = run.sim.bonds().gid_i(p, k), gj = run.sim.bonds().gid_j(p, k);
    former.insert({std::min(gi, gj), std::max(gi, gj)});
  }
  int steps = 0;
  for (const int until : {25, 100}) {
    for (; steps < until; ++steps) run.sim.step(steps % 25 == 0);
    const double expected_fraction = -std::expm1(-rate * dt * steps);
    const double expected = expected_fraction * static_cast<double>(candidates);
    const double sigma = std::sqrt(static_cast<double>(candidates) * expected_fraction * (1.0 - expected_fraction));
    EXPECT_NEAR(static_cast<double>(run.sim.bonds_frozen()), expected, 4.0 * sigma) << "after " << steps << " steps";
    std::cout << D << "D, after " << steps << " steps: " << run.sim.bonds_frozen() << " of " << candidates
              << " frozen, expected " << expected << " +- " << sigma << "\n";
  }
  const Bonds<D>& b = run.sim.bonds();
  std::set<std::pair<std::int64_t, std::int64_t>> joined;
  for (std::size_t k = candidates; k < b.size(); ++k) {
    const std::int64_t gi = b.gid_i(p, k), gj = b.gid_j(p, k);
    EXPECT_LT(gi, gj);
    EXPECT_TRUE(former.count({gi, gj})) << "bond " << k;
    EXPECT_TRUE(joined.insert({gi, gj}).second) << "pair frozen twice: bond " << k;
    EXPECT_TRUE(b.alive[k]);
    EXPECT_NEAR(b.rest_length[k], 0.99 * spacing, 1e-9 * spacing);
  }
  run.sim.step(true);
  const EnergyLedger& l = run.sim.ledger();
  EXPECT_LT(l.elastic, 1e-12);
  EXPECT_LT(l.relative_imbalance(), 1e-9);
}

TEST(Freezing, PairsWithinTheFreezingDistanceFreezeAtTheRateLaw) {
  TestRun<2> run(frozen_plate(1.0 / (50.0 * 1.0e-6)));
  check_rate_law(run, 1.0e-6, 0.1, 900);
}

// The same in 3D: an FCC block (spacing 0.01 m; next neighbours 0.0141 m apart, beyond the freezing distance).
TEST(Freezing, PairsWithinTheFreezingDistanceFreezeAtTheRateLaw3D) {
  const double dt = 1.0e-7;
  TestRun<3> run("\ndimension = 3\n" + rock() + "[materials.rock.freezing]\nrate = " + toml_number(1.0 / (50.0 * dt)) +
                 "\nseed = 3\n" + lattice_table("fcc", "0.01") + box_geometry("0.0, 0.0, 0.0", "0.05, 0.05, 0.05") +
                 "[contacts]\nmodel = \"linear\"\nstiffness = 1.0e-6\n" + auto_steps(100) + no_snapshots());
  check_rate_law(run, dt, 0.01, 1000);
}

// A pair that froze is bonded: the contact list drops it, and pulling it apart meets the bond's axial stiffness.
TEST(Freezing, ANewBondLeavesTheContactListAndCarriesLoad) {
  const double dt = 1.0e-6;
  TestRun<2> run(frozen_plate(1.0e9, "stiffness = 1.0e3\n"));  // lambda_f dt = 1000: every candidate freezes
  run.sim.set_dt(dt);
  const std::size_t candidates = break_and_shrink(run);
  run.sim.step(true);
  ASSERT_EQ(run.sim.bonds_frozen(), static_cast<std::int64_t>(candidates));
  run.sim.step(true);
  EXPECT_EQ(run.sim.contacts_touching(), 0u);  // every touching pair is bonded now
  // Stretch one new bond along its axis by 1e-6 m: its end j feels -k_n (1e-6 m) along the bond.
  const Bonds<2>& b = run.sim.bonds();
  const std::size_t k = candidates + candidates / 2;
  const Particles<2>& p = run.sim.particles();
  const Vec2 xi = p.position[b.i[k]], xj = p.position[b.j[k]];
  const Vec2 e = (1.0 / norm(xj - xi)) * (xj - xi);
  const double k_n = run.sim.body().stiffness_of(k).axial;
  const BondResult<2> r = run.sim.body().with_law_of(k, [&](const auto& law) {
    return law.evaluate(xi, xj + 1e-6 * e, p.orientation[b.i[k]], p.orientation[b.j[k]], b.frame_of(k),
                        b.rest_length[k]);
  });
  EXPECT_NEAR(dot(r.force_j, e), -k_n * 1e-6, 1e-3 * k_n * 1e-6);
}

std::string read_text(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// diagnostics.csv without its wall-clock columns and the contact list's build count (a restart builds the list
// at its first step, wherever the uninterrupted run built it: the count differs, the forces do not, as without
// freezing).
std::vector<std::string> diagnostics_rows(const std::filesystem::path& dir) {
  std::istringstream in(read_text(dir / "diagnostics.csv"));
  std::string header;
  std::getline(in, header);
  std::vector<bool> keep;
  std::istringstream names(header);
  for (std::string name; std::getline(names, name, ',');)
    keep.push_back(name != "wall_seconds" && name.rfind("seconds_", 0) != 0 && name != "contact_list_builds");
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

// A small disordered brittle disc thrown at a wall: bonds break at the impact and the crushed pairs freeze into
// new bonds, before and after the checkpoint.
std::string impact_scene() { return freezing_disc_scene(); }

TEST(Freezing, RestartFromACheckpointRestoresTheNewBondsBitForBit) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("numfrac_freezing_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  {
    std::ofstream scene(dir / "impact.toml");
    scene << impact_scene();
  }
  const fs::path whole = dir / "whole";
  const CommandResult w = run_numfrac("run " + (dir / "impact.toml").string() + " --out " + whole.string() +
                                      " --steps 2000 --checkpoint-every 1000 --quiet");
  ASSERT_EQ(w.status, 0) << w.output;
  const std::vector<std::string> rows = diagnostics_rows(whole);
  ASSERT_GT(rows.size(), 30u);
  ASSERT_NE(rows[0].find(",bonds_frozen"), std::string::npos) << rows[0];
  // New bonds before the checkpoint (row 21: step 1000) and after it.
  auto frozen = [&](std::size_t row) {
    const std::string& r = rows[row];
    const std::size_t last = r.find_last_of(',', r.size() - 2);
    return std::stod(r.substr(last + 1));
  };
  EXPECT_GT(frozen(21), 0.0);
  EXPECT_GT(frozen(rows.size() - 1), frozen(21));
  const fs::path again = dir / "again";
  fs::copy(whole, again, fs::copy_options::recursive);
  const CommandResult r =
      run_numfrac("run --restart " + (again / "checkpoints" / "checkpoint_000000001000.h5").string() + " --quiet");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(diagnostics_rows(again), rows);
  // The same bits on another thread count (the candidates are drawn per pair and created in global-id order).
  const char* threads = std::getenv("OMP_NUM_THREADS");
  const std::string saved = threads ? threads : "";
  setenv("OMP_NUM_THREADS", saved == "2" ? "1" : "2", 1);
  const fs::path other = dir / "other";
  const CommandResult t = run_numfrac("run " + (dir / "impact.toml").string() + " --out " + other.string() +
                                      " --steps 2000 --checkpoint-every 1000 --quiet");
  if (threads) setenv("OMP_NUM_THREADS", saved.c_str(), 1);
  else unsetenv("OMP_NUM_THREADS");
  ASSERT_EQ(t.status, 0) << t.output;
  EXPECT_EQ(diagnostics_rows(other), rows);
  fs::remove_all(dir);
}

TEST(Freezing, BadFreezingIsOneClearMessage) {
  const std::string base = "\ndimension = 2\n" + ice("1.0e9", "0.3") + lattice_table("triangular", "0.1") +
                           box_geometry("0.0, 0.0", "1.0, 1.0") + auto_steps(10) + no_snapshots();
  const std::string contacts = "[contacts]\nmodel = \"linear\"\n";
  expect_refused(base + contacts + "[materials.ice.freezing]\nrate = -1.0\n",
                 {"materials.ice.freezing.rate", "positive"});
  expect_refused(base + contacts + "[materials.ice.freezing]\ndistance = 0.5\n",
                 {"materials.ice.freezing.rate", "missing"});
  expect_refused(base + contacts + "[materials.ice.freezing]\nrate = 1.0\ndistance = 1.5\n",
                 {"materials.ice.freezing.distance", "(0, 1]"});
  expect_refused(base + "[materials.ice.freezing]\nrate = 1.0\n", {"materials.ice.freezing", "[contacts]"});
}

}  // namespace

// The parallel contract (docs/parallel.md), run by ctest under mpiexec with 1, 2 and 4 ranks and 1 and 2
// threads, one ctest test per case and cell: a distributed run (on one rank too: the distributed path, forced)
// ends in the bit-identical particle states and the same broken bonds as the one-rank path, its ghosts hold
// their owners' state, counts are conserved, and the snapshot file is the same; also when numfrac runs in a
// part of the job (a sub-communicator) beside another run (on 2 and 4 ranks).
#include <gtest/gtest.h>
#include <mpi.h>
#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include "io/particle_file.hpp"
#include "io/scene_reader.hpp"
#include "io/snapshot_writer.hpp"
#include "partition/reproducible_sum.hpp"
#include "run/checkpoint.hpp"
#include "run/distributed.hpp"
#include "run/parts/fretting.hpp"
#include "run/run_loop.hpp"
#include "scene/builder.hpp"
#include "support/calving_strip.hpp"
#include "support/scene_text.hpp"
#include "support/thrown_disc.hpp"

namespace numfrac {
namespace {

const Communicator* g_comm = nullptr;

// A plate (2D) or block (3D) held at x = 0 and driven at the other end into it and sideways: it cracks, and
// the pairs of broken bonds squeezed together touch as contacts. Disordered strengths, damping.
std::string driven_body(int dimension) {
  const bool two = dimension == 2;
  std::string s = two ? R"(
dimension = 2
[materials.ice]
density = 910.0
young = 1.0e9
poisson = 0.2
damping = 20.0
tensile_strength = 1.5e6
shear_strength = 1.5e6
strength_disorder = 0.5
[lattice]
type = "triangular"
spacing = 0.05
[geometry]
shape = { type = "box", min = [0.0, 0.0], max = [1.2, 0.6] }
[groups.clamp]
region = { type = "box", min = [-1.0, -1.0], max = [0.001, 2.0] }
fixed = true
[groups.drive]
region = { type = "box", min = [1.199, -1.0], max = [2.0, 2.0] }
velocity = [-0.4, 0.8]
)"
                      : R"(
dimension = 3
[materials.rock]
density = 2500.0
young = 3.0e9
poisson = 0.2
damping = 20.0
tensile_strength = 3.0e6
shear_strength = 3.0e6
strength_disorder = 0.5
[lattice]
type = "fcc"
spacing = 0.01
[geometry]
shape = { type = "box", min = [0.0, 0.0, 0.0], max = [0.1, 0.04, 0.04] }
[groups.clamp]
region = { type = "box", min = [-1.0, -1.0, -1.0], max = [0.001, 1.0, 1.0] }
fixed = true
[groups.drive]
region = { type = "box", min = [0.089, -1.0, -1.0], max = [1.0, 1.0, 1.0] }
velocity = [-0.4, 0.8, 0.0]
)";
  s += R"(
[fracture]
seed = 11
[contacts]
model = "linear"
restitution = 0.3
friction = 0.5
[time]
dt = "auto"
safety = 0.3
steps = 1
[output]
snapshots = false
)";
  return s;
}

struct Outcome {
  bool distributed = false;  // the run had a Domain (the distributed path), on every rank
  std::vector<double> state;
  std::vector<std::int64_t> broken;
  std::vector<BreakEvent> events;
  EnergyLedger ledger;
  std::int64_t list_builds = 0;
  std::size_t touching = 0;
  std::int64_t melted = 0;                     // bonds melted (docs/models/melting-freezing.md)
  std::int64_t yielded = 0;                    // bonds re-formed at yield (docs/models/plasticity.md)
  std::size_t most_touching_across_faces = 0;  // one rank: the most pairs touching across periodic faces at a step
};

// The distributed path on any rank count, one rank included.
SetupOptions distributed_path() {
  SetupOptions options;
  options.distributed = true;
  return options;
}

template <int D>
Outcome run_distributed(const Scene& scene, const Communicator& comm, int steps, int repartition_every = 0,
                        std::int64_t* moved = nullptr) {
  DistributedSetup<D> setup = set_up_simulation<D>(scene, comm, distributed_path());
  Simulation<D>& sim = *setup.sim;
  sim.set_dt(scene.time.safety * setup.bound.lanczos);
  const Rebalancer<D> scene_options(scene, sim);  // [parallel]'s repartitioner and costs, as a run sets them
  Outcome out;
  out.distributed = comm.sum(std::int64_t{sim.domain() != nullptr}) == comm.size();
  for (int n = 0; n < steps; ++n) {
    if (repartition_every > 0 && n > 0 && n % repartition_every == 0) {
      const auto [changed, cut] = sim.repartition();
      if (moved) *moved += changed;
      // Nothing is lost or doubled on the way.
      EXPECT_EQ(comm.sum(static_cast<std::int64_t>(sim.particles().n_owned)),
                static_cast<std::int64_t>(sim.total_particles()));
      std::int64_t bonds_here = 0, alive_here = 0;
      for (std::size_t k = 0; k < sim.bonds().size(); ++k)
        if (static_cast<std::size_t>(sim.bonds().i[k]) < sim.particles().n_owned) {
          ++bonds_here;
          alive_here += sim.bonds().alive[k];
        }
      EXPECT_EQ(comm.sum(bonds_here), static_cast<std::int64_t>(sim.total_bonds()));
      EXPECT_EQ(comm.sum(alive_here), static_cast<std::int64_t>(sim.live_bonds()));
    }
    sim.step(n % 25 == 0 || n + 1 == steps);
    for (const BreakEvent& e : gather_events(sim.take_events(), comm)) out.events.push_back(e);
  }
  out.state = gather_state(sim, comm);
  out.broken = gather_broken_bonds(sim, comm);
  out.ledger = sim.ledger();
  out.list_builds = sim.contact_list_builds();
  out.touching = sim.contacts_touching();
  out.melted = sim.bonds_melted();
  out.yielded = sim.bonds_yielded();
  return out;
}

// The one-rank reference, computed on rank 0 alone.
template <int D>
Outcome run_one_rank(const Scene& scene, int steps) {
  Simulation<D> sim(scene, build_body<D>(scene));
  sim.set_dt(scene.time.safety * sim.step_bound(true).lanczos);
  Outcome out;
  for (int n = 0; n < steps; ++n) {
    sim.step(n % 25 == 0 || n + 1 == steps);
    for (const BreakEvent& e : sim.take_events()) out.events.push_back(e);
    out.most_touching_across_faces = std::max(out.most_touching_across_faces, sim.contacts_touching_across_faces());
  }
  const Particles<D>& p = sim.particles();
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    for (int c = 0; c < D; ++c) out.state.push_back(p.position[a][c]);
    for (int c = 0; c < D; ++c) out.state.push_back(p.velocity[a][c]);
    if constexpr (D == 2) {
      out.state.push_back(p.orientation[a]);
      out.state.push_back(p.angular_velocity[a]);
    } else {
      const Quat& q = p.orientation[a];
      out.state.insert(out.state.end(), {q.w, q.x, q.y, q.z});
      for (int c = 0; c < 3; ++c) out.state.push_back(p.angular_velocity[a][c]);
    }
  }
  for (std::size_t k = 0; k < sim.bonds().size(); ++k)
    if (!sim.bonds().alive[k])
      out.broken.insert(out.broken.end(),
                        {sim.bonds().gid_i(sim.particles(), k), sim.bonds().gid_j(sim.particles(), k)});
  out.ledger = sim.ledger();
  out.list_builds = sim.contact_list_builds();
  out.touching = sim.contacts_touching();
  out.melted = sim.bonds_melted();
  out.yielded = sim.bonds_yielded();
  return out;
}

// The run on comm's ranks against the one-rank path, computed on comm's rank 0 alone. one_rank_text: the
// one-rank reference's scene, when it differs (default: the same scene).
// Every state value of every particle in every bit, the same broken bonds, and the same events in the same order.
void expect_same_states_and_breaks(const Outcome& many, const Outcome& one) {
  ASSERT_EQ(many.state.size(), one.state.size());
  std::size_t differing = 0;
  for (std::size_t k = 0; k < one.state.size(); ++k)
    differing += std::memcmp(&many.state[k], &one.state[k], sizeof(double)) != 0;
  EXPECT_EQ(differing, 0u) << "state values that differ in any bit from the one-rank run";
  EXPECT_EQ(many.broken, one.broken);
  ASSERT_EQ(many.events.size(), one.events.size());
  for (std::size_t e = 0; e < one.events.size(); ++e) {
    EXPECT_EQ(many.events[e].step, one.events[e].step);
    EXPECT_EQ(many.events[e].gid_i, one.events[e].gid_i);
    EXPECT_EQ(many.events[e].gid_j, one.events[e].gid_j);
    EXPECT_EQ(many.events[e].normal_stress, one.events[e].normal_stress);
  }
}

template <int D>
void expect_identical_to_one_rank_on(const Communicator& comm, const std::string& text, int steps,
                                     int repartition_every = 0, const std::string& one_rank_text = "") {
  const Scene scene = read_scene_text(text, "driven_body");
  std::int64_t moved = 0;
  const Outcome many = run_distributed<D>(scene, comm, steps, repartition_every, &moved);
  ASSERT_TRUE(many.distributed) << "the run took the one-rank path, not the distributed one";
  if (repartition_every > 0 && comm.size() > 1) {
    EXPECT_GT(moved, 0) << "the repartitions moved no particle";
  }
  if (!comm.is_root()) return;
  if (repartition_every > 0)
    std::printf("repartitions every %d steps moved %lld particles in all\n", repartition_every,
                static_cast<long long>(moved));
  const Outcome one =
      run_one_rank<D>(one_rank_text.empty() ? scene : read_scene_text(one_rank_text, "driven_body"), steps);
  std::printf(
      "%dD on %d ranks x %d threads: %zu particles' states, %zu broken bonds, %zu contacts touching, %lld list "
      "builds; ledger %.3e (one rank %.3e)\n",
      D, comm.size(), omp_get_max_threads(), one.state.size() / (D == 2 ? 6 : 13), one.broken.size() / 2, one.touching,
      static_cast<long long>(one.list_builds), many.ledger.relative_imbalance(), one.ledger.relative_imbalance());
  // The scene must exercise what the contract is about.
  ASSERT_GT(one.broken.size() / 2, 20u);
  ASSERT_GT(one.touching, 0u);
  expect_same_states_and_breaks(many, one);
  // A migration rebuilds the contact list (with the springs carried over): more builds, same forces.
  if (repartition_every == 0) {
    EXPECT_EQ(many.list_builds, one.list_builds);
  }
  EXPECT_EQ(many.touching, one.touching);
  // On one rank (whatever the bond pass: stored or streamed, whose energies bond_energy_sum
  // evaluates again) the ledger has the same bits. Over several ranks its terms are sums over ranks: equal
  // to round-off, not bit for bit.
  if (comm.size() == 1) {
    EXPECT_EQ(std::memcmp(&many.ledger.elastic, &one.ledger.elastic, sizeof(double)), 0);
    EXPECT_EQ(std::memcmp(&many.ledger.broken_bonds, &one.ledger.broken_bonds, sizeof(double)), 0);
  }
  const double scale =
      std::fabs(one.ledger.kinetic()) + std::fabs(one.ledger.elastic) + std::fabs(one.ledger.external_work);
  EXPECT_NEAR(many.ledger.elastic, one.ledger.elastic, 1e-12 * scale);
  EXPECT_NEAR(many.ledger.kinetic(), one.ledger.kinetic(), 1e-12 * scale);
  EXPECT_NEAR(many.ledger.broken_bonds, one.ledger.broken_bonds, 1e-12 * scale);
  EXPECT_NEAR(many.ledger.contact_work, one.ledger.contact_work, 1e-12 * scale);
  EXPECT_LT(many.ledger.relative_imbalance(), 1e-4);
}

template <int D>
void expect_identical_to_one_rank(const std::string& text, int steps, int repartition_every = 0,
                                  const std::string& one_rank_text = "") {
  expect_identical_to_one_rank_on<D>(*g_comm, text, steps, repartition_every, one_rank_text);
}

TEST(Distributed, CrackedPlate2DIsBitIdenticalToOneRank) { expect_identical_to_one_rank<2>(driven_body(2), 1500); }

// The particle-averaged criterion: a failing particle gives up its worst bond; a bond to a ghost breaks when
// either end's rank says so (the picks are shared with the ghosts).
TEST(Distributed, ParticleCriterionPlate2DIsBitIdenticalToOneRank) {
  std::string text = driven_body(2);
  text.replace(text.find("[fracture]\nseed = 11"), 20, "[fracture]\nseed = 11\ncriterion = \"particle\"");
  expect_identical_to_one_rank<2>(text, 1500);
}

TEST(Distributed, CrackedBlock3DIsBitIdenticalToOneRank) { expect_identical_to_one_rank<3>(driven_body(3), 600); }

// bonding.loads = "streamed" (each bond evaluated once, no per-bond loads kept) on any rank and thread count
// against the one-rank run that stores the loads: the same bits, the same breaks. 3D runs the lanes kernel,
// 2D the reference law.
TEST(Distributed, StreamedLoadsBlock3DIsBitIdenticalToStoredOnOneRank) {
  expect_identical_to_one_rank<3>(driven_body(3) + "\n[bonding]\nloads = \"streamed\"\n", 600, 0, driven_body(3));
}
TEST(Distributed, StreamedLoadsPlate2DIsBitIdenticalToStoredOnOneRank) {
  expect_identical_to_one_rank<2>(driven_body(2) + "\n[bonding]\nloads = \"streamed\"\n", 1500, 0, driven_body(2));
}

// A plate thrown across the domain at a wall: it travels many particle diameters (every particle's contact
// neighbourhood changes ranks' bounding boxes), shatters on the wall and its pieces touch.
std::string thrown_plate() {
  std::string text = driven_body(2);
  const std::string drive =
      "[groups.drive]\nregion = { type = \"box\", min = [1.199, -1.0], max = [2.0, 2.0] }\nvelocity = [-0.4, 0.8]\n";
  const std::string clamp =
      "[groups.clamp]\nregion = { type = \"box\", min = [-1.0, -1.0], max = [0.001, 2.0] }\nfixed = true\n";
  text.replace(text.find(drive), drive.size(),
               "[groups.all]\nregion = { type = \"box\", min = [-10.0, -10.0], max = [10.0, 10.0] }\ninitial_velocity "
               "= [-30.0, 0.0]\n"
               "[walls.stop]\npoint = [-0.3, 0.0]\nnormal = [1.0, 0.0]\nfriction = 0.3\n");
  text.replace(text.find(clamp), clamp.size(), "");
  return text;
}

TEST(Distributed, PlateThrownAtAWallIsBitIdenticalToOneRank) { expect_identical_to_one_rank<2>(thrown_plate(), 1500); }

// The cracking plate pressed from above by a disc indenter under force control, free to slide and roll: the
// disc's equation of motion takes the contact force summed over every rank's particles (the reproducible sum),
// so its path, and the plate's, are the same bits on any ranks x threads.
std::string plate_under_disc() {
  return driven_body(2) + R"(
[indenters.press]
shape = "disc"
center = [0.6, 0.7905]
radius = 0.2
x = "free"
y = { force = -2.0e4 }
rz = "free"
mass = 10.0
initial_velocity = [0.5, -2.0]
)";
}

TEST(Distributed, PlatePressedByAForceControlledDiscIsBitIdenticalToOneRank) {
  expect_identical_to_one_rank<2>(plate_under_disc(), 1500);
}

// The cracking plate under gravity, half in the sea (water pressure with a tide, drag) and on a bed with a
// Weertman sliding law: the ocean forces read each particle's missing neighbours (its surface patch), which on
// several ranks include ghosts, and the bed's wall springs migrate with their particles; the states stay the
// same bits on any ranks x threads.
std::string plate_in_the_sea() {
  std::string text = driven_body(2);
  text.insert(text.find("[materials.ice]"), "gravity = [0.0, -9.81]\n");
  text.insert(text.find("[fracture]"), R"([ocean]
sea_level = 0.35
density = 1027.0
tide = { amplitude = 0.05, period = 0.01 }
drag = { coefficient = 1.0 }
[bed]
plane = { point = [0.0, -0.025], normal = [0.0, 1.0] }
friction = { law = "weertman", c = 1.0e5, m = 3.0 }
)");
  return text;
}

TEST(Distributed, CrackingPlateInTheSeaOnABedIsBitIdenticalToOneRank) {
  expect_identical_to_one_rank<2>(plate_in_the_sea(), 1500);
}

// The shipped 3D terminus (scenes/glacier_terminus_3d.toml) at twice its spacing (60 m, about 6000 particles),
// with tensile and shear strengths so that bonds break: the raster bed as its contact surface with linear
// sliding (beta from a raster), water pressure (no water on the upstream cut), drag and the inflow from a raster,
// all read by ghosts near the cuts. The states, broken bonds and events are the one-rank run's bits; the ledger's
// terms are sums over ranks and differ in the last bits (not compared).
TEST(Distributed, GlacierTerminus3DIsBitIdenticalToOneRank) {
  const Scene scene = read_scene_file(
      std::string(NUMFRAC_SOURCE_DIR) + "/scenes/glacier_terminus_3d.toml",
      {"lattice.spacing=60.0", "materials.ice.tensile_strength=2.0e5", "materials.ice.shear_strength=4.0e5"});
  const int steps = 100;
  const Outcome many = run_distributed<3>(scene, *g_comm, steps);
  ASSERT_TRUE(many.distributed) << "the run took the one-rank path, not the distributed one";
  if (!g_comm->is_root()) return;
  const Outcome one = run_one_rank<3>(scene, steps);
  std::printf("terminus on %d ranks x %d threads: %zu particles, %zu broken bonds, %zu contacts touching\n",
              g_comm->size(), omp_get_max_threads(), one.state.size() / 13, one.broken.size() / 2, one.touching);
  ASSERT_GT(one.touching, 0u) << "the ice must reach the bed, where friction and the grounded rule act";
  expect_same_states_and_breaks(many, one);
  EXPECT_EQ(many.touching, one.touching);
}

// The same with the graph cut anew every 100 steps: particles, bonds, contact and wall springs migrate to new
// ranks as the plate shatters, and the run stays bit-identical to one rank.
TEST(Distributed, RepartitionedThrownPlateMigratesAndStaysBitIdentical) {
  expect_identical_to_one_rank<2>(thrown_plate(), 1500, 100);
}

TEST(Distributed, RepartitionedCrackedBlock3DMigratesAndStaysBitIdentical) {
  expect_identical_to_one_rank<3>(driven_body(3), 600, 75);
}

// The same with PT-Scotch as the repartitioner ([parallel] repartitioner = "scotch", docs/parallel.md).
TEST(Distributed, RepartitionedByScotchThrownPlateMigratesAndStaysBitIdentical) {
  expect_identical_to_one_rank<2>(thrown_plate() + "[parallel]\nrepartitioner = \"scotch\"\n", 1500, 100);
}

TEST(Distributed, RepartitionedByScotchCrackedBlock3DMigratesAndStaysBitIdentical) {
  expect_identical_to_one_rank<3>(driven_body(3) + "[parallel]\nrepartitioner = \"scotch\"\n", 600, 75);
}

// The [parallel] rule (run/distributed.hpp, Rebalancer) on the thrown plate, with Zoltan's graph method (the
// other tests repartition with the default, RCB) and contacts weighted heavily
// so that the ranks holding the pieces on the wall carry more modelled cost: on several ranks it measures the
// imbalance every 100 steps, repartitions when it exceeds 1.1 and pays, brings it to at most 1.1,
// and the run keeps the bits of one rank.
TEST(Distributed, RebalancedThrownPlateRepartitionsWhenImbalancedAndStaysBitIdentical) {
  const std::string text =
      thrown_plate() +
      "[parallel]\nbalance_every = 100\nimbalance_threshold = 1.1\ncost_contact = 20.0\nrepartitioner = \"graph\"\n";
  const Scene scene = read_scene_text(text, "rebalanced_plate");
  const int steps = 1500;
  DistributedSetup<2> setup = set_up_simulation<2>(scene, *g_comm, distributed_path());
  Simulation<2>& sim = *setup.sim;
  sim.set_dt(scene.time.safety * setup.bound.lanczos);
  Rebalancer<2> rebalancer(scene, sim);
  EXPECT_EQ(rebalancer.active(), g_comm->size() > 1);
  Outcome many;
  const auto t0 = std::chrono::steady_clock::now();
  for (int n = 0; n < steps; ++n) {
    rebalancer.check(n, n, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    sim.step(n % 25 == 0 || n + 1 == steps);
    for (const BreakEvent& e : gather_events(sim.take_events(), *g_comm)) many.events.push_back(e);
  }
  many.state = gather_state(sim, *g_comm);
  many.broken = gather_broken_bonds(sim, *g_comm);
  if (g_comm->size() > 1) {
    EXPECT_EQ(rebalancer.checks().size(), static_cast<std::size_t>((steps - 1) / 100));
    EXPECT_GT(rebalancer.repartitions(), 0) << "the rule never repartitioned";
    for (const auto& c : rebalancer.checks()) {
      if (c.repartitioned) {
        EXPECT_GT(c.predicted_imbalance, 1.1);  // the imbalance extrapolated to the next check
        EXPECT_LE(c.imbalance_after, 1.1) << "at step " << c.step;
        EXPECT_GT(c.moved, 0);
      }
      if (g_comm->is_root())
        std::printf("step %lld: modelled imbalance %.3f%s\n", static_cast<long long>(c.step), c.imbalance,
                    c.repartitioned ? (", repartitioned to " + std::to_string(c.imbalance_after)).c_str() : "");
    }
  }
  if (!g_comm->is_root()) return;
  const Outcome one = run_one_rank<2>(scene, steps);
  ASSERT_GT(one.broken.size() / 2, 20u);
  expect_same_states_and_breaks(many, one);
}

// A random packing (two materials, per-particle stiffness and Weibull strength factors, contacts) takes the
// whole-body path: every rank builds the packing, METIS cuts its bond graph.
TEST(Distributed, TornRandomPacking2DIsBitIdenticalToOneRank) {
  const std::string text = R"(
dimension = 2
[materials.ice]
density = 910.0
young = 9.0e9
poisson = 0.3
damping = 200.0
tensile_strength = 1.0e6
shear_strength = 2.0e6
young_factor = { distribution = "uniform", min = 0.7, max = 1.3 }
strength_factor = { distribution = "weibull", modulus = 4.0 }
[materials.grit]
density = 2600.0
young = 30.0e9
poisson = 0.25
tensile_strength = 5.0e6
shear_strength = 10.0e6
[packing]
mode = "loose"
packing_fraction = 0.70
radius = { distribution = "lognormal", median = 0.01, sigma = 0.25, min = 0.006, max = 0.018 }
materials = ["ice", "grit"]
fractions = [0.9, 0.1]
seed = 2
thickness = 0.02
[geometry]
shape = { type = "box", min = [0.0, 0.0], max = [0.5, 0.25] }
[bonding]
law = "shear_beam"
[contacts]
model = "linear"
restitution = 0.3
friction = 0.5
[groups.left]
region = { type = "box", min = [-1.0, -1.0], max = [0.03, 2.0] }
velocity = [-0.5, 0.2]
[groups.right]
region = { type = "box", min = [0.47, -1.0], max = [3.0, 2.0] }
velocity = [0.5, -0.2]
[time]
dt = "auto"
safety = 0.3
steps = 1
[output]
snapshots = false
)";
  expect_identical_to_one_rank<2>(text, 1200);
}

// A random packing half in the sea (water pressure with a tide, drag) on a plane bed with linear sliding, torn
// apart: its bond-sum surface patches read ghosts' positions, and each material's fabric tensor is a sum over
// ranks made at set-up (reproducible), so the states and breaks are the one-rank run's bits.
TEST(Distributed, TornRandomPackingInTheSeaIsBitIdenticalToOneRank) {
  const std::string text = R"(
dimension = 2
gravity = [0.0, -9.81]
[materials.ice]
density = 910.0
young = 9.0e9
poisson = 0.2
damping = 200.0
tensile_strength = 1.0e6
shear_strength = 2.0e6
strength_factor = { distribution = "weibull", modulus = 4.0 }
[packing]
radius = { distribution = "uniform", min = 0.008, max = 0.012 }
seed = 2
thickness = 0.02
[geometry]
shape = { type = "box", min = [0.0, 0.0], max = [0.5, 0.25] }
[contacts]
model = "linear"
restitution = 0.3
friction = 0.5
[groups.left]
region = { type = "box", min = [-1.0, -1.0], max = [0.03, 2.0] }
velocity = [-0.5, 0.2]
[groups.right]
region = { type = "box", min = [0.47, -1.0], max = [3.0, 2.0] }
velocity = [0.5, -0.2]
[ocean]
sea_level = 0.15
density = 1027.0
tide = { amplitude = 0.02, period = 0.01 }
drag = { coefficient = 1.0 }
[bed]
plane = { point = [0.0, -0.002], normal = [0.0, 1.0] }
friction = { law = "linear", beta = 1.0e6 }
[time]
dt = "auto"
safety = 0.3
steps = 1
[output]
snapshots = false
)";
  expect_identical_to_one_rank<2>(text, 1200);
}

// Two bodies ([bodies.NAME]: a spinning, disordered rock disc thrown at an ice block) take the whole-body
// path: built on every rank, cut by the bond graph; the impact breaks bonds in both and they touch.
TEST(Distributed, BallThrownAtABlockIsBitIdenticalToOneRank) {
  const std::string text = R"(
dimension = 2
[materials.ice]
density = 910.0
young = 1.0e9
poisson = 0.3
tensile_strength = 1.0e6
shear_strength = 2.0e6
[materials.rock]
density = 2600.0
young = 2.0e10
poisson = 0.2
tensile_strength = 5.0e6
shear_strength = 1.0e7
strength_disorder = 0.3
[bodies.ball]
lattice = { type = "triangular", spacing = 0.01, material = "rock" }
shape = { type = "disc", center = [0.0, 0.0], radius = 0.05 }
offset = [0.15, 0.1555]
velocity = [0.0, -10.0]
angular_velocity = 50.0
[bodies.block]
lattice = { type = "triangular", spacing = 0.01, material = "ice" }
shape = { type = "box", min = [0.0, 0.0], max = [0.3, 0.1] }
[fracture]
seed = 3
[contacts]
restitution = 0.5
friction = 0.3
[time]
dt = "auto"
steps = 1500
[output]
snapshots = false
)";
  expect_identical_to_one_rank<2>(text, 1500);
}

// Periodic cells (docs/models/periodic.md) take the whole-body path; the bonds across the periodic faces reach
// image slots that every rank places from their origins (owned or ghosts) after each ghost update. A cell
// sheared until its bonds break: the same states and broken bonds as one rank, bit for bit.
template <int D>
void expect_periodic_identical_to_one_rank(const std::string& text, int steps) {
  const Scene scene = read_scene_text(text, "periodic_cell");
  const Outcome many = run_distributed<D>(scene, *g_comm, steps);
  ASSERT_TRUE(many.distributed);
  if (!g_comm->is_root()) return;
  const Outcome one = run_one_rank<D>(scene, steps);
  std::printf("%dD periodic cell on %d ranks x %d threads: %zu broken bonds\n", D, g_comm->size(),
              omp_get_max_threads(), one.broken.size() / 2);
  ASSERT_GT(one.broken.size() / 2, 10u);
  expect_same_states_and_breaks(many, one);
}

// 24 x 7 cells, periodic along x and y, sheared at 0.2 1/s: bonds break from about gamma = 1.5e-3 on.
std::string sheared_periodic_plate(const std::string& extra = "") {
  return R"(
dimension = 2
[materials.ice]
density = 910.0
young = 1.0e9
poisson = 0.2
damping = 20.0
tensile_strength = 1.5e6
shear_strength = 1.5e6
strength_disorder = 0.5
[lattice]
type = "triangular"
spacing = 0.05
[geometry]
shape = { type = "box", min = [0.0, 0.0], max = [1.2, 0.606217782649107] }
periodic = ["x", "y"]
shear_rate = 0.2
[time]
dt = "auto"
steps = 1
[output]
snapshots = false
)" + extra;
}

TEST(Distributed, ShearedPeriodicPlate2DIsBitIdenticalToOneRank) {
  expect_periodic_identical_to_one_rank<2>(sheared_periodic_plate(), 1500);
}

// The particle-averaged criterion across the faces: a particle's stress sums its bonds to images, and a bond
// to an image breaks when its end i or the image's origin gives it up.
TEST(Distributed, ShearedPeriodicPlateWithTheParticleCriterionIsBitIdenticalToOneRank) {
  expect_periodic_identical_to_one_rank<2>(sheared_periodic_plate("[fracture]\ncriterion = \"particle\"\n"), 1500);
}

// A random packing in a periodic cell (one jammed tile, bonds across the faces to image slots), sheared until
// its bonds break: the same states and broken bonds as one rank, bit for bit.
TEST(Distributed, ShearedPeriodicPackingIsBitIdenticalToOneRank) {
  expect_periodic_identical_to_one_rank<2>(R"(
dimension = 2
[materials.ice]
density = 910.0
young = 1.0e9
poisson = 0.2
damping = 20.0
tensile_strength = 1.5e6
shear_strength = 1.5e6
strength_disorder = 0.5
[packing]
mode = "dense"
radius = { distribution = "uniform", min = 0.004, max = 0.006 }
seed = 3
[geometry]
shape = { type = "box", min = [0.0, 0.0], max = [0.1, 0.1] }
periodic = ["x", "y"]
shear_rate = 1.0
[bonding]
law = "shear_beam"
cutoff = 1.02
[time]
dt = "auto"
steps = 1
[output]
snapshots = false
)",
                                           1500);
}

// `--repartition-every` with a periodic body on the distributed path (several ranks, or `--distributed` on one)
// is refused before set-up (the images do not migrate): one InputError naming the option, and no output
// directory made. On one rank without `--distributed` there is nothing to repartition and the run goes on.
TEST(Distributed, RepartitionEveryWithAPeriodicBodyIsRefusedBeforeSetUp) {
  const Communicator& comm = *g_comm;
  const Scene scene = read_scene_text(sheared_periodic_plate(), "periodic_cell");
  std::string dir =
      (std::filesystem::temp_directory_path() / ("numfrac_mpi_periodic_rep_" + std::to_string(getpid()))).string();
  comm.broadcast(dir, 0);
  RunOptions options;
  options.out_dir = dir;
  options.steps = 5;
  options.progress = false;
  options.repartition_every = 2;
  for (const bool distributed : {true, false}) {
    if (!distributed && comm.size() > 1) continue;
    options.distributed = distributed;
    std::string refusal;
    int status = -1;
    try {
      status = run_scene(scene, options, comm);
    } catch (const InputError& e) {
      refusal = e.what();
    }
    if (!distributed) {
      EXPECT_EQ(status, 0) << refusal;
    } else {
      EXPECT_NE(refusal.find("--repartition-every: a periodic body keeps the partition"), std::string::npos) << refusal;
      EXPECT_FALSE(std::filesystem::exists(dir)) << "the refused run wrote " << dir;
    }
    comm.barrier();
  }
  if (comm.is_root()) std::filesystem::remove_all(dir);
}

TEST(Distributed, ShearedPeriodicBlock3DIsBitIdenticalToOneRank) {
  // 6 x 3 x 3 cubic cells, periodic along x, y and z (the lanes kernel across the faces).
  expect_periodic_identical_to_one_rank<3>(R"(
dimension = 3
[materials.rock]
density = 2500.0
young = 3.0e9
poisson = 0.2
damping = 20.0
tensile_strength = 3.0e6
shear_strength = 3.0e6
strength_disorder = 0.5
[lattice]
type = "fcc"
spacing = 0.01
[geometry]
shape = { type = "box", min = [0.0, 0.0, 0.0], max = [0.0848528137423857, 0.0424264068711929, 0.0424264068711929] }
periodic = ["x", "y", "z"]
shear_rate = 2.0
[time]
dt = "auto"
steps = 1
[output]
snapshots = false
)",
                                           600);
}

// Melting and freezing (docs/models/melting-freezing.md): a block sheared by a force-controlled top creeps as
// its bonds melt and freeze again, also those between particles of different ranks (each rank that holds the
// bond draws the same number from the ends' ids and the step, and resets it the same way). The same states
// and melts as one rank, bit for bit, also through repartitions (the new rest states travel with the bonds).
template <int D>
void expect_creep_identical_to_one_rank(const std::string& text, int steps, int repartition_every) {
  const Scene scene = read_scene_text(text, "creeping_block");
  std::int64_t moved = 0;
  const Outcome many = run_distributed<D>(scene, *g_comm, steps, repartition_every, &moved);
  ASSERT_TRUE(many.distributed);
  if (repartition_every > 0 && g_comm->size() > 1) {
    EXPECT_GT(moved, 0) << "the repartitions moved no particle";
  }
  if (!g_comm->is_root()) return;
  const Outcome one = run_one_rank<D>(scene, steps);
  std::printf("%dD creeping block on %d ranks x %d threads: %lld bonds melted; ledger %.3e (one rank %.3e)\n", D,
              g_comm->size(), omp_get_max_threads(), static_cast<long long>(one.melted),
              many.ledger.relative_imbalance(), one.ledger.relative_imbalance());
  ASSERT_GT(one.melted, 200);
  EXPECT_EQ(many.melted, one.melted);
  expect_same_states_and_breaks(many, one);
  const double scale = std::fabs(one.ledger.melted_energy) + std::fabs(one.ledger.external_work);
  EXPECT_NEAR(many.ledger.melted_energy, one.ledger.melted_energy, 1e-12 * scale);
  EXPECT_LT(many.ledger.relative_imbalance(), 1e-6);
}

const std::string creeping_block_3d = R"(
dimension = 3
[materials.ice]
density = 1000.0
young = 1.0e9
poisson = 0.2
damping = 2.0e4
[materials.ice.rheology]
A = 2.4e-24
A_scale = 1.0e6
seed = 7
[lattice]
type = "fcc"
spacing = 0.01
[geometry]
shape = { type = "box", min = [0.0, 0.0, 0.0], max = [0.06, 0.04, 0.04] }
[groups.base]
region = { type = "box", min = [-1.0, -1.0, -1.0], max = [1.0, 1.0, 0.002] }
fixed = true
[groups.top]
region = { type = "box", min = [-1.0, -1.0, 0.035], max = [1.0, 1.0, 1.0] }
x = { force = 2400.0 }
[time]
dt = "auto"
steps = 1
[output]
snapshots = false
)";

TEST(Distributed, CreepingBlock3DWithMeltingIsBitIdenticalToOneRank) {
  expect_creep_identical_to_one_rank<3>(creeping_block_3d, 600, 0);
}

TEST(Distributed, RepartitionedCreepingBlock3DWithMeltingStaysBitIdentical) {
  expect_creep_identical_to_one_rank<3>(creeping_block_3d, 600, 150);
}

TEST(Distributed, CreepingPlate2DWithMeltingIsBitIdenticalToOneRank) {
  expect_creep_identical_to_one_rank<2>(R"(
dimension = 2
[materials.ice]
density = 1000.0
young = 1.0e9
poisson = 0.3
damping = 2.0e4
[materials.ice.rheology]
A = 2.4e-24
A_scale = 1.0e6
seed = 7
[lattice]
type = "triangular"
spacing = 0.01
[geometry]
shape = { type = "box", min = [0.0, 0.0], max = [0.2, 0.06] }
[groups.base]
region = { type = "box", min = [-1.0, -1.0], max = [1.0, 0.002] }
fixed = true
[groups.top]
region = { type = "box", min = [-1.0, 0.048], max = [1.0, 1.0] }
x = { force = 1000.0 }
[time]
dt = "auto"
steps = 1
[output]
snapshots = false
)",
                                        1000, 0);
}

// Plasticity with melting (docs/models/plasticity.md): the creeping block above whose bonds also yield and
// re-form at their yield ellipse, also those between particles of different ranks (each rank that holds the
// bond evaluates the same loads and re-forms it the same way). The same states, melts and yields as one rank,
// bit for bit, also through repartitions.
void expect_plastic_creep_identical_to_one_rank(int repartition_every) {
  std::string text = creeping_block_3d;
  text.replace(text.find("[lattice]"), 0, "[materials.ice.plasticity]\nyield_tensile = 1.5e6\nyield_shear = 1.5e6\n");
  const Scene scene = read_scene_text(text, "plastic_block");
  const Outcome many = run_distributed<3>(scene, *g_comm, 600, repartition_every);
  ASSERT_TRUE(many.distributed);
  if (!g_comm->is_root()) return;
  const Outcome one = run_one_rank<3>(scene, 600);
  std::printf("3D plastic creeping block on %d ranks x %d threads: %lld melted, %lld yielded; ledger %.3e\n",
              g_comm->size(), omp_get_max_threads(), static_cast<long long>(one.melted),
              static_cast<long long>(one.yielded), many.ledger.relative_imbalance());
  ASSERT_GT(one.yielded, 50);
  EXPECT_EQ(many.melted, one.melted);
  EXPECT_EQ(many.yielded, one.yielded);
  expect_same_states_and_breaks(many, one);
  const double scale = std::fabs(one.ledger.plastic_work) + std::fabs(one.ledger.external_work);
  EXPECT_NEAR(many.ledger.plastic_work, one.ledger.plastic_work, 1e-12 * scale);
  EXPECT_LT(many.ledger.relative_imbalance(), 1e-6);
}

TEST(Distributed, PlasticCreepingBlock3DIsBitIdenticalToOneRank) { expect_plastic_creep_identical_to_one_rank(0); }

TEST(Distributed, RepartitionedPlasticCreepingBlock3DStaysBitIdentical) {
  expect_plastic_creep_identical_to_one_rank(150);
}

// Melting with the temperatures of a particle file (rheology.temperature = "particles"): each bond's
// temperature, the mean of its ends' file values, travels with the bond between ranks. A 2D plate imported from
// a file (its lattice's particles and bonds, a temperature per particle from -25 deg C at the base to -1 deg C
// at the top), sheared as the creeping plate above: the same states and melts as one rank, bit for bit, also
// through repartitions.
void expect_file_temperature_creep_identical_to_one_rank(int repartition_every) {
  using testing::auto_steps, testing::box_geometry, testing::ice, testing::lattice_table, testing::no_snapshots;
  const Body<2> lattice =
      build_body<2>(read_scene_text("dimension = 2\n" + ice() + lattice_table("triangular", "0.01") +
                                        box_geometry("0.0, 0.0", "0.2, 0.06") + auto_steps(1) + no_snapshots(),
                                    "plate"));
  ParticleSet set;
  set.dimension = 2;
  const Particles<2>& p = lattice.particles;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    set.position.push_back(Vec3{{p.position[a][0], p.position[a][1], 0.0}});
    set.radius.push_back(p.radius[a]);
    set.temperature.push_back(-25.0 + 24.0 * p.position[a][1] / 0.06 + 0.1 * static_cast<double>(a % 7));
  }
  for (std::size_t k = 0; k < lattice.bonds.size(); ++k) set.bonds.push_back({lattice.bonds.i[k], lattice.bonds.j[k]});
  // Each rank writes and reads its own copy (the same bytes).
  const std::string file =
      (std::filesystem::temp_directory_path() / ("numfrac_mpi_temperature_" + std::to_string(getpid()) + ".h5"))
          .string();
  write_particle_file(file, set, {"ice"});
  const std::string text = "dimension = 2\n" +
                           ice("1.0e9", "0.3",
                               "damping = 2.0e4\n[materials.ice.rheology]\ntemperature = \"particles\"\n"
                               "A_scale = 1.2e7\nlattice_factor = 0.55\nseed = 7\n") +
                           "[packing]\nfile = \"" + file +
                           "\"\n[groups.base]\nregion = { type = \"box\", min = [-1.0, -1.0], max = [1.0, 0.002] }\n"
                           "fixed = true\n[groups.top]\nregion = { type = \"box\", min = [-1.0, 0.048], max = [1.0, "
                           "1.0] }\nx = { force = 1000.0 }\n" +
                           auto_steps(1) + no_snapshots();
  const Scene scene = read_scene_text(text, "file_temperature_plate");
  std::int64_t moved = 0;
  const Outcome many = run_distributed<2>(scene, *g_comm, 1000, repartition_every, &moved);
  std::filesystem::remove(file);
  ASSERT_TRUE(many.distributed);
  if (repartition_every > 0 && g_comm->size() > 1) {
    EXPECT_GT(moved, 0) << "the repartitions moved no particle";
  }
  if (!g_comm->is_root()) return;
  const Outcome one = run_one_rank<2>(scene, 1000);
  std::printf("2D plate with file temperatures on %d ranks x %d threads: %lld bonds melted; ledger %.3e\n",
              g_comm->size(), omp_get_max_threads(), static_cast<long long>(one.melted),
              many.ledger.relative_imbalance());
  ASSERT_GT(one.melted, 100);
  EXPECT_EQ(many.melted, one.melted);
  expect_same_states_and_breaks(many, one);
  EXPECT_LT(many.ledger.relative_imbalance(), 1e-6);
}

TEST(Distributed, CreepingPlate2DWithFileTemperaturesIsBitIdenticalToOneRank) {
  expect_file_temperature_creep_identical_to_one_rank(0);
}

TEST(Distributed, RepartitionedCreepingPlate2DWithFileTemperaturesStaysBitIdentical) {
  expect_file_temperature_creep_identical_to_one_rank(250);
}

// Contacts across the periodic faces: a strip periodic along x on a fixed base, cracked by a disc indenter
// pressed over the joined faces (it meets each particle's nearest image), so that the pairs of bonds broken
// across the faces touch; and the sheared plate above with contacts, its cracks closing across the faces
// while the images across y move along x. The same states and broken bonds as one rank, bit for bit.
template <int D>
void expect_periodic_contacts_identical_to_one_rank(const std::string& text, int steps) {
  const Scene scene = read_scene_text(text, "periodic_contacts");
  const Outcome many = run_distributed<D>(scene, *g_comm, steps);
  ASSERT_TRUE(many.distributed);
  if (!g_comm->is_root()) return;
  const Outcome one = run_one_rank<D>(scene, steps);
  std::printf(
      "%dD periodic contacts on %d ranks x %d threads: %zu broken bonds, %zu touching at the end, at most "
      "%zu across the faces\n",
      D, g_comm->size(), omp_get_max_threads(), one.broken.size() / 2, one.touching, one.most_touching_across_faces);
  ASSERT_GT(one.broken.size() / 2, 10u);
  ASSERT_GT(one.most_touching_across_faces, 0u);
  expect_same_states_and_breaks(many, one);
}

TEST(Distributed, PeriodicStripCrackedByAnIndenterOverTheFacesIsBitIdenticalToOneRank) {
  expect_periodic_contacts_identical_to_one_rank<2>(R"(
dimension = 2
[materials.rock]
density = 2500.0
young = 1.0e9
poisson = 0.2
damping = 20.0
tensile_strength = 1.0e6
shear_strength = 1.0e6
strength_disorder = 0.5
[lattice]
type = "triangular"
spacing = 0.01
[geometry]
shape = { type = "box", min = [0.0, 0.0], max = [0.3, 0.08] }
periodic = ["x"]
[contacts]
friction = 0.3
[indenters.press]
shape = "disc"
center = [0.0, 0.1335]
radius = 0.05
x = "fixed"
y = { velocity = -2.0 }
rz = "fixed"
[groups.base]
region = { type = "box", min = [-1.0, -1.0], max = [1.0, 0.001] }
fixed = true
[time]
dt = "auto"
steps = 1
[output]
snapshots = false
)",
                                                    1500);
}

TEST(Distributed, ShearedPeriodicPlateWithContactsIsBitIdenticalToOneRank) {
  expect_periodic_contacts_identical_to_one_rank<2>(sheared_periodic_plate("[contacts]\nfriction = 0.3\n"), 2500);
}

// Every ghost holds exactly its owner's state, and the particles and bonds add up to the whole body's.
TEST(Distributed, GhostsHoldTheirOwnersStateAndCountsAreConserved) {
  const Scene scene = read_scene_text(driven_body(3), "driven_body");
  DistributedSetup<3> setup = set_up_simulation<3>(scene, *g_comm, distributed_path());
  Simulation<3>& sim = *setup.sim;
  ASSERT_NE(sim.domain(), nullptr);
  sim.set_dt(scene.time.safety * setup.bound.lanczos);
  for (int n = 0; n < 200; ++n) sim.step(false);
  std::vector<double> whole = gather_state(sim, *g_comm);
  g_comm->broadcast(whole);
  const Particles<3>& p = sim.particles();
  // Ghost update of the last step: finished by the next force evaluation; force it now.
  sim.compute_bond_forces(false);
  std::size_t stale = 0;
  for (std::size_t a = p.n_owned; a < p.size(); ++a) {
    const double* row = &whole[static_cast<std::size_t>(p.global_id[a]) * 13];
    const double mine[13] = {p.position[a][0],        p.position[a][1],         p.position[a][2],
                             p.velocity[a][0],        p.velocity[a][1],         p.velocity[a][2],
                             p.orientation[a].w,      p.orientation[a].x,       p.orientation[a].y,
                             p.orientation[a].z,      p.angular_velocity[a][0], p.angular_velocity[a][1],
                             p.angular_velocity[a][2]};
    stale += std::memcmp(row, mine, sizeof mine) != 0;
  }
  const std::int64_t stale_total = g_comm->sum(static_cast<std::int64_t>(stale));
  const std::int64_t ghosts_total = g_comm->sum(static_cast<std::int64_t>(p.n_ghost));
  EXPECT_EQ(stale_total, 0) << "ghosts differing from their owner, of " << ghosts_total;
  EXPECT_EQ(g_comm->sum(static_cast<std::int64_t>(p.n_owned)), static_cast<std::int64_t>(sim.total_particles()));
  std::int64_t bonds_here = 0;
  for (std::size_t k = 0; k < sim.bonds().size(); ++k)
    bonds_here += static_cast<std::size_t>(sim.bonds().i[k]) < p.n_owned;
  EXPECT_EQ(g_comm->sum(bonds_here), static_cast<std::int64_t>(sim.total_bonds()));
  if (g_comm->size() > 1) {
    EXPECT_GT(ghosts_total, 0);
  }
}

// `numfrac run` on comm's ranks (the distributed path, one rank included) writes (collectively, parallel HDF5)
// the same snapshots.h5 content as the one-rank path: rows in global-id order, bonds in the body's bond order.
void expect_snapshot_file_as_one_rank(const Communicator& comm) {
  std::string text = driven_body(2);
  text.replace(text.find("snapshots = false"), 17, "snapshots = true\nsnapshot_every = 100");
  const Scene scene = read_scene_text(text, "driven_body");
  // One directory per run (ctest runs the rank/thread cases side by side): named by rank 0's process id.
  std::string dir =
      (std::filesystem::temp_directory_path() / ("numfrac_mpi_snap_" + std::to_string(getpid()))).string();
  comm.broadcast(dir, 0);
  RunOptions options;
  options.out_dir = dir;
  options.steps = 300;
  options.progress = false;
  options.distributed = true;
  ASSERT_EQ(run_scene(scene, options, comm), 0);
  if (!comm.is_root()) return;
  // The one-rank reference state after 300 steps.
  Simulation<2> sim(scene, build_body<2>(scene));
  sim.set_dt(scene.time.safety * sim.step_bound(true).lanczos);
  for (int n = 0; n < 300; ++n) sim.step(false);
  const SnapshotData one = make_snapshot(sim.particles(), sim.bonds(), sim.step_index(), sim.time());
  const std::string h5 = dir + "/snapshots.h5";
  ASSERT_EQ(snapshot_count(h5), 4u);  // steps 0, 100, 200 and the final state at 300
  const SnapshotData many = read_snapshot(h5, 3);
  EXPECT_EQ(many.step, one.step);
  EXPECT_EQ(many.global_id(), one.global_id());
  EXPECT_EQ(many.position(), one.position());
  EXPECT_EQ(many.real("velocity"), one.real("velocity"));
  EXPECT_EQ(many.real("displacement"), one.real("displacement"));
  EXPECT_EQ(many.real("orientation"), one.real("orientation"));
  EXPECT_EQ(many.int32("broken_bonds"), one.int32("broken_bonds"));
  EXPECT_EQ(many.real("mass"), one.real("mass"));
  EXPECT_EQ(many.bonds, one.bonds);
  std::filesystem::remove_all(dir);
}

TEST(Distributed, SnapshotFileIsTheSameOnAnyRankCount) { expect_snapshot_file_as_one_rank(*g_comm); }

// Probes (probes.csv) and snapshots limited to a region and to some fields give the same bits on comm's ranks as
// on one: every probe sum is a reproducible sum, and the region's rows are numbered across the ranks' blocks.
TEST(Distributed, ProbesAndRegionSnapshotsAreTheSameOnAnyRankCount) {
  const Communicator& comm = *g_comm;
  std::string text = driven_body(2);
  text.replace(text.find("snapshots = false"), 17,
               "snapshots = true\nsnapshot_every = 100\nsnapshot_fields = [\"position\", \"velocity\", \"bonds\"]\n"
               "snapshot_region = { type = \"box\", min = [0.3, 0.1], max = [0.9, 0.45] }");
  text +=
      "[probes.middle]\nregion = { type = \"box\", min = [0.2, 0.0], max = [1.0, 0.6] }\nevery = 25\n"
      "plane_point = [0.61, 0.0]\nplane_normal = [1.0, 0.0]\n"
      "[probes.corner]\nregion = { type = \"disc\", center = [1.2, 0.6], radius = 0.2 }\nevery = 40\n";
  const Scene scene = read_scene_text(text, "driven_body");
  std::string dir =
      (std::filesystem::temp_directory_path() / ("numfrac_mpi_probes_" + std::to_string(getpid()))).string();
  comm.broadcast(dir, 0);
  RunOptions options;
  options.out_dir = dir;
  options.steps = 300;
  options.progress = false;
  options.distributed = true;
  ASSERT_EQ(run_scene(scene, options, comm), 0);
  if (!comm.is_root()) return;
  Simulation<2> sim(scene, build_body<2>(scene));
  sim.set_dt(scene.time.safety * sim.step_bound(true).lanczos);
  std::vector<std::vector<double>> rows;
  for (int n = 0; n < 300; ++n) {
    sim.step(false);
    for (auto& row : sim.probes().take_rows()) rows.push_back(std::move(row));
  }
  ASSERT_EQ(rows.size(), 18u);  // steps 0, 25, ..., 275 (12) and 0, 40, ..., 280 (8), 0 and 200 shared
  std::FILE* csv = std::fopen((dir + "/probes.csv").c_str(), "r");
  ASSERT_NE(csv, nullptr);
  char header[4096];
  ASSERT_NE(std::fgets(header, sizeof header, csv), nullptr);
  std::size_t r = 0;
  for (; r < rows.size(); ++r)
    for (std::size_t c = 0; c < rows[r].size(); ++c) {
      double value = 0.0;
      ASSERT_EQ(std::fscanf(csv, c ? ",%lf" : "%lf", &value), 1) << "row " << r << " column " << c;
      if (std::isnan(rows[r][c])) EXPECT_TRUE(std::isnan(value)) << "row " << r << " column " << c;
      else EXPECT_EQ(value, rows[r][c]) << "row " << r << " column " << c;
    }
  std::fclose(csv);
  // The last snapshot (the final state at step 300), limited to the region and the fields.
  const SnapshotData one = make_snapshot(sim.particles(), sim.bonds(), sim.step_index(), sim.time(),
                                         snapshot_selection(scene, sim.particles()));
  const SnapshotData many = read_snapshot(dir + "/snapshots.h5", 3);
  EXPECT_GT(one.global_id().size(), 20u);
  EXPECT_LT(one.global_id().size(), sim.particles().n_owned / 2);
  EXPECT_EQ(many.omitted, (std::vector<std::string>{"displacement", "orientation", "broken_bonds", "mass"}));
  EXPECT_EQ(many.global_id(), one.global_id());
  EXPECT_EQ(many.position(), one.position());
  EXPECT_EQ(many.real("velocity"), one.real("velocity"));
  EXPECT_TRUE(many.real("mass").empty());
  EXPECT_EQ(many.bonds, one.bonds);
  EXPECT_FALSE(one.bonds.empty());
  std::filesystem::remove_all(dir);
}

// The batch of reproducible sums (the controlled groups' and probes' per-step sums) over comm's ranks gives each
// quantity the bits of the one-rank sum of all its terms, whichever rank holds which term, also where a rank
// holds none of a quantity's terms.
TEST(Distributed, BatchOfReproducibleSumsIsTheSameOnAnyRankCount) {
  const Communicator& comm = *g_comm;
  std::uint64_t seed = 4242;
  auto uniform = [&seed] {
    seed = seed * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(seed >> 11) * 0x1p-53;
  };
  std::vector<std::vector<double>> all;
  for (const int magnitude : {-500, -20, 0, 3, 300}) {
    std::vector<double> q(1 + static_cast<std::size_t>(40.0 * uniform()));
    for (double& t : q) t = std::ldexp(2.0 * uniform() - 1.0, magnitude - static_cast<int>(50.0 * uniform()));
    all.push_back(q);
  }
  all.push_back({});
  all.push_back({2.5});  // one term: on one rank only
  std::vector<std::vector<double>> mine(all.size());
  for (std::size_t k = 0; k < all.size(); ++k)
    for (std::size_t t = 0; t < all[k].size(); ++t)
      if (static_cast<int>((t * 7 + k) % static_cast<std::size_t>(comm.size())) == comm.rank())
        mine[k].push_back(all[k][t]);
  std::vector<double> sums;
  reproducible_sums(mine, &comm, sums);
  ASSERT_EQ(sums.size(), all.size());
  for (std::size_t k = 0; k < all.size(); ++k) {
    const double one = reproducible_sum_local(all[k]);
    EXPECT_EQ(std::memcmp(&sums[k], &one, sizeof(double)), 0)
        << "quantity " << k << ": " << sums[k] << " against " << one;
  }
  EXPECT_EQ(sums[6], 2.5);
}

// More groups than bits in a word (100 force slabs and one over the whole strip; tests/support/scene_text.hpp):
// each rank builds its part of the lattice and finds its own sets of groups, merged into one table; the run has
// the one-rank bits, and after the first step each slab's m v / dt sums to its force and its share of the
// whole-strip force. A repartition later moves particles with their set's index.
TEST(Distributed, AHundredForceGroupsApplyTheirForcesOnAnyRankCount) {
  const Communicator& comm = *g_comm;
  constexpr int slabs = 100;
  const Scene scene = read_scene_text(testing::force_slabs_scene(slabs), "slabs.toml");
  const Outcome first = run_distributed<2>(scene, comm, 1);
  ASSERT_TRUE(first.distributed);
  std::int64_t moved = 0;
  const Outcome later = run_distributed<2>(scene, comm, 40, 15, &moved);
  if (comm.size() > 1) {
    EXPECT_GT(moved, 0) << "the repartitions moved no particle";
  }
  if (!comm.is_root()) return;
  Simulation<2> sim(scene, build_body<2>(scene));
  sim.set_dt(scene.time.safety * sim.step_bound(true).lanczos);
  const double dt = sim.dt();
  const Particles<2>& p = sim.particles();
  constexpr std::size_t width = 6;  // gather_state: position, velocity, orientation, angular velocity
  ASSERT_EQ(first.state.size(), width * p.n_owned);
  std::vector<double> slab(2 * slabs, 0.0);
  std::vector<int> members(slabs, 0);
  for (std::size_t a = 0; a < p.n_owned; ++a) {  // global-id order on both sides
    const double x = p.initial_position[a][0];
    const long g = std::lround(x / 0.01);
    if (g >= slabs || std::fabs(x - 0.01 * static_cast<double>(g)) > 0.0021) continue;
    ++members[static_cast<std::size_t>(g)];
    for (int c = 0; c < 2; ++c)
      slab[2 * static_cast<std::size_t>(g) + static_cast<std::size_t>(c)] +=
          p.mass[a] / dt * first.state[width * a + 2 + static_cast<std::size_t>(c)];
  }
  const double all[2] = {10.0, 20.0};
  for (int g = 0; g < slabs; ++g)
    for (int c = 0; c < 2; ++c) {
      const double expected =
          testing::slab_force(g, c) + members[static_cast<std::size_t>(g)] * all[c] / static_cast<double>(p.n_owned);
      EXPECT_NEAR(slab[2 * static_cast<std::size_t>(g) + static_cast<std::size_t>(c)], expected,
                  1e-12 * std::fabs(expected))
          << "slab " << g;
    }
  const Outcome one = run_one_rank<2>(scene, 40);
  ASSERT_EQ(later.state.size(), one.state.size());
  std::size_t differing = 0;
  for (std::size_t k = 0; k < one.state.size(); ++k)
    differing += std::memcmp(&later.state[k], &one.state[k], sizeof(double)) != 0;
  EXPECT_EQ(differing, 0u) << "state values that differ in any bit from the one-rank run";
}

// Checkpoint and restart across rank and thread counts (docs/checkpoint-restart.md): the thrown plate runs
// steps [0, 1150) on one rank and one thread, is checkpointed, continues on this job's ranks to step 1300, is
// checkpointed again and ends on one rank with two threads at step 1500: the same bits, breaks and events as the
// run never interrupted. At both checkpoints contacts touch and bonds keep breaking, so every spring, break and
// part state the checkpoint holds is in play.
template <int D>
Outcome run_segment(const Scene& scene, const Communicator& comm, std::int64_t to, const std::string& restart,
                    const std::string& directory, std::size_t* touching_at_end) {
  DistributedSetup<D> setup = set_up_simulation<D>(scene, comm, distributed_path());
  Simulation<D>& sim = *setup.sim;
  sim.set_dt(scene.time.safety * setup.bound.lanczos);
  if (!restart.empty()) restore_checkpoint(sim, comm, read_checkpoint_file(restart), restart);
  Outcome out;
  for (std::int64_t n = sim.step_index(); n < to; ++n) {
    sim.step(n % 25 == 0 || n + 1 == to);
    for (const BreakEvent& e : gather_events(sim.take_events(), comm)) out.events.push_back(e);
  }
  if (touching_at_end) *touching_at_end = sim.contacts_touching();
  CheckpointRun run;
  run.scene_text = "(test)";
  run.planned_steps = to;
  write_checkpoint(sim, comm, directory, run, 2);
  out.state = gather_state(sim, comm);
  out.broken = gather_broken_bonds(sim, comm);
  out.ledger = sim.ledger();
  out.melted = sim.bonds_melted();
  return out;
}

Communicator own_rank() {
  MPI_Comm split = MPI_COMM_NULL;
  MPI_Comm_split(MPI_Comm_f2c(g_comm->fortran_handle()), g_comm->rank(), 0, &split);
  Communicator alone(MpiCommHandle{MPI_Comm_c2f(split)});
  MPI_Comm_free(&split);
  return alone;
}

TEST(Checkpoint, RestartsOnOneRankThenManyThenTwoThreadsContinueBitForBit) {
  const Scene scene = read_scene_text(thrown_plate(), "thrown_plate");
  const Outcome whole = run_distributed<2>(scene, *g_comm, 1500);
  const std::string directory = ::testing::TempDir() + "numfrac_checkpoint_ranks_" + std::to_string(::getppid());
  const Communicator alone = own_rank();
  Outcome first;
  std::size_t touching_first = 0, touching_second = 0;
  if (g_comm->is_root()) {
    std::filesystem::remove_all(directory);
    first = run_segment<2>(scene, alone, 1150, "", directory, &touching_first);
  }
  g_comm->barrier();
  const Outcome second =
      run_segment<2>(scene, *g_comm, 1300, checkpoint_path(directory, 1150), directory, &touching_second);
  if (!g_comm->is_root()) return;
  const int threads = omp_get_max_threads();
  omp_set_num_threads(2);
  Outcome last = run_segment<2>(scene, alone, 1500, checkpoint_path(directory, 1300), directory, nullptr);
  omp_set_num_threads(threads);
  std::filesystem::remove_all(directory);
  EXPECT_GT(touching_first, 0u);
  EXPECT_GT(touching_second, 0u);
  auto breaks_after = [](const Outcome& o) { return !o.events.empty(); };
  EXPECT_TRUE(breaks_after(second)) << "no bond broke between the two checkpoints";
  EXPECT_TRUE(breaks_after(last)) << "no bond broke after the second checkpoint";
  Outcome chained = last;
  chained.events = first.events;
  chained.events.insert(chained.events.end(), second.events.begin(), second.events.end());
  chained.events.insert(chained.events.end(), last.events.begin(), last.events.end());
  expect_same_states_and_breaks(chained, whole);
}

// The same with melting and freezing on (docs/models/melting-freezing.md): the creeping block runs steps [0, 250)
// on one rank, is checkpointed, continues on this job's ranks to step 420, is checkpointed again and ends on one
// rank with two threads at step 600. Bonds melt in every segment, so the melted bonds' new rest states, the
// bonds melting at a checkpoint's step (booked when it is written) and the melt counters cross both restarts;
// the random draws depend on the seed, the ends' ids and the step only. The same bits and melts as the run
// never interrupted.
TEST(Checkpoint, MeltingBlockRestartsOnOneRankThenManyThenTwoThreadsContinueBitForBit) {
  const Scene scene = read_scene_text(creeping_block_3d, "creeping_block");
  const Outcome whole = run_distributed<3>(scene, *g_comm, 600);
  const std::string directory = ::testing::TempDir() + "numfrac_checkpoint_melting_" + std::to_string(::getppid());
  const Communicator alone = own_rank();
  Outcome first;
  if (g_comm->is_root()) {
    std::filesystem::remove_all(directory);
    first = run_segment<3>(scene, alone, 250, "", directory, nullptr);
  }
  g_comm->barrier();
  const Outcome second = run_segment<3>(scene, *g_comm, 420, checkpoint_path(directory, 250), directory, nullptr);
  if (!g_comm->is_root()) return;
  const int threads = omp_get_max_threads();
  omp_set_num_threads(2);
  const Outcome last = run_segment<3>(scene, alone, 600, checkpoint_path(directory, 420), directory, nullptr);
  omp_set_num_threads(threads);
  std::filesystem::remove_all(directory);
  std::printf(
      "melting restart 1 -> %d ranks -> 1 rank x 2 threads: %lld, %lld, %lld bonds melted by steps 250, 420, "
      "600 (uninterrupted %lld)\n",
      g_comm->size(), static_cast<long long>(first.melted), static_cast<long long>(second.melted),
      static_cast<long long>(last.melted), static_cast<long long>(whole.melted));
  EXPECT_GT(first.melted, 0);
  EXPECT_GT(second.melted, first.melted) << "no bond melted between the two checkpoints";
  EXPECT_GT(last.melted, second.melted) << "no bond melted after the second checkpoint";
  EXPECT_EQ(last.melted, whole.melted);
  const double scale = std::fabs(whole.ledger.melted_energy) + std::fabs(whole.ledger.external_work);
  EXPECT_NEAR(last.ledger.melted_energy, whole.ledger.melted_energy, 1e-12 * scale);
  EXPECT_LT(last.ledger.relative_imbalance(), 1e-6);
  Outcome chained = last;  // melting breaks no bond: the events (none) of all three segments
  chained.events = first.events;
  chained.events.insert(chained.events.end(), second.events.begin(), second.events.end());
  chained.events.insert(chained.events.end(), last.events.begin(), last.events.end());
  expect_same_states_and_breaks(chained, whole);
}

// Each rank reads only its part's rows of a checkpoint (read_checkpoint_for, what `numfrac run --restart` does):
// on several ranks fewer particle and bond rows than the whole body's, and the run restored from them continues
// with the same bits and breaks as one restored from the whole file.
TEST(Checkpoint, EachRankReadsOnlyItsRowsAndContinuesAsFromTheWholeFile) {
  const Scene scene = read_scene_text(thrown_plate(), "thrown_plate");
  const std::string directory = ::testing::TempDir() + "numfrac_checkpoint_rows_" + std::to_string(::getppid());
  const Communicator alone = own_rank();
  if (g_comm->is_root()) {
    std::filesystem::remove_all(directory);
    run_segment<2>(scene, alone, 1150, "", directory, nullptr);
  }
  g_comm->barrier();
  const std::string file = checkpoint_path(directory, 1150);
  auto continued = [&](bool rows_only) {
    DistributedSetup<2> setup = set_up_simulation<2>(scene, *g_comm, distributed_path());
    Simulation<2>& sim = *setup.sim;
    sim.set_dt(scene.time.safety * setup.bound.lanczos);
    const CheckpointContents contents =
        rows_only ? read_checkpoint_for(sim, *g_comm, file) : read_checkpoint_file(file);
    const std::size_t particle_rows = contents.table("particles")->rows(), bond_rows = contents.table("bonds")->rows();
    if (rows_only && g_comm->size() > 1) {
      EXPECT_LT(particle_rows, sim.total_particles());
      EXPECT_LT(bond_rows, sim.total_bonds());
    } else {
      EXPECT_EQ(particle_rows, sim.total_particles());
      EXPECT_EQ(bond_rows, sim.total_bonds());
    }
    restore_checkpoint(sim, *g_comm, contents, file);
    Outcome out;
    for (std::int64_t n = sim.step_index(); n < 1300; ++n) {
      sim.step(n % 25 == 0 || n + 1 == 1300);
      for (const BreakEvent& e : gather_events(sim.take_events(), *g_comm)) out.events.push_back(e);
    }
    out.state = gather_state(sim, *g_comm);
    out.broken = gather_broken_bonds(sim, *g_comm);
    return out;
  };
  const Outcome from_rows = continued(true), from_whole = continued(false);
  g_comm->barrier();
  if (!g_comm->is_root()) return;
  std::filesystem::remove_all(directory);
  EXPECT_FALSE(from_whole.events.empty()) << "no bond broke after the checkpoint";
  expect_same_states_and_breaks(from_rows, from_whole);
}

// numfrac in a part of the job, as one run of an ensemble: the job split in two halves by the caller's own
// MPI_Comm_split; each half runs the same scene on its own ranks, at the same time as the other, and must give
// the one-rank bits. A message or collective of one run on the whole job's communicator would hang or mix the
// runs. (On one rank there is no other half: the Distributed cases cover it.)
Communicator half_of_the_job() {
  const int colour = g_comm->rank() * 2 / g_comm->size();
  MPI_Comm split = MPI_COMM_NULL;
  MPI_Comm_split(MPI_Comm_f2c(g_comm->fortran_handle()), colour, g_comm->rank(), &split);
  Communicator half(MpiCommHandle{MPI_Comm_c2f(split)});
  MPI_Comm_free(&split);  // the Communicator holds its own duplicate
  EXPECT_EQ(half.size(), g_comm->size() / 2);
  EXPECT_EQ(half.rank(), g_comm->rank() % half.size());
  return half;
}

TEST(SubCommunicator, HalvesOfTheJobRunTheRepartitionedBlock3DAsOneRank) {
  if (g_comm->size() < 2) GTEST_SKIP() << "needs two ranks or more";
  expect_identical_to_one_rank_on<3>(half_of_the_job(), driven_body(3), 600, 75);
}

TEST(SubCommunicator, HalvesOfTheJobWriteTheirOwnSnapshotFilesAsOneRank) {
  if (g_comm->size() < 2) GTEST_SKIP() << "needs two ranks or more";
  expect_snapshot_file_as_one_rank(half_of_the_job());
}

// Calving (src/run/parts/calving.hpp): the hand-built strip whose blocks are cut loose at known steps gives the
// one-rank catalogue bit for bit, and every particle the one-rank label, also when the body is repartitioned
// between two detections (the labels travel with their particles).
void expect_calving_strip_identical(std::int64_t repartition_after) {
  const Scene scene = read_scene_text(testing::calving_strip_scene(), "strip.toml");
  Simulation<2> one(scene, build_body<2>(scene));
  one.set_dt(1e-5);
  const std::int64_t debris_gid = testing::strip_debris_particle(one.particles());
  testing::run_calving_strip(one, debris_gid);
  DistributedSetup<2> setup = set_up_simulation<2>(scene, *g_comm, distributed_path());
  Simulation<2>& many = *setup.sim;
  many.set_dt(1e-5);
  testing::run_calving_strip(many, debris_gid, repartition_after);
  const auto icebergs = one.calving().take_iceberg_rows();
  ASSERT_EQ(icebergs.size(), 3u);
  EXPECT_EQ(many.calving().take_iceberg_rows(), icebergs);
  EXPECT_EQ(many.calving().take_calving_rows(), one.calving().take_calving_rows());
  std::vector<std::int64_t> label_of(one.particles().n_owned);
  for (std::size_t a = 0; a < one.particles().n_owned; ++a)
    label_of[static_cast<std::size_t>(one.particles().global_id[a])] = one.calving().labels()[a];
  std::int64_t wrong = 0;
  for (std::size_t a = 0; a < many.particles().n_owned; ++a)
    wrong += many.calving().labels()[a] != label_of[static_cast<std::size_t>(many.particles().global_id[a])];
  EXPECT_EQ(g_comm->sum(wrong), 0);
}

TEST(Distributed, CalvingStripCatalogueIsBitIdenticalToOneRank) { expect_calving_strip_identical(0); }
TEST(Distributed, RepartitionedCalvingStripKeepsItsLabels) { expect_calving_strip_identical(25); }

// The snapshots of a run with [calving] carry each particle's cluster label (calving_label: 0 the glacier, an
// iceberg's id, -1 debris), on any rank count: a strip with a gap across it, whose seaward block is an iceberg
// from the first detection on (id 1 + its smallest global id), written by `numfrac run`.
TEST(Distributed, SnapshotsCarryTheCalvingLabel) {
  const Communicator& comm = *g_comm;
  std::string text = testing::calving_strip_scene();
  text.replace(text.find("max = [1.2, 0.4] }\n"), 19,
               "max = [1.2, 0.4] }\nsubtract = [ { type = \"box\", min = [0.6, -1.0], max = [0.8, 1.0] } ]\n");
  text.replace(text.find("snapshots = false"), 17, "snapshots = true\nsnapshot_every = 5");
  const Scene scene = read_scene_text(text, "gapped_strip");
  std::string dir =
      (std::filesystem::temp_directory_path() / ("numfrac_mpi_calving_" + std::to_string(getpid()))).string();
  comm.broadcast(dir, 0);
  RunOptions options;
  options.out_dir = dir;
  options.steps = 10;
  options.progress = false;
  options.distributed = true;
  ASSERT_EQ(run_scene(scene, options, comm), 0);
  if (!comm.is_root()) return;
  const std::string h5 = dir + "/snapshots.h5";
  ASSERT_EQ(snapshot_count(h5), 3u);  // steps 0, 5, 10
  const SnapshotData first = read_snapshot(h5, 0), last = read_snapshot(h5, 2);
  const std::vector<std::int64_t>& gid = last.global_id();
  const std::vector<double>& x = last.real("displacement");
  const Body<2> body = build_body<2>(scene);
  std::int64_t smallest_seaward = -1;
  for (std::size_t a = 0; a < body.particles.n_owned; ++a)
    if (body.particles.initial_position[a][0] > 0.7 &&
        (smallest_seaward < 0 || body.particles.global_id[a] < smallest_seaward))
      smallest_seaward = body.particles.global_id[a];
  ASSERT_GE(smallest_seaward, 0);
  ASSERT_TRUE(first.holds("calving_label"));
  EXPECT_EQ(first.int64("calving_label"), std::vector<std::int64_t>(gid.size(), 0));  // before any detection
  ASSERT_EQ(last.int64("calving_label").size(), gid.size());
  ASSERT_EQ(x.size(), 3 * gid.size());
  std::int64_t icebergs = 0;
  for (std::size_t r = 0; r < gid.size(); ++r) {
    const double x0 = body.particles.initial_position[static_cast<std::size_t>(gid[r])][0];
    const std::int64_t expected = x0 > 0.7 ? smallest_seaward + 1 : kCalvingGlacier;
    EXPECT_EQ(last.int64("calving_label")[r], expected) << "particle " << gid[r];
    icebergs += expected != kCalvingGlacier;
  }
  EXPECT_GT(icebergs, 4);
  // The XDMF lists the column, so ParaView can colour by it.
  std::ifstream xdmf(dir + "/snapshots.xdmf");
  const std::string index((std::istreambuf_iterator<char>(xdmf)), std::istreambuf_iterator<char>());
  EXPECT_NE(index.find("Name=\"calving_label\""), std::string::npos);
  std::filesystem::remove_all(dir);
}

// calving_front.csv (3D, front_bin_width) from `numfrac run` on comm's ranks has the bytes of the one-rank run's:
// a block held at x < 0.15 m sagging under gravity, three across-flow bins of 0.2 m (y), the first cut back to
// x = 0.5 m, the third split off beyond x = 0.7 m by a slit and a gap (that piece is an iceberg, not the front).
std::string calving_front_block_scene() {
  return "dimension = 3\ngravity = [0.0, 0.0, -9.81]\n" + testing::rock() +
         testing::lattice_table("simple_cubic", "0.05") +
         testing::box_geometry("0.0, 0.025, 0.0", "1.0, 0.6, 0.2",
                               "subtract = [ { type = \"box\", min = [0.52, -1.0, -1.0], max = [2.0, 0.2, 1.0] },\n"
                               "  { type = \"box\", min = [0.72, 0.4, -1.0], max = [2.0, 0.45, 1.0] },\n"
                               "  { type = \"box\", min = [0.72, 0.45, -1.0], max = [0.78, 1.0, 1.0] } ]\n") +
         testing::fixed_group("anchor", "-1.0, -1.0, -1.0", "0.15, 1.0, 1.0") + testing::auto_steps(40) +
         testing::no_snapshots() +
         "[calving]\nevery = 10\nmin_particles = 4\nglacier_group = \"anchor\"\nfront_bin_width = 0.2\n";
}

// A communicator of this rank alone (the one-rank reference run beside the distributed one).
Communicator this_rank_alone() {
  MPI_Comm split = MPI_COMM_NULL;
  MPI_Comm_split(MPI_Comm_f2c(g_comm->fortran_handle()), g_comm->rank(), 0, &split);
  Communicator alone(MpiCommHandle{MPI_Comm_c2f(split)});
  MPI_Comm_free(&split);  // the Communicator holds its own duplicate
  return alone;
}

std::string file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

TEST(Distributed, CalvingFrontFileHasTheBytesOfOneRank) {
  const Communicator& comm = *g_comm;
  const Scene scene = read_scene_text(calving_front_block_scene(), "front_block");
  std::string dir =
      (std::filesystem::temp_directory_path() / ("numfrac_mpi_front_" + std::to_string(getpid()))).string();
  comm.broadcast(dir, 0);
  RunOptions options;
  options.out_dir = dir + "/many";
  options.steps = 40;
  options.progress = false;
  options.distributed = true;
  ASSERT_EQ(run_scene(scene, options, comm), 0);
  const Communicator alone = this_rank_alone();
  if (!comm.is_root()) return;
  options.out_dir = dir + "/one";
  options.distributed = false;
  ASSERT_EQ(run_scene(scene, options, alone), 0);
  const std::string one = file_bytes(dir + "/one/calving_front.csv");
  EXPECT_EQ(file_bytes(dir + "/many/calving_front.csv"), one);
  EXPECT_EQ(file_bytes(dir + "/many/icebergs.csv"), file_bytes(dir + "/one/icebergs.csv"));
  // A header and three bins at each of the detections at steps 10, 20 and 30; one iceberg, from step 10.
  EXPECT_EQ(std::count(one.begin(), one.end(), '\n'), 1 + 3 * 3) << one;
  const std::string bergs = file_bytes(dir + "/one/icebergs.csv");
  EXPECT_EQ(std::count(bergs.begin(), bergs.end(), '\n'), 2) << bergs;
  std::filesystem::remove_all(dir);
}

// The energy ledger on any rank count, bit for bit against one rank: a 3D block under gravity, held at its base
// (no fracture, contacts or force fields), 60 steps. Disabled: the ledger's terms are per-rank floating-point
// sums (the integrator's blocks of owned particles, the bond pass's energies, the LedgerBook's running sums
// over the steps) added over ranks by Simulation::measure_ledger with a plain MPI sum, so on 2 and 4 ranks
// they agree with one rank to round-off only (docs/parallel.md). Enable once every ledger term is an
// order-independent sum of per-particle or per-bond terms.
TEST(Distributed, DISABLED_LedgerOfAHeldBlockUnderGravityIsBitIdenticalToOneRank) {
  const Scene scene = read_scene_text(R"(
dimension = 3
gravity = [0.0, 0.0, -9.81]
[materials.ice]
density = 910.0
young = 1.0e9
poisson = 0.2
damping = 5.0
[lattice]
type = "fcc"
spacing = 0.01
[geometry]
shape = { type = "box", min = [0.0, 0.0, 0.0], max = [0.1, 0.06, 0.06] }
[groups.base]
region = { type = "box", min = [-1.0, -1.0, -1.0], max = [1.0, 1.0, 0.001] }
fixed = true
[time]
dt = "auto"
safety = 0.5
steps = 1
[output]
snapshots = false
)",
                                      "held_block");
  const Outcome many = run_distributed<3>(scene, *g_comm, 60);
  ASSERT_TRUE(many.distributed);
  if (!g_comm->is_root()) return;
  const Outcome one = run_one_rank<3>(scene, 60);
  expect_same_states_and_breaks(many, one);
  ASSERT_GT(one.ledger.kinetic(), 0.0);
  ASSERT_GT(one.ledger.elastic, 0.0);
  const auto same_bits = [](double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; };
  EXPECT_TRUE(same_bits(many.ledger.kinetic_translation, one.ledger.kinetic_translation))
      << many.ledger.kinetic_translation << " vs " << one.ledger.kinetic_translation;
  EXPECT_TRUE(same_bits(many.ledger.kinetic_rotation, one.ledger.kinetic_rotation))
      << many.ledger.kinetic_rotation << " vs " << one.ledger.kinetic_rotation;
  EXPECT_TRUE(same_bits(many.ledger.elastic, one.ledger.elastic))
      << many.ledger.elastic << " vs " << one.ledger.elastic;
  EXPECT_TRUE(same_bits(many.ledger.damping_dissipated, one.ledger.damping_dissipated))
      << many.ledger.damping_dissipated << " vs " << one.ledger.damping_dissipated;
  EXPECT_TRUE(same_bits(many.ledger.external_work, one.ledger.external_work))
      << many.ledger.external_work << " vs " << one.ledger.external_work;
  EXPECT_TRUE(same_bits(many.ledger.initial_total, one.ledger.initial_total))
      << many.ledger.initial_total << " vs " << one.ledger.initial_total;
}

// A short cracking 3D fretting run: a 1300-particle FCC flat (10 um spacing, 40 MPa in tension) pressed by
// a rigid sphere under force control, a load ramped in 0.1 us, then slid by 5 um at 10 MHz for 3 cycles. The
// particles' states, the broken bonds, every column of fretting.csv (none is ledger-derived: the pad's force and
// position, the loop, the bond counts, the damage measures) and the recorded damage rows are the same bits on
// comm's ranks as on one, the damage's particles and bonds gathered as the run loop gathers them.
std::string fretting_flat_3d() {
  return R"(dimension = 3
[materials.flat]
density = 1740.0
young = 4.5e10
poisson = 0.2
damping = 2.0e6
tensile_strength = 4.0e7
shear_strength = 1.2e8
strength_disorder = 0.3
[lattice]
type = "fcc"
spacing = 1.0e-5
[geometry]
shape = { type = "box", min = [-6.0e-5, -6.0e-5, 0.0], max = [6.0e-5, 6.0e-5, 6.0e-5] }
[fracture]
seed = 3
[contacts]
model = "linear"
friction = 0.5
restitution = 0.5
[indenters.pad]
shape = "sphere"
center = [0.0, 0.0, 0.0236815]
radius = 0.0236198
mass = 1.0e-10
y = "fixed"
z = { force = { type = "ramp", to = -0.17, end = 1.0e-7 } }
[fretting]
indenter = "pad"
amplitude = 5.0e-6
frequency = 1.0e7
start = 1.0e-7
cycles = 3
record_cycles = [2, 3]
damage_region = { type = "box", min = [-6.0e-5, -6.0e-5, 2.0e-5], max = [6.0e-5, 6.0e-5, 6.0e-5] }
[groups.base]
region = { type = "box", min = [-1.0, -1.0, -1.0], max = [1.0, 1.0, 1.0e-6] }
fixed = true
[time]
dt = "auto"
end_time = 4.2e-7
[output]
snapshots = false
)";
}

TEST(Distributed, CrackingFrettingRun3DIsBitIdenticalToOneRank) {
  const Communicator& comm = *g_comm;
  const Scene scene = read_scene_text(fretting_flat_3d(), "fretting_flat_3d");
  DistributedSetup<3> setup = set_up_simulation<3>(scene, comm, distributed_path());
  Simulation<3>& many = *setup.sim;
  many.set_dt(scene.time.safety * setup.bound.lanczos);
  const auto steps = static_cast<std::int64_t>(std::ceil(*scene.time.end_time / many.dt()));
  Fretting<3> many_part(scene, many, steps, many.dt());
  const FrettingReductions ranks{[&](double v) { return comm.max(v); },
                                 [&](const std::vector<double>& v) { return comm.gather_to_root(v); }};
  for (std::int64_t n = 0; n < steps; ++n) {
    many.step(n % 25 == 0 || n + 1 == steps);
    many_part.observe(many, ranks);
  }
  const std::vector<double> state = gather_state(many, comm);
  const std::vector<std::int64_t> broken = gather_broken_bonds(many, comm);
  if (!comm.is_root()) return;
  Simulation<3> one(scene, build_body<3>(scene));
  one.set_dt(scene.time.safety * one.step_bound(true).lanczos);
  ASSERT_EQ(one.dt(), many.dt());
  Fretting<3> one_part(scene, one, steps, one.dt());
  for (std::int64_t n = 0; n < steps; ++n) {
    one.step(n % 25 == 0 || n + 1 == steps);
    one_part.observe(one, [](double v) { return v; });
  }
  Outcome reference;
  const Particles<3>& p = one.particles();
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    for (int c = 0; c < 3; ++c) reference.state.push_back(p.position[a][c]);
    for (int c = 0; c < 3; ++c) reference.state.push_back(p.velocity[a][c]);
    const Quat& q = p.orientation[a];
    reference.state.insert(reference.state.end(), {q.w, q.x, q.y, q.z});
    for (int c = 0; c < 3; ++c) reference.state.push_back(p.angular_velocity[a][c]);
  }
  ASSERT_EQ(state.size(), reference.state.size());
  std::size_t differing = 0;
  for (std::size_t k = 0; k < state.size(); ++k)
    differing += std::memcmp(&state[k], &reference.state[k], sizeof(double)) != 0;
  EXPECT_EQ(differing, 0u) << "state values that differ in any bit from the one-rank run";
  for (std::size_t k = 0; k < one.bonds().size(); ++k)
    if (!one.bonds().alive[k])
      reference.broken.insert(reference.broken.end(),
                              {one.bonds().gid_i(one.particles(), k), one.bonds().gid_j(one.particles(), k)});
  EXPECT_EQ(broken, reference.broken);
  const auto rows = one_part.take_cycle_rows(), many_rows = many_part.take_cycle_rows();
  ASSERT_EQ(rows.size(), 3u);
  const std::vector<std::string> columns = Fretting<3>::cycle_columns();
  for (std::size_t r = 0; r < rows.size(); ++r)
    for (std::size_t c = 0; c < columns.size(); ++c)
      EXPECT_EQ(std::memcmp(&many_rows[r][c], &rows[r][c], sizeof(double)), 0)
          << "cycle " << r + 1 << " " << columns[c] << ": " << many_rows[r][c] << " vs " << rows[r][c];
  EXPECT_EQ(many_part.take_damage_rows(), one_part.take_damage_rows());
  const std::vector<double>& last = rows.back();
  std::printf(
      "fretting 3D on %d ranks x %d threads: %zu broken bonds, %.0f cracks (longest %.3g m at %.3g deg), "
      "%.0f platelets, wear %.3g m^3\n",
      comm.size(), omp_get_max_threads(), reference.broken.size() / 2, last[10], last[11], last[12], last[14],
      last[16]);
  // The run must crack, and under the pad.
  EXPECT_GT(reference.broken.size() / 2, 20u);
  EXPECT_GE(last[10], 1.0);
}

// Imported particle sets read by blocks (docs/parallel.md, "Imported particle sets"): a file's rows, read by
// each rank in its block and built by each rank in its cells with their layer, give the bits of the one-rank
// path (the whole set read and built on one rank), and no rank holds the whole set.

// A set of discs on a jittered triangular grid (rows in a shuffled order, so a rank's block of rows lies all over
// the body), two materials by name, an initial velocity; written by rank 0 as CSV or HDF5 at a path every rank
// gets. N = nx * ny.
std::string write_imported_set(const Communicator& comm, const std::string& extension, int nx, int ny) {
  std::string path;
  if (comm.is_root()) {
    path = (std::filesystem::temp_directory_path() /
            ("numfrac_imported_" + std::to_string(::getpid()) + "_" + std::to_string(nx * ny) + extension))
               .string();
    ParticleSet set;
    set.dimension = 2;
    const double s = 0.02;
    std::vector<std::size_t> order(static_cast<std::size_t>(nx * ny));
    for (std::size_t q = 0; q < order.size(); ++q) order[q] = (q * 7919) % order.size();  // 7919 is prime
    for (const std::size_t q : order) {
      const int ix = static_cast<int>(q % static_cast<std::size_t>(nx)),
                iy = static_cast<int>(q / static_cast<std::size_t>(nx));
      const double jx = 2e-4 * (packing_uniform(5, q, 1) - 0.5), jy = 2e-4 * (packing_uniform(5, q, 2) - 0.5);
      set.position.push_back({s * (ix + 0.5 * (iy % 2)) + jx, s * 0.8660254037844386 * iy + jy, 0.0});
      set.radius.push_back(0.0099 + 0.0005 * packing_uniform(5, q, 3));
      set.material.push_back(packing_uniform(5, q, 4) < 0.1 ? 1 : 0);
      set.velocity.push_back({0.1 * packing_uniform(5, q, 5), 0.0, 0.0});
    }
    write_particle_file(path, set, {"ice", "grit"});
  }
  comm.broadcast(path, 0);
  comm.barrier();
  return path;
}

std::string imported_scene_text(const std::string& path) {
  return R"(
dimension = 2
[materials.ice]
density = 910.0
young = 9.0e9
poisson = 0.2
damping = 200.0
tensile_strength = 1.0e6
shear_strength = 2.0e6
young_factor = { distribution = "uniform", min = 0.7, max = 1.3 }
strength_factor = { distribution = "weibull", modulus = 4.0 }
strength_disorder = 0.3
[materials.grit]
density = 2600.0
young = 30.0e9
poisson = 0.25
tensile_strength = 5.0e6
shear_strength = 10.0e6
[packing]
file = ")" +
         path + R"("
materials = ["ice", "grit"]
fractions = [0.9, 0.1]
thickness = 0.02
[bonding]
law = "shear_beam"
[contacts]
model = "linear"
friction = 0.5
[groups.left]
region = { type = "box", min = [-1.0, -1.0], max = [0.05, 9.0] }
velocity = [-0.5, 0.2]
[groups.right]
region = { type = "box", min = [1.15, -1.0], max = [9.0, 9.0] }
velocity = [0.5, -0.2]
[time]
dt = "auto"
steps = 150
)";
}

void expect_imported_set_bit_identical(const std::string& extension) {
  const Communicator& comm = *g_comm;
  const int nx = 60, ny = 80;  // 4800 discs: at least 16 occupied cells of ~64 per rank on 4 ranks
  const std::string path = write_imported_set(comm, extension, nx, ny);
  const std::string text = imported_scene_text(path);
  SceneReadOptions deferred;
  deferred.defer_particle_files = true;
  const Scene scene = read_scene_text(text, "imported_set", {}, deferred);
  ASSERT_TRUE(scene.packing && scene.packing->deferred && !scene.packing->imported)
      << "the reader held the particle file instead of deferring it";
  constexpr int steps = 150;
  DistributedSetup<2> setup = set_up_simulation<2>(scene, comm, distributed_path());
  Simulation<2>& sim = *setup.sim;
  ASSERT_TRUE(comm.sum(std::int64_t{sim.domain() != nullptr}) == comm.size());
  sim.set_dt(scene.time.safety * setup.bound.lanczos);
  Outcome many;
  for (int n = 0; n < steps; ++n) {
    sim.step(n % 25 == 0 || n + 1 == steps);
    for (const BreakEvent& e : gather_events(sim.take_events(), comm)) many.events.push_back(e);
  }
  many.state = gather_state(sim, comm);
  many.broken = gather_broken_bonds(sim, comm);
  const std::vector<double> held = comm.allgather(std::vector<double>{static_cast<double>(setup.setup_particles_held)});
  const auto N = static_cast<double>(nx * ny);
  if (comm.size() > 1) {
    for (std::size_t r = 0; r < held.size(); ++r)
      EXPECT_LT(held[r], N) << "rank " << r << " held the whole set while setting up";
  }
  const PackingReport part_report = *sim.body().packing;
  if (!comm.is_root()) return;
  std::string per_rank;
  for (const double h : held) per_rank += " " + std::to_string(static_cast<long long>(h));
  // The one-rank path: the whole file read with the scene and built on one rank.
  const Scene whole = read_scene_text(text, "imported_set");
  ASSERT_TRUE(whole.packing->imported);
  Simulation<2> one_sim(whole, build_body<2>(whole));
  const StepBound one_bound = one_sim.step_bound(true);
  EXPECT_EQ(std::memcmp(&setup.bound.lanczos, &one_bound.lanczos, sizeof(double)), 0)
      << setup.bound.lanczos << " vs " << one_bound.lanczos;
  EXPECT_EQ(std::memcmp(&setup.bound.gershgorin, &one_bound.gershgorin, sizeof(double)), 0);
  const PackingReport& one_report = *one_sim.body().packing;
  EXPECT_EQ(std::memcmp(&part_report.bond_sum, &one_report.bond_sum, sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(&part_report.affine_young, &one_report.affine_young, sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(&part_report.packing_fraction, &one_report.packing_fraction, sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(&part_report.mean_coordination, &one_report.mean_coordination, sizeof(double)), 0);
  EXPECT_EQ(part_report.coordination_histogram, one_report.coordination_histogram);
  EXPECT_EQ(part_report.radius_percentiles, one_report.radius_percentiles);
  EXPECT_EQ(part_report.max_overlap, one_report.max_overlap);
  EXPECT_EQ(part_report.interior_particles, one_report.interior_particles);
  const Outcome one = run_one_rank<2>(whole, steps);
  std::printf(
      "imported %s set of %d discs on %d ranks x %d threads: %zu broken bonds; particles held at set-up per rank:%s\n",
      extension.c_str(), nx * ny, comm.size(), omp_get_max_threads(), one.broken.size() / 2, per_rank.c_str());
  ASSERT_GT(one.broken.size() / 2, 20u);
  expect_same_states_and_breaks(many, one);
  std::filesystem::remove(path);
}

TEST(Distributed, ImportedCsvSetReadByBlocksIsBitIdenticalToOneRank) { expect_imported_set_bit_identical(".csv"); }
TEST(Distributed, ImportedHdf5SetReadByBlocksIsBitIdenticalToOneRank) { expect_imported_set_bit_identical(".h5"); }

// A bad row in a rank's block: every rank throws the same InputError, naming the file's line (the scene
// reader's check of every row, and, should the file change after it, the block read's agreement), never a hang.
TEST(Distributed, ImportedSetWithABadRowFailsTheSameOnEveryRank) {
  const Communicator& comm = *g_comm;
  const int nx = 60, ny = 80;
  const std::string path = write_imported_set(comm, ".csv", nx, ny);
  const std::string text = imported_scene_text(path);
  SceneReadOptions deferred;
  deferred.defer_particle_files = true;
  const Scene scene = read_scene_text(text, "imported_set", {}, deferred);
  comm.barrier();  // every rank has read the good file before rank 0 spoils it
  // The file's line 3 + 4000: a data row in the last blocks (a comment line and the header come first).
  const long bad_line = 4003;
  if (comm.is_root()) {
    std::ifstream in(path);
    std::vector<std::string> lines;
    for (std::string line; std::getline(in, line);) lines.push_back(line);
    in.close();
    lines[static_cast<std::size_t>(bad_line - 1)] = "0.5,0.5,-1.0,ice,0.0,0.0";
    std::ofstream out(path);
    for (const std::string& line : lines) out << line << "\n";
  }
  comm.barrier();
  const std::string expected = path + ":" + std::to_string(bad_line) + ": column 'radius'";
  auto message_of = [&](const auto& action) {
    try {
      action();
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no InputError");
  };
  // At set-up, from the blocks (the reader's check was passed before the file changed).
  const std::string at_setup = message_of([&] { set_up_simulation<2>(scene, comm, distributed_path()); });
  EXPECT_NE(at_setup.find(expected), std::string::npos) << at_setup;
  // And when the scene is read.
  const std::string at_reading = message_of([&] { read_scene_text(text, "imported_set", {}, deferred); });
  EXPECT_NE(at_reading.find(expected), std::string::npos) << at_reading;
  // Every rank has the same message.
  std::string root_message = at_setup;
  comm.broadcast(root_message, 0);
  EXPECT_EQ(at_setup, root_message);
  comm.barrier();
  if (comm.is_root()) std::filesystem::remove(path);
}

// Freezing at a distance (docs/models/melting-freezing.md): the crushed disc's pairs freeze into new bonds, many
// of them between particles of different ranks (the partner a contact ghost that becomes a bond ghost). The same
// states, breaks, events, new bonds (whole-body index, ends, rest length, alive, type) and counts as one rank, bit
// for bit, also through repartitions and across restarts on other rank counts.
struct FrozenOutcome {
  Outcome run;
  std::vector<std::int64_t> created;  // per bond made at run time, by index: index, gid_i, gid_j, alive, rest, type
  std::int64_t frozen = 0, live = 0, total = 0, across_ranks = 0;
};

// comm: the ranks of a distributed run (the rows gathered on its rank 0); null: a run of the one-rank path.
void gather_freezing(const Simulation<2>& sim, const Communicator* comm, FrozenOutcome& out) {
  const Particles<2>& p = sim.particles();
  const Bonds<2>& b = sim.bonds();
  std::vector<std::int64_t> mine;
  std::vector<std::pair<std::int64_t, std::int64_t>> broken;
  for (std::size_t k = 0; k < b.size(); ++k) {
    if (static_cast<std::size_t>(b.i[k]) >= p.n_owned) continue;
    if (!b.alive[k]) broken.emplace_back(b.gid_i(p, k), b.gid_j(p, k));
    const std::int64_t index = sim.domain() ? sim.domain()->global_bond[k] : static_cast<std::int64_t>(k);
    if (index < static_cast<std::int64_t>(sim.freezing().set_up_bonds())) continue;
    std::int64_t rest = 0;
    std::memcpy(&rest, &b.rest_length[k], sizeof rest);
    mine.insert(mine.end(),
                {index, b.gid_i(p, k), b.gid_j(p, k), std::int64_t{b.alive[k]}, rest, std::int64_t{b.type[k]}});
    out.across_ranks += static_cast<std::size_t>(b.j[k]) >= p.n_owned;
  }
  const std::vector<std::int64_t> all = comm ? comm->gather_to_root(mine) : mine;
  std::vector<std::array<std::int64_t, 6>> rows(all.size() / 6);
  for (std::size_t r = 0; r < rows.size(); ++r)
    std::copy_n(all.begin() + static_cast<std::ptrdiff_t>(6 * r), 6, rows[r].begin());
  std::sort(rows.begin(), rows.end());
  out.created.clear();
  for (const auto& row : rows) out.created.insert(out.created.end(), row.begin(), row.end());
  if (comm) {
    out.across_ranks = comm->sum(out.across_ranks);
    out.run.state = gather_state(sim, *comm);
    out.run.broken = gather_broken_bonds(sim, *comm);
  } else {
    for (std::size_t a = 0; a < p.n_owned; ++a) {
      for (int c = 0; c < 2; ++c) out.run.state.push_back(p.position[a][c]);
      for (int c = 0; c < 2; ++c) out.run.state.push_back(p.velocity[a][c]);
      out.run.state.push_back(p.orientation[a]);
      out.run.state.push_back(p.angular_velocity[a]);
    }
    std::sort(broken.begin(), broken.end());  // as gather_broken_bonds: the new bonds are not in gid order
    for (const auto& [i, j] : broken) out.run.broken.insert(out.run.broken.end(), {i, j});
  }
  out.frozen = sim.bonds_frozen();
  out.live = static_cast<std::int64_t>(sim.live_bonds());
  out.total = static_cast<std::int64_t>(sim.total_bonds());
  out.run.ledger = sim.ledger();
  out.run.list_builds = sim.contact_list_builds();
  out.run.touching = sim.contacts_touching();
}

// Steps [from the checkpoint's step or 0, to) on comm (the distributed path), checkpointed at `to` when a directory
// is given.
FrozenOutcome run_freezing_segment(const Scene& scene, const Communicator& comm, std::int64_t to,
                                   const std::string& restart = "", const std::string& directory = "",
                                   int repartition_every = 0, std::int64_t* moved = nullptr) {
  DistributedSetup<2> setup = set_up_simulation<2>(scene, comm, distributed_path());
  Simulation<2>& sim = *setup.sim;
  sim.set_dt(scene.time.safety * setup.bound.lanczos);
  if (!restart.empty()) restore_checkpoint(sim, comm, read_checkpoint_file(restart), restart);
  FrozenOutcome out;
  out.run.distributed = comm.sum(std::int64_t{sim.domain() != nullptr}) == comm.size();
  for (std::int64_t n = sim.step_index(); n < to; ++n) {
    if (repartition_every > 0 && n > 0 && n % repartition_every == 0) {
      const std::int64_t changed = sim.repartition().first;
      if (moved) *moved += changed;
    }
    sim.step(n % 25 == 0 || n + 1 == to);
    for (const BreakEvent& e : gather_events(sim.take_events(), comm)) out.run.events.push_back(e);
  }
  if (!directory.empty()) {
    CheckpointRun run;
    run.scene_text = "(test)";
    run.planned_steps = to;
    write_checkpoint(sim, comm, directory, run, 2);
  }
  gather_freezing(sim, &comm, out);
  return out;
}

FrozenOutcome run_freezing_one_rank(const Scene& scene, int steps) {
  Simulation<2> sim(scene, build_body<2>(scene));
  sim.set_dt(scene.time.safety * sim.step_bound(true).lanczos);
  FrozenOutcome out;
  for (int n = 0; n < steps; ++n) {
    sim.step(n % 25 == 0 || n + 1 == steps);
    for (const BreakEvent& e : sim.take_events()) out.run.events.push_back(e);
  }
  gather_freezing(sim, nullptr, out);
  return out;
}

void expect_same_freezing(const FrozenOutcome& many, const FrozenOutcome& one, bool same_list_builds) {
  expect_same_states_and_breaks(many.run, one.run);
  EXPECT_EQ(many.created, one.created) << "the bonds made at run time differ from the one-rank run's";
  EXPECT_EQ(many.frozen, one.frozen);
  EXPECT_EQ(many.live, one.live);
  EXPECT_EQ(many.total, one.total);
  EXPECT_EQ(many.run.touching, one.run.touching);
  if (same_list_builds) {
    EXPECT_EQ(many.run.list_builds, one.run.list_builds);
  }
  const double scale =
      std::fabs(one.run.ledger.kinetic()) + std::fabs(one.run.ledger.elastic) + std::fabs(one.run.ledger.external_work);
  EXPECT_NEAR(many.run.ledger.elastic, one.run.ledger.elastic, 1e-12 * scale);
  EXPECT_NEAR(many.run.ledger.kinetic(), one.run.ledger.kinetic(), 1e-12 * scale);
  EXPECT_NEAR(many.run.ledger.broken_bonds, one.run.ledger.broken_bonds, 1e-12 * scale);
  EXPECT_NEAR(many.run.ledger.contact_work, one.run.ledger.contact_work, 1e-12 * scale);
}

void expect_freezing_identical_to_one_rank(int repartition_every) {
  const Scene scene = read_scene_text(testing::freezing_disc_scene(), "freezing_disc");
  constexpr int kSteps = 500;
  std::int64_t moved = 0;
  const FrozenOutcome many = run_freezing_segment(scene, *g_comm, kSteps, "", "", repartition_every, &moved);
  ASSERT_TRUE(many.run.distributed);
  if (repartition_every > 0 && g_comm->size() > 1) {
    EXPECT_GT(moved, 0) << "the repartitions moved no particle";
  }
  if (!g_comm->is_root()) return;
  const FrozenOutcome one = run_freezing_one_rank(scene, kSteps);
  std::printf(
      "freezing disc on %d ranks x %d threads: %lld bonds made (%lld live of %lld), %lld of them across ranks, "
      "%zu broken, %lld list builds (one rank %lld); repartitions moved %lld\n",
      g_comm->size(), omp_get_max_threads(), static_cast<long long>(one.frozen), static_cast<long long>(one.live),
      static_cast<long long>(one.total), static_cast<long long>(many.across_ranks), one.run.broken.size() / 2,
      static_cast<long long>(many.run.list_builds), static_cast<long long>(one.run.list_builds),
      static_cast<long long>(moved));
  ASSERT_GT(one.frozen, 1000);
  ASSERT_GT(one.run.broken.size() / 2, 100u);
  if (g_comm->size() > 1) {
    EXPECT_GT(many.across_ranks, 0) << "no new bond joins particles of two ranks";
  }
  expect_same_freezing(many, one, repartition_every == 0);
}

TEST(Distributed, FreezingDiscIsBitIdenticalToOneRank) { expect_freezing_identical_to_one_rank(0); }

TEST(Distributed, RepartitionedFreezingDiscStaysBitIdentical) { expect_freezing_identical_to_one_rank(100); }

// Checkpointed on one rank at step 200, continued on this job's ranks to step 350 (checkpointed again: the new
// bonds written by the owners of their ends i), ended on one rank with two threads at step 500: the same bits and
// new bonds as the run never interrupted.
TEST(Checkpoint, FreezingDiscRestartsOnOneRankThenManyThenTwoThreadsContinueBitForBit) {
  const Scene scene = read_scene_text(testing::freezing_disc_scene(), "freezing_disc");
  const std::string directory = ::testing::TempDir() + "numfrac_checkpoint_freezing_" + std::to_string(::getppid());
  const Communicator alone = own_rank();
  FrozenOutcome first;
  if (g_comm->is_root()) {
    std::filesystem::remove_all(directory);
    first = run_freezing_segment(scene, alone, 200, "", directory);
  }
  g_comm->barrier();
  const FrozenOutcome second = run_freezing_segment(scene, *g_comm, 350, checkpoint_path(directory, 200), directory);
  if (!g_comm->is_root()) return;
  const int threads = omp_get_max_threads();
  omp_set_num_threads(2);
  FrozenOutcome last = run_freezing_segment(scene, alone, 500, checkpoint_path(directory, 350), directory);
  omp_set_num_threads(threads);
  std::filesystem::remove_all(directory);
  const FrozenOutcome whole = run_freezing_one_rank(scene, 500);
  std::printf(
      "freezing restart 1 -> %d ranks -> 1 rank x 2 threads: %lld, %lld, %lld bonds made by steps 200, 350, "
      "500 (uninterrupted %lld)\n",
      g_comm->size(), static_cast<long long>(first.frozen), static_cast<long long>(second.frozen),
      static_cast<long long>(last.frozen), static_cast<long long>(whole.frozen));
  EXPECT_GT(first.frozen, 0);
  EXPECT_GT(second.frozen, first.frozen) << "no bond made between the two checkpoints";
  EXPECT_GT(last.frozen, second.frozen) << "no bond made after the second checkpoint";
  FrozenOutcome chained = last;
  chained.run.events = first.run.events;
  chained.run.events.insert(chained.run.events.end(), second.run.events.begin(), second.run.events.end());
  chained.run.events.insert(chained.run.events.end(), last.run.events.begin(), last.run.events.end());
  expect_same_freezing(chained, whole, false);
}

}  // namespace
}  // namespace numfrac

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  // Listing the cases (ctest's discovery after each build, without mpiexec) needs no MPI.
  if (GTEST_FLAG_GET(list_tests)) return RUN_ALL_TESTS();
  const numfrac::MpiSession session(&argc, &argv);
  const numfrac::Communicator comm = session.world();
  numfrac::g_comm = &comm;
  // One report: rank 0's. Another rank's failure still fails the run through the exit status.
  if (!comm.is_root())
    delete ::testing::UnitTest::GetInstance()->listeners().Release(
        ::testing::UnitTest::GetInstance()->listeners().default_result_printer());
  const int local = RUN_ALL_TESTS();
  const double failed = comm.max(local != 0 ? 1.0 : 0.0);
  return failed > 0.0 ? 1 : 0;
}

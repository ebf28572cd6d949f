// Microbenchmarks of the hot loops (bond forces, leapfrog, the full step) on lattices made by the real scene
// builder, plus two machine probes (STREAM-like triad, FMA peak) so kernel rates can be read as roofline
// fractions. Timing is reported, never asserted. See bench/README.md for the counters.
#include <benchmark/benchmark.h>
#include <omp.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "integrate/leapfrog.hpp"
#include "io/scene_reader.hpp"
#include "kernels/bond_forces.hpp"
#include "kernels/bond_stream.hpp"
#include "kernels/contacts.hpp"
#include "model/hash_random.hpp"
#include "partition/domain.hpp"
#include "run/simulation.hpp"
#include "scene/builder.hpp"

namespace {

using namespace numfrac;

constexpr double kSpacing = 0.01;  // m; the model is scale-invariant, so any spacing measures the same work

// Nominal particle counts. The largest is registered only with NUMFRAC_BENCH_LARGE=1 so that the ctest
// smoke run stays short on small machines.
std::vector<std::int64_t> particle_counts() {
  std::vector<std::int64_t> counts = {1000, 10000};
  const char* large = std::getenv("NUMFRAC_BENCH_LARGE");
  if (large != nullptr && std::string(large) == "1") counts.push_back(100000);
  return counts;
}

// Registers (particles, threads) for every nominal size and 1 and 2 threads.
void size_and_threads(benchmark::internal::Benchmark* b) {
  b->ArgNames({"particles", "threads"});
  for (const std::int64_t n : particle_counts())
    for (const std::int64_t threads : {1, 2}) b->Args({n, threads});
  b->UseRealTime();  // OpenMP workers do not show in the main thread's CPU time
}

// A cube (3D, FCC) or square (2D, triangular) holding about `particles` lattice sites.
std::string lattice_scene(int dimension, std::int64_t particles, const std::string& law = "shear_beam") {
  const double n = static_cast<double>(particles);
  // Volume per site: spacing^3 / sqrt(2) for FCC, area per site: spacing^2 sqrt(3)/2 for triangular.
  const double side = kSpacing * (dimension == 3 ? std::cbrt(n / std::sqrt(2.0)) : std::sqrt(n * std::sqrt(3.0) / 2.0));
  const std::string s = std::to_string(side);
  const std::string box = dimension == 3 ? "min = [0.0, 0.0, 0.0], max = [" + s + ", " + s + ", " + s + "]"
                                         : "min = [0.0, 0.0], max = [" + s + ", " + s + "]";
  return "dimension = " + std::to_string(dimension) + R"(
[materials.rock]
density = 2500.0
young = 3.0e9
poisson = 0.2
damping = 1.0
[lattice]
type = ")" +
         (dimension == 3 ? std::string("fcc") : std::string("triangular")) + R"("
spacing = )" +
         std::to_string(kSpacing) + R"(
[geometry]
shape = { type = "box", )" +
         box + R"( }
[bonding]
law = ")" +
         law + R"("
[time]
dt = "auto"
steps = 100
[output]
snapshots = false
)";
}

// Moves every particle by ~1e-3 spacing and turns it by ~1e-3 rad after the bonds were made, so stretch,
// bending and twist are all non-zero (elastic-range angles: the laws take their small-angle atan2 series).
template <int D>
void perturb(Particles<D>& p) {
  for (std::size_t a = 0; a < p.size(); ++a) {
    for (int c = 0; c < D; ++c) p.position[a][c] += 1e-3 * kSpacing * hashed_uniform(10 * a + c);
    if constexpr (D == 2) {
      p.orientation[a] += 1e-3 * hashed_uniform(10 * a + 5);
    } else {
      const Vec3 turn{
          {1e-3 * hashed_uniform(10 * a + 5), 1e-3 * hashed_uniform(10 * a + 6), 1e-3 * hashed_uniform(10 * a + 7)}};
      p.orientation[a] = normalized(quat_from_rotation_vector(turn) * p.orientation[a]);
    }
  }
}

template <int D>
struct BenchBody {
  Scene scene;
  Body<D> body;
  BondAdjacency adjacency;
  double dt = 0.0;  // s: half the Gershgorin critical step, as a production run would use
};

// Bodies are built once per size and shared by the thread-count variants (building 1e5 particles takes
// longer than measuring them).
template <int D>
const BenchBody<D>& bench_body(std::int64_t particles, const std::string& law = "shear_beam") {
  static std::map<std::pair<std::int64_t, std::string>, std::unique_ptr<BenchBody<D>>> cache;
  auto& slot = cache[{particles, law}];
  if (!slot) {
    auto made = std::make_unique<BenchBody<D>>();
    made->scene = read_scene_text(lattice_scene(D, particles, law), "bench.toml");
    made->body = build_body<D>(made->scene);
    perturb(made->body.particles);
    made->adjacency.build(made->body.particles, made->body.bonds);
    Simulation<D> probe(made->scene, made->body);
    made->dt = 0.5 * probe.step_bound(false).gershgorin;
    slot = std::move(made);
  }
  return *slot;
}

// Arithmetic operations (+ - * / sqrt, one each; an FMA counts as two, as in the peak) per bond, counted
// from the laws (physics/beam_law.hpp, beam_law_2d.hpp) and gather_bond_forces. Neither makes a libm call:
// 3D's three angles use a short series in the elastic range, 2D's chord angle a polynomial (counted).
//  3D evaluate: counted by instantiating the law with a counting type (tests/kernels/test_beam.cpp,
//  Beam3D.OperationCountOfTheKernelsLaw) -> 520, of which 4 quaternion rotations 4 x 30 = 120.
//  3D gather: per end 3 force + 3 torque additions -> 12.                               Total 532.
//  2D evaluate: length and unit vector 7; chord angle (octant scalings 5, reduced fraction 5, polynomial 22,
//  sum with its table values 5, octant and half-plane 4) 41; both arm angles with their reduction 18; stretch,
//  moments and forces 16; energy 12 -> 94.
//  2D gather: per end 2 force + 1 torque additions -> 6.                                 Total 100.
template <int D>
constexpr double kFlopsPerBond = D == 3 ? 532.0 : 100.0;

// Bytes evaluate_bonds touches per bond: alive, ends, type, rest length, frame index (a lattice's dozen
// shared frames stay in cache); position and orientation of both ends (counted per bond, an upper bound on
// DRAM traffic since neighbours share cache lines); the loads and energy written.
template <int D>
constexpr double evaluate_bytes_per_bond() {
  const std::size_t bond_fields =
      sizeof(std::uint8_t) + 2 * sizeof(std::int32_t) + sizeof(std::uint16_t) + sizeof(double) + sizeof(std::uint32_t);
  const std::size_t particle_fields = 2 * (sizeof(Vec<D>) + sizeof(Orientation<D>));
  return static_cast<double>(bond_fields + particle_fields + sizeof(BondLoad<D>) + sizeof(double));
}

// Bytes gather_bond_forces touches per bond: two adjacency entries (bond index, end flag), the BondLoad
// read once per end, and per particle its CSR offset and the force and torque written.
template <int D>
double gather_bytes_per_bond(double particles, double bonds) {
  const double per_entry = sizeof(std::int32_t) + sizeof(std::uint8_t) + sizeof(BondLoad<D>);
  const double per_particle = sizeof(std::size_t) + sizeof(Vec<D>) + sizeof(AngularVector<D>);
  return 2.0 * per_entry + per_particle * particles / bonds;
}

using Clock = std::chrono::steady_clock;

// Wall seconds since `start`. The derived counters are computed from this clock around the timing loop
// rather than as rate counters, so they print as plain numbers without a "/s" suffix.
double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

// ns of one core per item: wall time * threads / items.
double core_ns_per_item(const benchmark::State& state, double seconds, double items_per_iteration, int threads) {
  return 1e9 * seconds * threads / (static_cast<double>(state.iterations()) * items_per_iteration);
}

// Times sweep() (a bond pass that writes the particles' forces) and sets the bond counters every bond
// benchmark reports: items (bonds), n_bonds, ns_per_bond.
template <int D, class Sweep>
void time_bond_sweep(benchmark::State& state, Sweep&& sweep, const Particles<D>& particles, std::size_t n_bonds,
                     int threads) {
  const auto start = Clock::now();
  for (auto _ : state) {
    sweep();
    benchmark::DoNotOptimize(particles.force.data());
    benchmark::ClobberMemory();
  }
  const double seconds = seconds_since(start);
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(n_bonds));
  state.counters["n_bonds"] = static_cast<double>(n_bonds);
  state.counters["ns_per_bond"] = core_ns_per_item(state, seconds, static_cast<double>(n_bonds), threads);
}

const char* const kLawNames[] = {"shear_beam", "euler_bernoulli", "timoshenko", "lennard_jones"};

// Bond forces (evaluate + gather) of one law and kernel variant. With failure, the fracture measure too
// (a run with fracture on asks for it; BM_BondKernel* leave it off).
template <int D>
void bond_kernel(benchmark::State& state, const std::string& law = "shear_beam", BondKernel kernel = BondKernel::lanes,
                 bool failure = false) {
  const int threads = static_cast<int>(state.range(1));
  omp_set_num_threads(threads);
  const BenchBody<D>& source = bench_body<D>(state.range(0), law);
  Particles<D> particles = source.body.particles;  // gather writes force and torque
  const Bonds<D>& bonds = source.body.bonds;
  BondWork<D> work;
  const std::vector<BondTypeRange> ranges = bond_type_ranges(bonds);
  BondPassOptions options;
  options.kernel = kernel;
  options.failure = failure;
  auto sweep = [&] {
    evaluate_bonds(particles, bonds, source.body.laws(), ranges, work, options);
    gather_bond_forces(particles, source.adjacency, work, particles.n_owned);
  };
  sweep();  // allocates and first-touches the per-bond results outside the timing
  time_bond_sweep(state, sweep, particles, bonds.size(), threads);
  const double n_bonds = static_cast<double>(bonds.size());
  const double n_particles = static_cast<double>(particles.n_owned);
  state.counters["n_particles"] = n_particles;
  state.counters["bytes_per_bond"] = evaluate_bytes_per_bond<D>();
  state.counters["gather_bytes_per_bond"] = gather_bytes_per_bond<D>(n_particles, n_bonds);
  state.counters["flops_per_bond"] = kFlopsPerBond<D>;
}

void BM_BondKernel3D(benchmark::State& state) { bond_kernel<3>(state); }
void BM_BondKernel2D(benchmark::State& state) { bond_kernel<2>(state); }
BENCHMARK(BM_BondKernel3D)->Apply(size_and_threads);
BENCHMARK(BM_BondKernel2D)->Apply(size_and_threads);

// A bond pass that keeps no per-bond loads (72 bytes per bond, about 425 bytes per particle, less) and sums
// each particle's loads straight into its force and torque. With the fracture measure, 1e4 particles; kernel
// as BM_BondLaw3D's (0 reference, 1 lanes), whose law:0 rows are the compute-once-then-gather baseline
// measured beside it.
template <class Pass>
void bond_pass_without_loads(benchmark::State& state, Pass&& pass) {
  const int threads = static_cast<int>(state.range(1));
  omp_set_num_threads(threads);
  const BenchBody<3>& source = bench_body<3>(state.range(0));
  Particles<3> p = source.body.particles;
  const Bonds<3>& bonds = source.body.bonds;
  const std::vector<BondTypeRange> ranges = bond_type_ranges(bonds);
  BondWork<3> work;
  BondPassOptions options;
  options.failure = true;
  options.kernel = state.range(2) ? BondKernel::lanes : BondKernel::reference;
  auto sweep = [&] { pass(p, bonds, source.adjacency, source.body.laws(), ranges, p.n_owned, work, options); };
  sweep();
  time_bond_sweep(state, sweep, p, bonds.size(), threads);
}
void pass_sizes(benchmark::internal::Benchmark* b) {
  b->ArgNames({"particles", "threads", "kernel"});
  for (const std::int64_t threads : {1, 2})
    for (std::int64_t kernel = 0; kernel < 2; ++kernel) b->Args({10000, threads, kernel});
  b->UseRealTime();
}
// [bonding] loads = "streamed" (kernels/bond_stream.hpp): each bond once, the partner's share parked in a
// ring until the partner is swept. Same arguments and baseline as above.
void BM_BondStreamed3D(benchmark::State& state) {
  bond_pass_without_loads(state, [](auto&&... args) { evaluate_bond_forces_streamed<3>(args...); });
}
BENCHMARK(BM_BondStreamed3D)->Apply(pass_sizes);

// Every law, each kernel variant, with the fracture measure (as a run with fracture on): 1e4 particles, one
// and two threads. kernel 0 = reference (one bond at a time), 1 = lanes (the beams, 3D and 2D; Lennard-Jones
// bonds take the reference either way).
void laws_and_kernels(benchmark::internal::Benchmark* b) {
  b->ArgNames({"particles", "threads", "law", "kernel"});
  for (const std::int64_t threads : {1, 2})
    for (std::int64_t law = 0; law < 4; ++law)
      for (std::int64_t kernel = 0; kernel < 2; ++kernel) b->Args({10000, threads, law, kernel});
  b->UseRealTime();
}
template <int D>
void bond_law(benchmark::State& state) {
  const std::int64_t kernel = state.range(3);
  bond_kernel<D>(state, kLawNames[state.range(2)], kernel ? BondKernel::lanes : BondKernel::reference, true);
}
void BM_BondLaw3D(benchmark::State& state) { bond_law<3>(state); }
void BM_BondLaw2D(benchmark::State& state) { bond_law<2>(state); }
BENCHMARK(BM_BondLaw3D)->Apply(laws_and_kernels);
BENCHMARK(BM_BondLaw2D)->Apply(laws_and_kernels);

// Bytes one leapfrog_step moves per free particle without the ledger's measure (the benchmark's case: no
// contacts, no applied loads): read mass, inertia, radius (3 x 8), motion rule 1, material 2, force, torque,
// velocity, angular velocity, position and orientation; the last four are written back.
template <int D>
constexpr double leapfrog_bytes_per_particle() {
  constexpr double vec = 8.0 * D, ang = D == 3 ? 24.0 : 8.0, orient = D == 3 ? 32.0 : 8.0;
  const double read = 3 * 8.0 + 1.0 + 2.0 + vec + ang + vec + ang + vec + orient;
  const double written = vec + ang + vec + orient;
  return read + written;
}
// Floating-point operations per free particle, counted from leapfrog.hpp. 3D: the force and torque sums
// (12), both kicks (22), the mid-step velocities (12), the damping, external and contact powers (33), the
// drift (6), the orientation update with its series and one Newton step of the normalisation (70) and the
// step ratio (9). 2D, the same terms with two components and a scalar angle: 7, 13, 6, 19, 4, 2 and 7.
template <int D>
constexpr double kLeapfrogFlopsPerParticle = D == 3 ? 164.0 : 58.0;

template <int D>
void leapfrog(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(1));
  omp_set_num_threads(threads);
  const BenchBody<D>& source = bench_body<D>(state.range(0));
  Particles<D> p = source.body.particles;
  {
    BondWork<D> work;
    evaluate_bonds(p, source.body.bonds, source.body.laws(), bond_type_ranges(source.body.bonds), work);
    gather_bond_forces(p, source.adjacency, work, p.n_owned);
  }
  // Rotations of ~1e-5 rad per step, as in real runs (the quaternion update's series branch). The bond loads
  // are kept but scaled down 1e6 times: the timing loop repeats the step with the same loads, and full loads
  // would speed every particle up without bound over the iterations (the first version of this benchmark
  // ended up timing libm's sin and cos of large angles).
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    p.force[a] *= 1e-6;
    p.torque[a] *= 1e-6;
    if constexpr (D == 2) {
      p.angular_velocity[a] = 1e-5 / source.dt * hashed_uniform(10 * a + 8);
    } else {
      for (int c = 0; c < 3; ++c) p.angular_velocity[a][c] = 1e-5 / source.dt * hashed_uniform(10 * a + 8 + c);
    }
  }
  std::vector<double> damping_of_material;
  for (const MaterialSpec& m : source.scene.materials) damping_of_material.push_back(m.damping);
  const std::vector<std::uint32_t> motion_rule(p.size(), kFreeParticle);
  const std::vector<Vec<D>> prescribed_velocity;
  const AppliedLoads<D> applied;
  LeapfrogInputs<D> in;
  in.dt = source.dt;
  in.damping_of_material = &damping_of_material;
  in.motion_rule = &motion_rule;
  in.prescribed_velocity = &prescribed_velocity;
  in.applied = &applied;
  in.measure = false;  // the step of most steps: no ledger measurement
  in.lanes = state.range(2) != 0;
  leapfrog_step(p, in);
  const auto start = Clock::now();
  for (auto _ : state) {
    LeapfrogSums sums = leapfrog_step(p, in);
    benchmark::DoNotOptimize(sums);
    benchmark::ClobberMemory();
  }
  const double seconds = seconds_since(start);
  const double n = static_cast<double>(p.n_owned);
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(p.n_owned));
  state.counters["n_particles"] = n;
  state.counters["ns_per_particle"] = core_ns_per_item(state, seconds, n, threads);
  state.counters["bytes_per_particle"] = leapfrog_bytes_per_particle<D>();
  state.counters["flops_per_particle"] = kLeapfrogFlopsPerParticle<D>;
}

void BM_Leapfrog3D(benchmark::State& state) { leapfrog<3>(state); }
void BM_Leapfrog2D(benchmark::State& state) { leapfrog<2>(state); }
// lanes: 0 the scalar loop, 1 runs of free particles in the vector lanes (the default; the same bits).
void size_threads_and_lanes(benchmark::internal::Benchmark* b) {
  b->ArgNames({"particles", "threads", "lanes"});
  for (const std::int64_t n : particle_counts())
    for (const std::int64_t threads : {1, 2})
      for (const std::int64_t lanes : {0, 1}) b->Args({n, threads, lanes});
  b->UseRealTime();
}
BENCHMARK(BM_Leapfrog3D)->Apply(size_threads_and_lanes);
BENCHMARK(BM_Leapfrog2D)->Apply(size_threads_and_lanes);

void BM_FullStep3D(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(1));
  omp_set_num_threads(threads);
  const BenchBody<3>& source = bench_body<3>(state.range(0));
  Simulation<3> sim(source.scene, source.body);
  sim.set_dt(source.dt);
  double seconds = 0.0;
  try {
    sim.step(false);  // step 0 always measures the ledger and allocates; keep it out of the timing
    const auto start = Clock::now();
    for (auto _ : state) sim.step(false);
    seconds = seconds_since(start);
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
    return;
  }
  const double n = static_cast<double>(sim.particles().n_owned);
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(n));
  state.counters["n_particles"] = n;
  state.counters["ns_per_particle_step"] = core_ns_per_item(state, seconds, n, threads);
}
BENCHMARK(BM_FullStep3D)->Apply(size_and_threads);

// The full step with the rheology parts on (docs/performance.md, "Melting and plasticity"): variant 0 the plain
// scene of BM_FullStep3D, 1 with melting ([materials.rock.rheology]: every live bond's rate and Philox draw each
// step; about 1e-4 of the bonds melt per step at the perturbed lattice's strains), 2 with plasticity (every
// bond's yield measure; yield strengths of 30 and 60 MPa, which no bond reaches: the cost of the test alone),
// 3 with both.
// Counters: ns per particle-step, and the melts and yields per bond-step the variant made.
std::string rheology_tables(std::int64_t variant) {
  std::string s;
  if (variant == 1 || variant == 3) s += "[materials.rock.rheology]\nA = 2.4e-24\nA_scale = 2000.0\n";
  if (variant == 2 || variant == 3) s += "[materials.rock.plasticity]\nyield_tensile = 3.0e7\nyield_shear = 6.0e7\n";
  return s;
}

void BM_FullStepRheology3D(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(1));
  const std::int64_t variant = state.range(2);
  omp_set_num_threads(threads);
  static std::map<std::pair<std::int64_t, std::int64_t>, std::unique_ptr<BenchBody<3>>> cache;
  auto& slot = cache[{state.range(0), variant}];
  if (!slot) {
    auto made = std::make_unique<BenchBody<3>>();
    made->scene = read_scene_text(lattice_scene(3, state.range(0)) + rheology_tables(variant), "bench.toml");
    made->body = build_body<3>(made->scene);
    perturb(made->body.particles);
    Simulation<3> probe(made->scene, made->body);
    made->dt = 0.5 * probe.step_bound(false).gershgorin;
    slot = std::move(made);
  }
  Simulation<3> sim(slot->scene, slot->body);
  sim.set_dt(slot->dt);
  double seconds = 0.0;
  std::int64_t steps = 0;
  try {
    sim.step(false);  // step 0 always measures the ledger and allocates; keep it out of the timing
    const auto start = Clock::now();
    for (auto _ : state) {
      sim.step(false);
      ++steps;
    }
    seconds = seconds_since(start);
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
    return;
  }
  const double n = static_cast<double>(sim.particles().n_owned);
  const double bond_steps = static_cast<double>(sim.bonds().size()) * static_cast<double>(steps + 1);
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(n));
  state.counters["n_particles"] = n;
  state.counters["ns_per_particle_step"] = core_ns_per_item(state, seconds, n, threads);
  state.counters["melts_per_bond_step"] = static_cast<double>(sim.bonds_melted()) / bond_steps;
  state.counters["yields_per_bond_step"] = static_cast<double>(sim.bonds_yielded()) / bond_steps;
}
BENCHMARK(BM_FullStepRheology3D)->ArgNames({"particles", "threads", "variant"})->UseRealTime()->Apply([](auto* b) {
  for (const std::int64_t threads : {1, 2})
    for (const std::int64_t variant : {0, 1, 2, 3}) b->Args({10000, threads, variant});
});

// Contact detection: one cell-list + Verlet-list build (counting sort, two-pass CSR, bond marks, history
// carry-over) of the lattice with a skin of 0.1 spacing. ns per particle should not grow with N (O(N)).
// What build_contact_list's neighbour search meets, counted by walking the same cells outside the timing:
// the entries of the 27 cells around each particle, those that pass the global-id order (the distance
// tests), those within reach (each looks up its bond), and the adjacency entries those look-ups read. It
// mirrors the `visit` of build_contact_list (kernels/contacts.hpp): a change to that search belongs here too.
struct NeighbourSearchCounts {
  double visited = 0, tested = 0, within = 0, lookup_steps = 0;
  double cells = 0;  // of the binning grid
};
NeighbourSearchCounts count_neighbour_search(const Particles<3>& p, const BondAdjacency& adj, const Bonds<3>& bonds,
                                             double skin) {
  double max_radius = 0.0;
  for (std::size_t a = 0; a < p.size(); ++a) max_radius = std::max(max_radius, p.radius[a]);
  CellGrid<3> grid;
  bin_particles(p, 2.0 * max_radius + skin, grid);
  NeighbourSearchCounts c;
  c.cells = static_cast<double>(grid.cells());
  for (std::size_t a = 0; a < p.size(); ++a) {
    std::array<std::int64_t, 3> home{};
    for (int k = 0; k < 3; ++k) home[k] = grid.coordinate(p.position[a], k);
    for (std::int64_t dz = -1; dz <= 1; ++dz)
      for (std::int64_t dy = -1; dy <= 1; ++dy)
        for (std::int64_t dx = -1; dx <= 1; ++dx) {
          const std::array<std::int64_t, 3> q{home[0] + dx, home[1] + dy, home[2] + dz};
          bool inside = true;
          for (int k = 0; k < 3; ++k) inside = inside && q[k] >= 0 && q[k] < grid.dims[k];
          if (!inside) continue;
          const std::size_t id = grid.index(q);
          for (std::size_t e = grid.cell_start[id]; e < grid.cell_start[id + 1]; ++e) {
            const std::size_t b = grid.sorted[e];
            c.visited += 1;
            if (p.global_id[b] <= p.global_id[a]) continue;
            c.tested += 1;
            const Vec3 d = p.position[b] - p.position[a];
            const double reach = p.radius[a] + p.radius[b] + skin;
            if (!(dot(d, d) < reach * reach)) continue;
            c.within += 1;
            const std::int64_t k = find_bond(adj, bonds, a, b);
            double steps = static_cast<double>(adj.offset[a + 1] - adj.offset[a]);
            if (k >= 0)
              for (std::size_t s = adj.offset[a]; s < adj.offset[a + 1]; ++s)
                if (adj.bond[s] == k) steps = static_cast<double>(s - adj.offset[a] + 1);
            c.lookup_steps += steps;
          }
        }
  }
  return c;
}

// The ocean and bed forces' cost ([ocean], [bed]; run/parts/ocean_forces.cpp): the full 3D step of a cube with
// contacts, under gravity, half below sea level, with forces:0 none of them, forces:1 water pressure and drag,
// forces:2 those and a plane bed under it with linear viscous friction (its wall contact included). The rows
// side by side give the forces' cost per particle-step; forces:0 is the off-cost (the step without them).
void BM_OceanStep3D(benchmark::State& state) {
  const int forces = static_cast<int>(state.range(1));
  omp_set_num_threads(1);
  const std::int64_t particles = state.range(0);
  const double n_sites = static_cast<double>(particles);
  const double side = kSpacing * std::cbrt(n_sites / std::sqrt(2.0));
  std::string text = "gravity = [0.0, 0.0, -9.81]\n" + lattice_scene(3, particles) + "[contacts]\n";
  if (forces >= 1)
    text += "[ocean]\nsea_level = " + std::to_string(0.5 * side) + "\ndrag = { coefficient = 1.0, linear = 10.0 }\n";
  if (forces >= 2)
    text += "[bed]\nplane = { point = [0.0, 0.0, " + std::to_string(-0.5 * kSpacing) +
            "], normal = [0.0, 0.0, 1.0] }\nfriction = { law = \"linear\", beta = 1.0e5 }\n";
  const Scene scene = read_scene_text(text, "bench.toml");
  Body<3> body = build_body<3>(scene);
  perturb(body.particles);
  Simulation<3> sim(scene, body);
  sim.set_dt(0.5 * sim.step_bound(false).gershgorin);
  double seconds = 0.0;
  try {
    sim.step(false);
    const auto start = Clock::now();
    for (auto _ : state) sim.step(false);
    seconds = seconds_since(start);
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
    return;
  }
  const double n = static_cast<double>(sim.particles().n_owned);
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(n));
  state.counters["n_particles"] = n;
  state.counters["force_fields"] = static_cast<double>(sim.external_forces().size());
  state.counters["ns_per_particle_step"] = core_ns_per_item(state, seconds, n, 1);
}
BENCHMARK(BM_OceanStep3D)->ArgNames({"particles", "forces"})->Apply([](benchmark::internal::Benchmark* b) {
  for (const std::int64_t n : particle_counts())
    for (const std::int64_t forces : {0, 1, 2}) b->Args({n, forces});
  b->UseRealTime();
});

void BM_ContactListBuild3D(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(1));
  omp_set_num_threads(threads);
  const BenchBody<3>& source = bench_body<3>(state.range(0));
  const Particles<3>& p = source.body.particles;
  const double skin = 0.1 * kSpacing;
  ContactList<3> list;
  const auto start = Clock::now();
  for (auto _ : state) build_contact_list(p, source.adjacency, source.body.bonds, skin, list, p.n_owned);
  const double seconds = seconds_since(start);
  const double n = static_cast<double>(p.n_owned);
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(n));
  state.counters["pairs_per_particle"] = double(list.size()) / n;
  state.counters["ns_per_particle"] = core_ns_per_item(state, seconds, n, threads);
  // The search runs twice (count, then fill). Per pass and particle: the position and the 27 cells' bounds
  // (24 + 27 x 16 B), the home cell (6 flops); per visited entry: its slot and global id (12 B); per distance
  // test: the partner's position and radius (32 B, 12 flops); per look-up step: the adjacency entry and the
  // bond's other end (9 B), and the bond's alive flag (1 B) per pair within reach. Once: the cell binning
  // (as BM_CellListBuild3D), and per listed pair the ends, bond, springs, flag, global ids, sort record and
  // two CSR entries written (8 + 8 + 48 + 1 + 16 + 20 + 10 B).
  const NeighbourSearchCounts c = count_neighbour_search(p, source.adjacency, source.body.bonds, skin);
  const double search_bytes =
      (24.0 + 27.0 * 16.0) * n + 12.0 * c.visited + 32.0 * c.tested + 9.0 * c.lookup_steps + c.within;
  const double binning_bytes = 92.0 * n + 40.0 * c.cells;
  state.counters["bytes_per_particle"] = (2.0 * search_bytes + binning_bytes + 111.0 * double(list.size())) / n;
  state.counters["flops_per_particle"] = (2.0 * (6.0 * n + 12.0 * c.tested) + 12.0 * n) / n;
}
BENCHMARK(BM_ContactListBuild3D)->Apply(size_and_threads);

// Cell binning alone (bounding box, counting sort into cells of the contact reach): the first part of
// every contact-list build and of nothing else. ns per particle should not grow with N.
void BM_CellListBuild3D(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(1));
  omp_set_num_threads(threads);
  const BenchBody<3>& source = bench_body<3>(state.range(0));
  const Particles<3>& p = source.body.particles;
  CellGrid<3> grid;
  const double cell = 2.0 * p.radius[0] + 0.1 * kSpacing;
  const auto start = Clock::now();
  for (auto _ : state) {
    bin_particles(p, cell, grid);
    benchmark::DoNotOptimize(grid.sorted.data());
  }
  const double seconds = seconds_since(start);
  const double n = static_cast<double>(p.n_owned);
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(n));
  state.counters["particles_per_cell"] = n / double(grid.cells());
  state.counters["ns_per_particle"] = core_ns_per_item(state, seconds, n, threads);
  // bin_particles per particle: the position read twice (bounding box, cell) 48 B, its cell written and read
  // 8 B, the cell's count and fill slot each read and written 32 B, its sorted slot written 4 B; per cell:
  // the counts set, summed and copied to the fill slots, 40 B. Operations: a min and a max per axis (6), a
  // subtraction and a division per axis for the cell (6).
  state.counters["bytes_per_particle"] = 92.0 + 40.0 * double(grid.cells()) / n;
  state.counters["flops_per_particle"] = 12.0;
}
BENCHMARK(BM_CellListBuild3D)->Apply(size_and_threads);

// Ghost update, both ends of one message: the owner packs the state (position, velocity, orientation,
// angular velocity: 13 doubles in 3D) of the particles a neighbour holds as ghosts, and the neighbour
// unpacks it into its ghost slots. The ghosts are the lattice's slab one bond reach thick at x = 0, as a
// neighbouring rank across that face would hold them. The message passing itself is not in it (MPI's cost,
// measured by bench/parallel). Serial, as in Domain::start_update / finish_update.
void BM_GhostPackUnpack3D(benchmark::State& state) {
  const BenchBody<3>& source = bench_body<3>(state.range(0));
  Particles<3> p = source.body.particles;
  std::vector<std::uint32_t> slab;
  for (std::size_t a = 0; a < p.n_owned; ++a)
    if (p.position[a][0] < 1.5 * kSpacing) slab.push_back(static_cast<std::uint32_t>(a));
  // The receiving slots: the same count of particles at the other end of the store, as ghosts sit after
  // the owned particles.
  std::vector<std::uint32_t> slots(slab.size());
  for (std::size_t s = 0; s < slots.size(); ++s) slots[s] = static_cast<std::uint32_t>(p.size() - slots.size() + s);
  std::vector<double> message;
  const auto start = Clock::now();
  for (auto _ : state) {
    Domain<3>::pack_states(p, slab, message);
    Domain<3>::unpack_states(p, slots, message);
    benchmark::ClobberMemory();
  }
  const double seconds = seconds_since(start);
  const double ghosts = static_cast<double>(slab.size());
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(ghosts));
  // Bytes moved per ghost: read the state, write the message, read it, write the slot.
  state.SetBytesProcessed(state.iterations() * static_cast<std::int64_t>(ghosts) * 4 * Domain<3>::kStateValues * 8);
  state.counters["ghosts"] = ghosts;
  state.counters["ns_per_ghost"] = 1e9 * seconds / (double(state.iterations()) * ghosts);
}
BENCHMARK(BM_GhostPackUnpack3D)->ArgName("particles")->Apply([](benchmark::internal::Benchmark* b) {
  for (const std::int64_t n : particle_counts()) b->Arg(n);
  b->UseRealTime();
});

// One step's contact work on an intact lattice (every candidate is a bonded pair: the mark check and the
// staleness test), and the same after all bonds are broken (every neighbour a touching contact).
void contact_step(benchmark::State& state, bool broken) {
  const int threads = static_cast<int>(state.range(1));
  omp_set_num_threads(threads);
  const BenchBody<3>& source = bench_body<3>(state.range(0));
  const Particles<3>& p = source.body.particles;
  Bonds<3> bonds = source.body.bonds;
  bonds.alive.assign(bonds.size(), broken ? 0 : 1);
  ContactLaw law;
  law.stiffness = law.wall_stiffness = source.body.bond_types[0].beam.k_n;
  law.damping_ratio = 0.3;
  law.friction = 0.5;
  law.tangential_ratio = 0.9;
  ContactList<3> list;
  build_contact_list(p, source.adjacency, bonds, 0.1 * kSpacing, list, p.n_owned);
  ContactWork<3> work;
  std::size_t touching = 0;
  const auto start = Clock::now();
  for (auto _ : state) {
    benchmark::DoNotOptimize(contact_list_stale(p, list, p.n_owned));
    touching = evaluate_contacts(p, bonds, 0, law, source.dt, list, work, p.n_owned).touching;
    gather_contact_forces(list, p.n_owned, work);
  }
  const double seconds = seconds_since(start);
  const double n = static_cast<double>(p.n_owned);
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(n));
  state.counters["touching_per_particle"] = double(touching) / n;
  state.counters["ns_per_particle_step"] = core_ns_per_item(state, seconds, n, threads);
  // Bytes and operations of one step, from the data each part touches (the linear law with friction, no
  // rolling resistance; end particles counted once per pair, an upper bound as for the bonds):
  // - per particle: the staleness test reads the position and the position at the build (48 B, 8 flops);
  //   the gather reads the CSR offset and writes force and torque (56 B);
  // - per listed pair: the ends' indices, positions and radii and the touching flag (73 B) and the distance
  //   test (11 flops); the gather reads two CSR entries and the result at both ends (154 B, 12 flops);
  // - per touching pair, further: both ends' velocities, angular velocities and masses (112 B), the springs
  //   read and written (96 B), the result and the flag written (81 B); the law and the relative velocity at
  //   the contact point, 157 flops (counted from contacts.hpp and physics/contact.hpp, sticking case).
  const double pairs = static_cast<double>(list.size()), touching_pairs = static_cast<double>(touching);
  state.counters["bytes_per_particle"] = (104.0 * n + 227.0 * pairs + 289.0 * touching_pairs) / n;
  state.counters["flops_per_particle"] = (8.0 * n + 23.0 * pairs + 157.0 * touching_pairs) / n;
}
void BM_ContactStepBonded3D(benchmark::State& state) { contact_step(state, false); }
void BM_ContactStepBroken3D(benchmark::State& state) { contact_step(state, true); }
BENCHMARK(BM_ContactStepBonded3D)->Apply(size_and_threads);
BENCHMARK(BM_ContactStepBroken3D)->Apply(size_and_threads);

void threads_only(benchmark::internal::Benchmark* b) {
  b->ArgName("threads");
  for (const std::int64_t threads : {1, 2}) b->Arg(threads);
  b->UseRealTime();
}

// 3 arrays of 64 MiB: far beyond any last-level cache, so the triad measures DRAM bandwidth.
constexpr std::size_t kTriadLength = std::size_t{1} << 23;

// a[i] = b[i] + s c[i]. Bytes counted as in STREAM: 2 reads + 1 write of 8 B per element (the
// write-allocate read of a is not counted, so the true traffic is 4/3 of the reported one).
void BM_StreamTriad(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  omp_set_num_threads(threads);
  const std::size_t n = kTriadLength;
  std::unique_ptr<double[]> a(new double[n]), b(new double[n]), c(new double[n]);
  // First touch with the same static schedule as the triad, so each thread's pages are local to it.
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    a[i] = 0.0;
    b[i] = 1.0;
    c[i] = 2.0;
  }
  const double s = 3.0;
  const auto start = Clock::now();
  for (auto _ : state) {
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) a[i] = b[i] + s * c[i];
    benchmark::DoNotOptimize(a.get());
    benchmark::ClobberMemory();
  }
  const double seconds = seconds_since(start);
  const double bytes = 3.0 * sizeof(double) * static_cast<double>(n) * static_cast<double>(state.iterations());
  state.counters["GB_per_s"] = 1e-9 * bytes / seconds;
}
BENCHMARK(BM_StreamTriad)->Apply(threads_only);

// Independent multiply-add chains, enough to hide the latency of the vector units: 14 chains of the
// target's vector width (two more registers of the 16 hold the constants), so nothing spills. The compiler
// emits FMA instructions only when the target has them (-DNUMFRAC_NATIVE=ON), so the peak is the one the
// kernels are compiled for.
#if defined(__AVX__)
constexpr int kDoublesPerVector = 4;
#else
constexpr int kDoublesPerVector = 2;
#endif
constexpr int kFmaLanes = 14 * kDoublesPerVector;
constexpr int kFmaRepeats = 1 << 16;

// Times `chains(acc)` (repeats x lanes multiply-adds on a per-thread accumulator array, initialised here)
// on every thread; reports GFLOP/s, 2 operations per multiply-add.
template <int Lanes, class Chains>
void time_fma_chains(benchmark::State& state, Chains&& chains) {
  const int threads = static_cast<int>(state.range(0));
  omp_set_num_threads(threads);
  const auto start = Clock::now();
  for (auto _ : state) {
#pragma omp parallel num_threads(threads)
    {
      alignas(64) double acc[Lanes];
      for (int k = 0; k < Lanes; ++k) acc[k] = 1.0 + 1e-3 * k;
      chains(acc);
      for (int k = 0; k < Lanes; ++k) benchmark::DoNotOptimize(acc[k]);
    }
  }
  const double seconds = seconds_since(start);
  const double flops =
      2.0 * Lanes * static_cast<double>(kFmaRepeats) * threads * static_cast<double>(state.iterations());
  state.counters["GFLOP_per_s"] = 1e-9 * flops / seconds;
}

void BM_FmaPeak(benchmark::State& state) {
  time_fma_chains<kFmaLanes>(state, [](double* acc) {
    // Converges to 1 without denormals or overflow; kept opaque so the loop cannot be folded.
    double scale = 0.999999, shift = 1e-6;
    benchmark::DoNotOptimize(scale);
    benchmark::DoNotOptimize(shift);
    for (int r = 0; r < kFmaRepeats; ++r)
      for (int k = 0; k < kFmaLanes; ++k) acc[k] = acc[k] * scale + shift;
  });
}
BENCHMARK(BM_FmaPeak)->Apply(threads_only);

// The same chains compiled as the bond kernel's lanes are (kernels/beam_lanes.cpp): one clone per
// instruction set, the loader picking the widest this CPU runs, with FMA where it has it. This is the peak
// the lanes kernel's GFLOP/s is a fraction of.
constexpr int kWideLanes = 112;  // 14 chains of 8 doubles
#if defined(__x86_64__) && defined(__GNUC__)
__attribute__((target_clones("default", "arch=x86-64-v3", "arch=x86-64-v4")))
#endif
__attribute__((noinline)) void
fma_chains(double* acc, double scale, double shift, int repeats) {
  for (int r = 0; r < repeats; ++r)
#pragma omp simd
    for (int k = 0; k < kWideLanes; ++k) acc[k] = acc[k] * scale + shift;
}

void BM_FmaPeakVector(benchmark::State& state) {
  time_fma_chains<kWideLanes>(state, [](double* acc) { fma_chains(acc, 0.999999, 1e-6, kFmaRepeats); });
}
BENCHMARK(BM_FmaPeakVector)->Apply(threads_only);

}  // namespace

BENCHMARK_MAIN();

// The freezing search's cost (freezing at a distance, src/run/parts/freezing.hpp): one find_freezing_pairs over
// a contact list that holds every neighbour pair, the worst case (a 3D FCC block, or a 2D triangular plate, with
// every bond broken and shrunk by 1 %, so every former bond's pair is a candidate within the freezing distance).
// The rate is so small that no pair freezes: the row is the search and the draws alone, per particle-step.
#include <benchmark/benchmark.h>
#include <omp.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <string>

#include "io/scene_reader.hpp"
#include "run/parts/freezing.hpp"
#include "run/simulation.hpp"
#include "scene/builder.hpp"

namespace numfrac {
namespace {

std::string broken_block_scene(int dimension, std::int64_t particles) {
  constexpr double kSpacing = 0.01;
  const double n = static_cast<double>(particles);
  const double side = kSpacing * (dimension == 3 ? std::cbrt(n / std::sqrt(2.0)) : std::sqrt(n * std::sqrt(3.0) / 2.0));
  const std::string s = std::to_string(side);
  const std::string box = dimension == 3 ? "min = [0.0, 0.0, 0.0], max = [" + s + ", " + s + ", " + s + "]"
                                         : "min = [0.0, 0.0], max = [" + s + ", " + s + "]";
  return "dimension = " + std::to_string(dimension) + R"(
[materials.rock]
density = 2500.0
young = 3.0e9
poisson = 0.2
[materials.rock.freezing]
rate = 1.0e-9
[lattice]
type = ")" +
         (dimension == 3 ? std::string("fcc") : std::string("triangular")) +
         R"("
spacing = 0.01
[geometry]
shape = { type = "box", )" +
         box + R"( }
[contacts]
model = "linear"
stiffness = 1.0e-6
[time]
dt = 1.0e-7
steps = 1
[output]
snapshots = false
)";
}

template <int D>
void freezing_search(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(1));
  omp_set_num_threads(threads);
  const Scene scene = read_scene_text(broken_block_scene(D, state.range(0)), "bench.toml");
  Simulation<D> sim(scene, build_body<D>(scene));
  sim.set_dt(1.0e-7);
  for (std::size_t k = 0; k < sim.bonds().size(); ++k) sim.break_bond(k);
  for (std::size_t a = 0; a < sim.particles().n_owned; ++a)
    sim.particles().position[a] = 0.99 * sim.particles().position[a];
  sim.step(false);  // builds the contact list with every broken pair
  BondAdjacency adjacency;
  adjacency.build(sim.body().particles, sim.body().bonds);
  const Halo<D> serial;
  Freezing<D> freezing(scene, sim.body(), serial);
  std::int64_t step = 1;
  const auto start = std::chrono::steady_clock::now();
  for (auto _ : state) {
    freezing.find_freezing_pairs(sim.body(), adjacency, sim.contacts().list(), step++, 1.0e-7);
    benchmark::DoNotOptimize(freezing.candidates());
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double n = static_cast<double>(sim.particles().n_owned);
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(n));
  state.counters["n_particles"] = n;
  state.counters["candidates_per_particle"] = static_cast<double>(freezing.candidates()) / n;
  state.counters["ns_per_particle_step"] = 1e9 * seconds * threads / (static_cast<double>(state.iterations()) * n);
}

void BM_FreezingSearch2D(benchmark::State& state) { freezing_search<2>(state); }
void BM_FreezingSearch3D(benchmark::State& state) { freezing_search<3>(state); }
BENCHMARK(BM_FreezingSearch2D)->ArgNames({"particles", "threads"})->UseRealTime()->Args({10000, 1})->Args({10000, 2});
BENCHMARK(BM_FreezingSearch3D)->ArgNames({"particles", "threads"})->UseRealTime()->Args({10000, 1})->Args({10000, 2});

}  // namespace
}  // namespace numfrac

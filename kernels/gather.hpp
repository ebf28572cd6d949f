// The per-particle gather shared by the bond and contact kernels: each pair (bond or contact) was evaluated
// once into a result with force_j (on end j; end i gets -force_j), torque_i and torque_j; each particle sums
// its pairs over a CSR list in list order. No atomics, and the sums do not depend on the thread count.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "model/particles.hpp"

namespace numfrac {

// Particles a thread takes at a time: a thread slowed by another process on its core takes fewer (each
// particle's sum is its own, so the bits do not depend on who takes it).
inline constexpr int kGatherParticlesPerTake = 512;

// force[a], torque[a] (overwritten) = the loads on particle a from its entries [offset[a], offset[a+1]) of
// (pair, is_end_j), for a in [0, n_particles).
template <int D, class Result, class Index>
void gather_pair_loads(const std::vector<std::size_t>& offset, const std::vector<Index>& pair,
                       const std::vector<std::uint8_t>& is_end_j, const std::vector<Result>& result,
                       std::size_t n_particles, std::vector<Vec<D>>& force, std::vector<AngularVector<D>>& torque) {
#pragma omp parallel for schedule(dynamic, kGatherParticlesPerTake)
  for (std::size_t a = 0; a < n_particles; ++a) {
    Vec<D> f{};
    AngularVector<D> t{};
    for (std::size_t s = offset[a]; s < offset[a + 1]; ++s) {
      const Result& r = result[static_cast<std::size_t>(pair[s])];
      if (is_end_j[s]) {
        f += r.force_j;
        t += r.torque_j;
      } else {
        f -= r.force_j;
        t += r.torque_i;
      }
    }
    force[a] = f;
    torque[a] = t;
  }
}

}  // namespace numfrac

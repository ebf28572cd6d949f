// Bond force kernel: the loop over bonds, for any law struct with evaluate(...). Each bond is evaluated
// once and its result stored per bond; a second loop gathers the results per particle over the CSR
// adjacency in partner-global-id order. No atomics, and the sums do not depend on the thread count.
#pragma once

#include <cstddef>
#include <vector>

#include "kernels/reduce.hpp"
#include "model/bonds.hpp"
#include "model/particles.hpp"
#include "physics/shear_beam.hpp"

namespace numfrac {

template <int D>
struct BondWork {
  std::vector<BondResult<D>> result;
};

// Evaluates every live bond; dead bonds get a zero result. law_of_type[type] holds the law parameters.
template <int D, class Law>
void evaluate_bonds(const Particles<D>& p, const Bonds<D>& b, const std::vector<Law>& law_of_type,
                    BondWork<D>& work) {
  const std::size_t n = b.size();
  work.result.resize(n);
#pragma omp parallel for schedule(static)
  for (std::size_t k = 0; k < n; ++k) {
    if (!b.alive[k]) {
      work.result[k] = BondResult<D>{};
      continue;
    }
    const auto i = b.i[k], j = b.j[k];
    work.result[k] = law_of_type[b.type[k]].evaluate(p.position[i], p.position[j], p.orientation[i],
                                                     p.orientation[j], b.frame[k], b.rest_length[k]);
  }
}

// force[a] and torque[a] = sum of a's bond results, for the particles [0, n_particles).
template <int D>
void gather_bond_forces(Particles<D>& p, const BondAdjacency& adj, const BondWork<D>& work,
                        std::size_t n_particles) {
#pragma omp parallel for schedule(static)
  for (std::size_t a = 0; a < n_particles; ++a) {
    Vec<D> f{};
    AngularVector<D> t{};
    for (std::size_t s = adj.offset[a]; s < adj.offset[a + 1]; ++s) {
      const BondResult<D>& r = work.result[adj.bond[s]];
      if (adj.is_end_j[s]) {
        f += r.force_j;
        t += r.torque_j;
      } else {
        f -= r.force_j;
        t += r.torque_i;
      }
    }
    p.force[a] = f;
    p.torque[a] = t;
  }
}

template <int D>
double total_bond_energy(const BondWork<D>& work) {
  return deterministic_sum<1>(work.result.size(),
                              [&](std::size_t k, std::array<double, 1>& acc) { acc[0] += work.result[k].energy; })[0];
}

}  // namespace numfrac

// Bond force kernel: the loop over bonds, for any law struct with evaluate(...). Each bond is evaluated
// once and its result stored per bond; a second loop gathers the results per particle over the CSR
// adjacency in partner-global-id order. No atomics, and the sums do not depend on the thread count.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <vector>

#include "kernels/gather.hpp"
#include "kernels/reduce.hpp"
#include "model/bonds.hpp"
#include "model/particles.hpp"
#include "physics/bond_type.hpp"

namespace numfrac {

template <int D>
struct BondWork {
  std::vector<BondResult<D>> result;
};

// Bonds are stored grouped by type; each range of one type is evaluated with that type's concrete law.
struct BondTypeRange {
  std::uint16_t type;
  std::size_t begin, end;
};

template <int D>
std::vector<BondTypeRange> bond_type_ranges(const Bonds<D>& b) {
  std::vector<BondTypeRange> ranges;
  for (std::size_t k = 0; k < b.size(); ++k) {
    if (ranges.empty() || ranges.back().type != b.type[k]) {
      for (const BondTypeRange& r : ranges)
        if (r.type == b.type[k]) throw std::logic_error("bonds are not grouped by type");
      ranges.push_back({b.type[k], k, k});
    }
    ranges.back().end = k + 1;
  }
  return ranges;
}

// Evaluates the live bonds [begin, end); dead bonds get a zero result. law_of(k) gives bond k's law struct:
// one law for a whole range of a type, or the bond's own parameters (random packings, per-particle factors:
// a Beam, or a LennardJones from the bond's k_n). threaded = false: on the calling thread only (an OpenMP
// task's block).
template <int D, class LawOf>
void evaluate_bond_range(const Particles<D>& p, const Bonds<D>& b, const LawOf& law_of, std::size_t begin,
                         std::size_t end, BondWork<D>& work, bool threaded = true) {
  auto one = [&](std::size_t k) {
    if (!b.alive[k]) {
      work.result[k] = BondResult<D>{};
      return;
    }
    const auto i = b.i[k], j = b.j[k];
    work.result[k] = law_of(k).evaluate(p.position[i], p.position[j], p.orientation[i], p.orientation[j], b.frame[k],
                                        b.rest_length[k]);
  };
  if (threaded) {
#pragma omp parallel for schedule(static)
    for (std::size_t k = begin; k < end; ++k) one(k);
  } else {
    for (std::size_t k = begin; k < end; ++k) one(k);
  }
}

// per_bond_law: empty, or one Beam per bond that replaces its type's parameters (Lennard-Jones types: the
// bond's k_n, as epsilon = k_n L0^2 / 72).
template <int D>
void evaluate_bonds(const Particles<D>& p, const Bonds<D>& b, const std::vector<BondType>& types,
                    const std::vector<BondTypeRange>& ranges, BondWork<D>& work,
                    const std::vector<Beam>& per_bond_law = {}, bool threaded = true) {
  if (threaded) work.result.resize(b.size());  // a task's block (threaded = false) finds it sized
  for (const BondTypeRange& r : ranges) {
    if (per_bond_law.empty())
      types[r.type].with_law([&](const auto& law) {
        evaluate_bond_range(p, b, [&](std::size_t) -> const auto& { return law; }, r.begin, r.end, work, threaded);
      });
    else if (types[r.type].is_beam())
      evaluate_bond_range(p, b, [&](std::size_t k) -> const Beam& { return per_bond_law[k]; }, r.begin, r.end, work,
                          threaded);
    else
      evaluate_bond_range(p, b, [&](std::size_t k) { return lennard_jones_of(per_bond_law[k], b.rest_length[k]); },
                          r.begin, r.end, work, threaded);
  }
}

// force[a] and torque[a] = sum of a's bond results, for the particles [0, n_particles).
template <int D>
void gather_bond_forces(Particles<D>& p, const BondAdjacency& adj, const BondWork<D>& work,
                        std::size_t n_particles) {
  gather_pair_loads<D>(adj.offset, adj.bond, adj.is_end_j, work.result, n_particles, p.force, p.torque);
}

template <int D>
double total_bond_energy(const BondWork<D>& work) {
  return deterministic_sum<1>(work.result.size(),
                              [&](std::size_t k, std::array<double, 1>& acc) { acc[0] += work.result[k].energy; })[0];
}

}  // namespace numfrac

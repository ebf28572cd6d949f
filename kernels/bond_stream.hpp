// Streamed bond pass ([bonding] loads = "streamed"): each bond evaluated once, as evaluate_bonds does, but
// no per-bond loads kept. The owned particles are swept in storage order (global-id order, the
// determinism contract); a particle evaluates its bonds to later particles (and to ghosts), adds its own
// share at once and parks its partner's share in a ring until the partner is swept. By then every earlier
// particle has been swept, so a particle's sum walks its adjacency in order (partner global id), taking
// parked shares and its own evaluations as they come: the order gather_bond_forces adds them, so the same
// bits as evaluate_bonds + gather_bond_forces.
//
// The ring holds the shares of bonds whose ends are not both swept yet: a window of the adjacency as wide as
// the bonds reach in storage order (about one lattice plane of sites for the builder's order). Each thread
// sweeps one contiguous range and evaluates again the few bonds that reach back into the range before it.
// The failure measure (and the energy, unless options.energy is false) is stored per bond, written once (by
// the bond's earlier owned end, or by the owned end of a bond to a ghost).
// tests/kernels/test_bond_kernels.cpp checks it against evaluate_bonds + gather_bond_forces.
#pragma once

#include <omp.h>
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "kernels/bond_listed.hpp"

namespace numfrac {

namespace detail {

template <int D>
struct ParkedShare {
  Vec<D> force{};
  AngularVector<D> torque{};
};

struct WindowCache {
  const BondAdjacency* adjacency = nullptr;
  std::uint64_t generation = 0;
  std::size_t begin = 0, end = 0, window = 0;
};

template <int D>
std::size_t partner_of(const BondAdjacency& adj, const Bonds<D>& b, std::size_t s) {
  const auto k = static_cast<std::size_t>(adj.bond[s]);
  return static_cast<std::size_t>(adj.is_end_j[s] ? b.i[k] : b.j[k]);
}

}  // namespace detail

// Ring entries a sweep over the owned particles [begin, end) needs: while particle a is swept, the parked
// shares not yet taken belong to the particles (a, reach], reach being the furthest partner in the range
// of any particle swept so far. Rounded up to a power of two, so that a ring slot is a mask, not a division.
template <int D>
std::size_t stream_window(const Bonds<D>& b, const BondAdjacency& adj, std::size_t begin, std::size_t end) {
  std::size_t window = 1, reach = begin;
  for (std::size_t a = begin; a < end; ++a) {
    for (std::size_t s = adj.offset[a]; s < adj.offset[a + 1]; ++s) {
      const std::size_t q = detail::partner_of(adj, b, s);
      if (q > a && q < end) reach = std::max(reach, q);
    }
    if (reach > a) window = std::max(window, adj.offset[reach + 1] - adj.offset[a + 1]);
  }
  std::size_t ring = 1;
  while (ring < window) ring *= 2;
  return ring;
}

template <int D>
constexpr std::size_t stream_bytes_per_ring_entry() {
  return sizeof(detail::ParkedShare<D>);
}

namespace detail {

// One thread's sweep over the owned particles [begin, end). evaluate(bonds, n, out) evaluates a list.
template <int D, class Evaluate>
void stream_range(Particles<D>& p, const Bonds<D>& b, const BondAdjacency& adj, std::size_t begin, std::size_t end,
                  std::size_t n_owned, BondWork<D>& work, bool failure, Evaluate&& evaluate) {
  if (begin >= end) return;
  // The window depends only on the adjacency and the range: taken once per adjacency build and range.
  thread_local WindowCache cache;
  if (cache.adjacency != &adj || cache.generation != adj.generation || cache.begin != begin || cache.end != end)
    cache = {&adj, adj.generation, begin, end, stream_window(b, adj, begin, end)};
  const std::size_t window = cache.window, slot_mask = window - 1;
  // Kept per thread between passes: the ring is ~window x 48 bytes, too large to allocate every step.
  thread_local std::vector<ParkedShare<D>> ring;
  thread_local std::vector<std::size_t> listed_store, partner_store;
  thread_local std::vector<EvaluatedBond<D>> evaluated_store;
  if (ring.size() < window) ring.resize(window);
  ParkedShare<D>* const slots = ring.data();
  // Particles in segments: the segment's bonds are evaluated together (lanes), then swept in order.
  constexpr std::size_t kSegment = 64;
  for (std::size_t first = begin; first < end; first += kSegment) {
    const std::size_t last = std::min(end, first + kSegment);
    const std::size_t entries = adj.offset[last] - adj.offset[first];
    if (listed_store.size() < entries) {
      listed_store.resize(entries);
      partner_store.resize(entries);
      evaluated_store.resize(entries);
    }
    // Each entry's partner, found once (through the bond's ends) for both loops below.
    const std::size_t e0 = adj.offset[first];
    std::size_t* const partner = partner_store.data();
    std::size_t* const listed = listed_store.data();
    std::size_t n_listed = 0;
    for (std::size_t a = first; a < last; ++a)
      for (std::size_t s = adj.offset[a]; s < adj.offset[a + 1]; ++s) {
        const std::size_t q = partner_of(adj, b, s);
        partner[s - e0] = q;
        if (!(q < a && q >= begin)) listed[n_listed++] = static_cast<std::size_t>(adj.bond[s]);
      }
    EvaluatedBond<D>* const evaluated = evaluated_store.data();
    evaluate(listed, n_listed, evaluated);
    std::size_t next = 0;
    for (std::size_t a = first; a < last; ++a) {
      LoadSum<D> sum;
      for (std::size_t s = adj.offset[a]; s < adj.offset[a + 1]; ++s) {
        const std::size_t q = partner[s - e0];
        if (q < a && q >= begin) {
          // Parked as what gather_pair_loads adds: end i's -force_j adds the same bits as its subtraction.
          const ParkedShare<D>& share = slots[s & slot_mask];
          sum.force += share.force;
          sum.torque += share.torque;
          continue;
        }
        const auto k = static_cast<std::size_t>(adj.bond[s]);
        const EvaluatedBond<D>& e = evaluated[next++];
        const bool is_end_j = adj.is_end_j[s] != 0;
        sum.add(is_end_j, e.load.force_j, e.load.torque_i, e.load.torque_j);
        if (q > a && q < end) {
          std::size_t s_q = adj.offset[q];
          while (static_cast<std::size_t>(adj.bond[s_q]) != k) ++s_q;
          ParkedShare<D>& share = slots[s_q & slot_mask];
          if (is_end_j) {  // the partner is end i
            share.force = -1.0 * e.load.force_j;
            share.torque = e.load.torque_i;
          } else {
            share.force = e.load.force_j;
            share.torque = e.load.torque_j;
          }
        }
        // The writer: the earlier owned end, or the owned end of a bond to a ghost (not a bond that reaches
        // back into the previous thread's range, whose earlier end writes it).
        if (q > a || q >= n_owned) write_bond_results(work, k, e.energy, e.failure, failure);
      }
      p.force[a] = sum.force;
      p.torque[a] = sum.torque;
    }
  }
}

}  // namespace detail

// force[a], torque[a] (overwritten) = the bond loads on each owned particle a < n_owned; work.energy and
// work.failure (when options.failure) per bond; work.load is left empty. Any storage order gives the same
// bits; an order in which bonds reach far (not the builder's or the domain's) only widens the ring.
template <int D>
void evaluate_bond_forces_streamed(Particles<D>& p, const Bonds<D>& b, const BondAdjacency& adj,
                                   const BondLawTable& laws, const std::vector<BondTypeRange>& ranges,
                                   std::size_t n_owned, BondWork<D>& work, const BondPassOptions& options = {}) {
  detail::size_work_without_loads(work, b.size(), options);
  const detail::ListedLanesPlan plan = detail::lanes_plan_of(ranges, laws);
#pragma omp parallel
  {
    const auto threads = static_cast<std::size_t>(omp_get_num_threads());
    const auto t = static_cast<std::size_t>(omp_get_thread_num());
    const std::size_t begin = n_owned * t / threads, end = n_owned * (t + 1) / threads;
    detail::BondListEvaluator<D> evaluator(p, b, laws, options, plan);
    detail::stream_range(p, b, adj, begin, end, n_owned, work, options.failure,
                         [&](const std::size_t* bonds, std::size_t n, detail::EvaluatedBond<D>* out) {
                           evaluator.evaluate(bonds, n, out);
                         });
  }
}

}  // namespace numfrac

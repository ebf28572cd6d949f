#include "run/parts/bond_pass.hpp"

#include <omp.h>

#include <algorithm>
#include <stdexcept>

#include "kernels/bond_listed.hpp"
#include "kernels/bond_stream.hpp"
#include "kernels/reduce.hpp"

namespace numfrac {

template <int D>
bool body_has_strengths(const Body<D>& body) {
  for (const BondType& t : body.bond_types)
    if (t.strength.breakable()) return true;
  for (const BondStrength& s : body.bond_strength)
    if (s.breakable()) return true;
  return false;
}

template <int D>
BondPass<D>::BondPass(const Scene& scene, const Body<D>& body)
    : failure_(body_has_strengths(body)), loads_(scene.bonding.loads) {}

template <int D>
void BondPass<D>::rebuild(const Body<D>& body, bool distributed) {
  adjacency_.build(body.particles, body.bonds, image_origins(body.particles, body.images));
  if (created_from_ < body.bonds.size()) {
    // The set-up bonds by type, then the created ones in runs of equal types.
    Bonds<D> set_up;
    set_up.type.assign(body.bonds.type.begin(), body.bonds.type.begin() + static_cast<std::ptrdiff_t>(created_from_));
    set_up.i.resize(created_from_);
    type_ranges_ = bond_type_ranges(set_up);
    for (std::size_t k = created_from_; k < body.bonds.size(); ++k) {
      if (k == created_from_ || type_ranges_.back().type != body.bonds.type[k])
        type_ranges_.push_back({body.bonds.type[k], k, k});
      type_ranges_.back().end = k + 1;
    }
  } else {
    type_ranges_ = bond_type_ranges(body.bonds);
  }
  interior_ranges_.clear();
  boundary_ranges_.clear();
  const std::size_t n_owned = body.particles.n_owned;
  const Bonds<D>& b = body.bonds;
  auto interior = [&](std::size_t k) {
    return static_cast<std::size_t>(b.i[k]) < n_owned && static_cast<std::size_t>(b.j[k]) < n_owned;
  };
  for (const BondTypeRange& r : type_ranges_) {
    std::size_t split = r.begin;
    while (split < r.end && interior(split)) ++split;
    for (std::size_t k = split; k < r.end; ++k)
      if (distributed && interior(k))
        throw std::logic_error("BondPass: interior bonds after boundary bonds in a type range");
    interior_ranges_.push_back({r.type, r.begin, split});
    boundary_ranges_.push_back({r.type, split, r.end});
  }
}

template <int D>
BondPassOptions BondPass<D>::options() const {
  BondPassOptions options;
  options.failure = failure_;
  return options;
}

template <int D>
double BondPass<D>::buffer_bytes(const Body<D>& body) const {
  if (loads_ != BondLoads::streamed) return 0.0;
  return static_cast<double>(omp_get_max_threads()) *
         static_cast<double>(stream_window(body.bonds, adjacency_, 0, body.particles.n_owned) *
                             stream_bytes_per_ring_entry<D>());
}

template <int D>
BondLoad<D> BondPass<D>::load(const Body<D>& body, std::size_t k) const {
  if (keeps_loads(body)) return work_.load[k];
  return bond_load_of(body.particles, body.bonds, body.laws(), k, options());
}

template <int D>
BondLoad<D> BondPass<D>::load_and_energy(const Body<D>& body, std::size_t k, double& energy) const {
  return bond_load_of(body.particles, body.bonds, body.laws(), k, options(), &energy);
}

template <int D>
void BondPass<D>::evaluate_block(const Body<D>& body, const BondTypeRange& block) {
  BondPassOptions opts = options();
  opts.threaded = false;
  evaluate_bonds(body.particles, body.bonds, body.laws(), {block}, work_, opts);
}

template <int D>
double BondPass<D>::evaluate(Body<D>& body, Halo<D>& halo, PhaseTimers& timers, bool need_energy) {
  Particles<D>& p = body.particles;
  has_run_ = true;
  if (loads_ != BondLoads::stored) {
    // Every owned particle sums its bonds in the pass, ghosts included, so the ghosts are awaited first (no
    // overlap of the halo with interior bonds). No per-bond energy either: the steps that measure the ledger
    // evaluate the bonds' energies once more.
    if (halo.update_pending()) timers[Phase::halo] += halo.finish_update(p);
    BondPassOptions opts = options();
    opts.energy = false;
    evaluate_bond_forces_streamed(p, body.bonds, adjacency_, body.laws(), type_ranges_, p.n_owned, work_, opts);
    return need_energy ? bond_energy_sum(p, body.bonds, body.laws(), p.n_owned, opts) : 0.0;
  }
  if (halo.update_pending()) {
    // Tasks of kBondBlock bonds. The main thread queues the blocks whose bonds have both ends owned (no
    // ghost needed), waits for the ghost messages (only it calls MPI) while the other threads run those
    // tasks, then queues the blocks that reach a ghost. Results are per bond, so the order tasks run in does
    // not matter. Tasks see everything through pointers: a reference would be copied into each task.
    constexpr std::size_t kBondBlock = 4096;
    work_.resize(body.bonds.size(), failure_);
    BondPass<D>* self = this;
    const Body<D>* whole = &body;
    double waited = 0.0;
    auto queue = [self, whole](const std::vector<BondTypeRange>& ranges) {
      for (const BondTypeRange& r : ranges)
        for (std::size_t begin = r.begin; begin < r.end; begin += kBondBlock) {
          const BondTypeRange block{r.type, begin, std::min(r.end, begin + kBondBlock)};
#pragma omp task firstprivate(block, self, whole)
          self->evaluate_block(*whole, block);
        }
    };
#pragma omp parallel
#pragma omp master
    {
      queue(interior_ranges_);
      waited = halo.finish_update(p);
      queue(boundary_ranges_);
#pragma omp taskwait
    }
    // The main thread's wait; with more than one thread the interior blocks run on the others meanwhile.
    timers[Phase::halo] += waited;
  } else {
    evaluate_bonds(p, body.bonds, body.laws(), type_ranges_, work_, options());
  }
  gather_bond_forces(p, adjacency_, work_, p.n_owned);
  if (!need_energy) return 0.0;
  const Bonds<D>& b = body.bonds;
  return deterministic_sum<1>(work_.energy.size(), [&](std::size_t k, std::array<double, 1>& acc) {
    if (static_cast<std::size_t>(b.i[k]) < p.n_owned) acc[0] += work_.energy[k];
  })[0];
}

template bool body_has_strengths<2>(const Body<2>&);
template bool body_has_strengths<3>(const Body<3>&);
template class BondPass<2>;
template class BondPass<3>;

}  // namespace numfrac

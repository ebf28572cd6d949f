// BondPass<D>: the bond forces of one step. Evaluates every live bond by its law and sums the loads on the
// particles in partner-global-id order (bit-identical for any threads and ranks); on several ranks the bonds
// between owned particles run while the ghost update travels.
#pragma once

#include <cstdint>
#include <vector>

#include "kernels/bond_forces.hpp"
#include "physics/body.hpp"
#include "run/parts/halo.hpp"
#include "run/phase_timers.hpp"
#include "scene/scene.hpp"

namespace numfrac {

// Whether any bond of the body can break (a strength on a type or on a bond).
template <int D>
bool body_has_strengths(const Body<D>& body);

template <int D>
class BondPass {
 public:
  BondPass(const Scene& scene, const Body<D>& body);

  // The adjacency and the bond ranges, after the body was built or migrated. distributed: each type range
  // splits where its bonds start reaching a ghost (distribute_body and migrate order them so).
  void rebuild(const Body<D>& body, bool distributed);
  // Bonds from `first` on were made at run time (freezing at a distance), in creation order: they are not grouped
  // by type, and form a range per run of equal types after the set-up bonds' ranges.
  void set_created_from(std::size_t first) { created_from_ = first; }

  // Forces and torques of every live bond into p.force / p.torque (owned particles), at the current state;
  // returns the elastic energy of the bonds counted here when need_energy. Waits for the ghost update.
  double evaluate(Body<D>& body, Halo<D>& halo, PhaseTimers& timers, bool need_energy);

  // Bond k's loads from the last pass: stored, or recomputed from the current positions (the same bits while
  // the positions are those the pass saw).
  BondLoad<D> load(const Body<D>& body, std::size_t k) const;
  // Bond k's loads and energy recomputed from the current positions.
  BondLoad<D> load_and_energy(const Body<D>& body, std::size_t k, double& energy) const;
  bool keeps_loads(const Body<D>& body) const { return work_.load.size() == body.bonds.size(); }
  bool keeps_energies(const Body<D>& body) const { return work_.energy.size() == body.bonds.size(); }
  // Whether a pass has run since set-up or the last migration.
  bool has_run() const { return has_run_; }
  // After a migration: the results refer to the old bonds.
  void forget_results() {
    work_ = BondWork<D>{};
    has_run_ = false;
  }

  const BondWork<D>& work() const { return work_; }
  const BondAdjacency& adjacency() const { return adjacency_; }
  BondAdjacency& adjacency() { return adjacency_; }
  const std::vector<BondTypeRange>& type_ranges() const { return type_ranges_; }
  BondLoads loads_mode() const { return loads_; }
  BondPassOptions options() const;
  // Bytes the pass holds besides the per-bond results: the streamed pass's rings, else 0.
  double buffer_bytes(const Body<D>& body) const;

 private:
  void evaluate_block(const Body<D>& body, const BondTypeRange& block);

  bool failure_ = false;
  BondLoads loads_ = BondLoads::stored;
  bool has_run_ = false;
  std::size_t created_from_ = static_cast<std::size_t>(-1);
  BondAdjacency adjacency_;
  BondWork<D> work_;
  std::vector<BondTypeRange> type_ranges_;
  std::vector<BondTypeRange> interior_ranges_, boundary_ranges_;  // distributed: bonds without / with a ghost end
};

}  // namespace numfrac

// Freezing<D>: freezing at a distance ([materials.NAME.freezing], docs/models/melting-freezing.md). A pair of
// particles without a live bond whose centres are closer than the freezing distance f (r_i + r_j) gains a new
// bond in a step with probability P = 1 - exp(-lambda_f dt), drawn by Philox from (seed, the pair's global ids,
// step). The new bond is appended to the bond store after the step, stress-free at the geometry of the step
// (rest length |x_j - x_i|, reference frames from the current orientations), with the laws of a bond its lower-id
// end already has. Candidates are the contact list's pairs (no second neighbour search), taken in order of their
// global-id pair, so the created bonds and their indices do not depend on threads. On several ranks every rank
// that holds a picked pair draws the same number; the ranks exchange the pairs (with the bond each owned end would
// copy) so that all give the new bonds the same whole-body indices, in global-id-pair order, and the owner of end
// i appends it; a migration in place (Simulation::migrate_in_place) then takes it to the owner of end j and makes the
// partner a bond ghost there.
#pragma once

#include <cstdint>
#include <vector>

#include "kernels/contacts.hpp"
#include "physics/body.hpp"
#include "run/parts/bond_pass.hpp"
#include "run/parts/halo.hpp"
#include "scene/scene.hpp"

namespace numfrac {

template <int D>
class Freezing {
 public:
  // Collective on several ranks (where a material freezes).
  Freezing(const Scene& scene, const Body<D>& body, const Halo<D>& halo);

  // Whether any material freezes at a distance: the step runs this part only then.
  bool enabled() const { return enabled_; }

  // After the contact pass (its list is current at x_n): draws which candidate pairs freeze and records each new
  // bond's ends, rest length and frames at x_n.
  void find_freezing_pairs(const Body<D>& body, const BondAdjacency& adjacency, const ContactList<D>& list,
                           std::int64_t step, double dt);
  // After the step: appends the picked bonds to the body's bond store (every per-bond field). Returns how many
  // (over all ranks). On several ranks (collective) the new bonds get their whole-body indices (the domain's
  // global_bond and global_bonds) and are appended where end i is owned: the caller then migrates in place.
  std::size_t create_picked(Body<D>& body, const BondAdjacency& adjacency, Halo<D>& halo);

  // Bonds of the whole body at set-up; bonds of whole-body index set_up_bonds() or more were made at run time, in
  // the order they were created.
  std::size_t set_up_bonds() const { return set_up_bonds_; }
  // The first local bond made at run time: the bonds before it were set up (a migration keeps them first).
  std::size_t first_created(const Body<D>& body, const Halo<D>& halo) const;
  // Candidate pairs examined by the last find_freezing_pairs (within the freezing distance, no live bond).
  std::size_t candidates() const { return candidates_; }

  // The freezing probability of one step of dt (s) for a pair whose lower-id end has material m.
  double probability(std::size_t material, double dt) const;

 private:
  struct Law {
    bool on = false;
    double rate = 0.0;      // 1/s
    double distance = 1.0;  // over r_i + r_j
    std::uint64_t seed = 1;
  };
  struct Picked {
    std::int64_t gid_i, gid_j;  // gid_i < gid_j
    std::int32_t i, j;          // local indices
    std::int64_t like;          // the bond whose type and laws the new bond copies
    double rest_length;
    BondFrame<D> frame;
  };

  std::size_t create_distributed(Body<D>& body, const BondAdjacency& adjacency, Domain<D>& domain);

  bool enabled_ = false;
  bool distributed_ = false;
  bool per_bond_arrays_ = false;  // any rank's body has per-bond laws or strength factors
  std::size_t set_up_bonds_ = 0;
  std::size_t candidates_ = 0;
  std::vector<Law> law_of_material_;
  std::vector<Picked> picked_;
};

}  // namespace numfrac

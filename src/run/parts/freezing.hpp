// Freezing<D>: freezing at a distance ([materials.NAME.freezing], docs/models/melting-freezing.md). A pair of
// particles without a live bond whose centres are closer than the freezing distance f (r_i + r_j) gains a new
// bond in a step with probability P = 1 - exp(-lambda_f dt), drawn by Philox from (seed, the pair's global ids,
// step). The new bond is appended to the bond store after the step, stress-free at the geometry of the step
// (rest length |x_j - x_i|, reference frames from the current orientations), with the laws of a bond its lower-id
// end already has. Candidates are the contact list's pairs (no second neighbour search), taken in order of their
// global-id pair, so the created bonds and their indices do not depend on threads.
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
  // Throws InputError on several ranks (freezing at a distance runs on one rank).
  Freezing(const Scene& scene, const Body<D>& body, const Halo<D>& halo);

  // Whether any material freezes at a distance: the step runs this part only then.
  bool enabled() const { return enabled_; }

  // After the contact pass (its list is current at x_n): draws which candidate pairs freeze and records each new
  // bond's ends, rest length and frames at x_n.
  void find_freezing_pairs(const Body<D>& body, const BondAdjacency& adjacency, const ContactList<D>& list,
                           std::int64_t step, double dt);
  // After the step: appends the picked bonds to the body's bond store (every per-bond field). Returns how many.
  std::size_t create_picked(Body<D>& body);

  // Bonds at set-up; bonds [set_up_bonds(), size) were made at run time, in the order they were created.
  std::size_t set_up_bonds() const { return set_up_bonds_; }
  std::int64_t created(const Body<D>& body) const {
    return static_cast<std::int64_t>(body.bonds.size()) - static_cast<std::int64_t>(set_up_bonds_);
  }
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

  bool enabled_ = false;
  std::size_t set_up_bonds_ = 0;
  std::size_t candidates_ = 0;
  std::vector<Law> law_of_material_;
  std::vector<Picked> picked_;
};

}  // namespace numfrac

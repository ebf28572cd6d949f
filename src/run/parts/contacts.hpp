// Contacts<D>: frictional contacts between particles that are not bonded (or whose bond broke) and
// against rigid walls (docs/models/contacts.md). Off unless the scene's [contacts] enables it.
#pragma once

#include <cstdint>
#include <vector>

#include "kernels/contacts.hpp"
#include "partition/migration.hpp"
#include "physics/body.hpp"
#include "run/parts/halo.hpp"
#include "run/parts/part_state.hpp"
#include "run/phase_timers.hpp"
#include "scene/scene.hpp"

namespace numfrac {

template <int D>
class Contacts {
 public:
  // Throws InputError for a linear law without a stiffness on a body without bonds.
  Contacts(const Scene& scene, const Body<D>& body, const Halo<D>& halo);

  bool enabled() const { return enabled_; }
  const ContactLaw& law() const { return law_; }

  // Contact forces at the current state into work().force / torque: rebuilds the list (and on several ranks
  // the contact ghosts, growing the adjacency by their empty lists) when a particle moved more than skin/2.
  // bond_breaks: the bonds broken so far on this rank (the list takes the pairs of new breaks in).
  // rigid: the walls' and indenters' surfaces now (RigidBoundaries), whose contacts go to rigid_contacts().
  void evaluate(Body<D>& body, BondAdjacency& adjacency, std::int64_t bond_breaks, Halo<D>& halo, PhaseTimers& timers,
                const std::vector<RigidSurface<D>>& rigid, double dt);

  const ContactWork<D>& work() const { return work_; }
  // Of the last step: pairs and wall contacts touching, energy in their springs (whole body at measured steps).
  ContactSums& sums() { return sums_; }
  const ContactSums& sums() const { return sums_; }
  std::int64_t list_builds() const { return list_.builds; }
  std::size_t candidates() const { return list_.size(); }
  // Pairs of the list touching at the last step across a periodic face (end j read at an image).
  std::size_t touching_across_faces() const {
    std::size_t n = 0;
    for (std::size_t s = 0; s < list_.cells.size(); ++s) n += list_.touching[s] && list_.cells[s] != PeriodicCells{};
    return n;
  }
  double bytes() const;
  // The Verlet list as of the last evaluation (freezing at a distance takes its candidates from it).
  const ContactList<D>& list() const { return list_; }
  // New bonds were made between listed pairs: the next evaluation rebuilds the list (carrying the springs of the
  // pairs still unbonded), which leaves the newly bonded pairs out.
  void rebuild_list_next() { list_.position_at_build.clear(); }
  // pairs[a] += the pairs of the list with owned particle a as an end (a < n_owned).
  void count_pairs(std::size_t n_owned, std::vector<double>& pairs) const {
    for (std::size_t s = 0; s < list_.size(); ++s)
      for (const std::uint32_t a : {list_.i[s], list_.j[s]})
        if (a < n_owned) pairs[a] += 1.0;
  }

  // Per rigid boundary (walls, then indenters), the last step's contact terms (kernels/contacts.hpp).
  const std::vector<RigidContactOut<D>>& rigid_contacts() const { return rigid_out_; }
  // Per rigid boundary, each owned particle's contact springs with it after the last step (zero: not touching).
  const std::vector<ContactState<D>>& rigid_history(std::size_t b) const { return rigid_history_[b]; }
  // The largest overlap over the particle radius of any contact (pairs and rigid boundaries) since the start,
  // on this rank; the contact bound assumes 0.05 with the Hertz law (kHertzBoundOverlap).
  static constexpr double kHertzBoundOverlap = 0.05;
  double largest_overlap_ratio() const { return largest_overlap_ratio_; }

  // The largest omega^2 of a particle's stiffest contact: the smallest particle against a wall or squeezed
  // between neighbours, with the normal and tangential springs of D contacts in series; Hertz at an overlap of
  // 5 % of its radius (this rank's particles).
  double stiffest_omega2(const Particles<D>& p) const;

  // Migration: what travels with an owned particle (its springs with walls and indenters) and with a contact's ends
  // (its spring).
  std::size_t travelling_values() const;
  std::vector<double> pack_travelling(const Particles<D>& p);
  std::vector<ContactSpring<D>> touching_springs(const Particles<D>& p) const;
  void unpack_travelling(const Particles<D>& p, const std::vector<double>& values,
                         const std::vector<ContactSpring<D>>& springs);

  // Checkpoints: the list's build count and the largest overlap so far (over every rank: collective); the
  // springs go with pack_travelling and touching_springs, as in a migration.
  void save_state(PartStateOut& out, const Halo<D>& halo) const {
    out.put(list_.builds);
    out.put(halo.max(largest_overlap_ratio_));
  }
  void restore_state(PartStateIn& in) {
    in.get(list_.builds);
    in.get(largest_overlap_ratio_);
  }

 private:
  bool enabled_ = false;
  ContactLaw law_;
  double skin_ = 0.0;      // m
  double max_radius_ = 0;  // m, over the whole body
  ContactList<D> list_;
  PeriodicContacts<D> periodic_;  // a periodic body's image slots, as of the last list build
  ContactWork<D> work_;
  std::vector<std::vector<ContactState<D>>> rigid_history_;  // per rigid boundary, per owned particle
  std::vector<RigidContactOut<D>> rigid_out_;
  double largest_overlap_ratio_ = 0.0;
  ContactSums sums_;
};

}  // namespace numfrac

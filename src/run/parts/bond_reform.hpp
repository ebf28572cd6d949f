// BondReforming<D>: re-forms bonds stress-free at the geometry of a step, the one definition shared by the bond
// events that re-form a bond instead of removing it (Melting: a melted bond freezes; Plasticity: a yielded bond
// re-forms). A part picks bonds after the bond pass (pick: the new rest length and reference frames at x_n, the
// loads and energy at x_n), applies the picks after the step (reform) and books the energy they released once
// the ghosts carry v(t + dt/2) (book_pending), into its own ledger term.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "physics/beam.hpp"
#include "physics/body.hpp"
#include "run/parts/bond_pass.hpp"
#include "run/parts/bond_release.hpp"

namespace numfrac {

template <int D>
class BondReforming {
 public:
  // Bond k re-forms after this step: its new rest state is its length and frames at x_n (the state the pass
  // evaluated), so that it carries no load at x_n.
  void pick(const Body<D>& body, const BondPass<D>& pass, std::size_t k) {
    const Particles<D>& p = body.particles;
    const auto i = body.bonds.i[k], j = body.bonds.j[k];
    picked_.push_back({k, norm(p.position[j] - p.position[i]),
                       make_bond_frame(p.position[i], p.position[j], p.orientation[i], p.orientation[j]),
                       pass.load(body, k), pass.work().energy[k]});
  }
  // After the step: the picked bonds that are still alive (not broken by fracture in the same step) take their
  // new rest state. Returns how many of them this rank books (end i owned).
  std::int64_t reform(Body<D>& body) {
    Bonds<D>& b = body.bonds;
    std::int64_t booked = 0;
    for (const Picked& m : picked_) {
      if (!b.alive[m.bond]) continue;
      pending_.push_back({m.bond, m.load, m.energy});
      b.rest_length[m.bond] = m.rest_length;
      b.frame_index[m.bond] = b.share(m.frame);
      if (books_bond_here(body, m.bond)) ++booked;
    }
    picked_.clear();
    // Each re-form adds a frame; the table is made anew from the frames in use when it outgrows the bonds.
    if (b.frames.size() > 2 * b.size() + 4096) b.compact_frames();
    return booked;
  }
  // After the step, instead of reform: the picked bonds that are still alive break and are marked melted
  // (Body::bond_melted) until they refreeze; their energy is booked as a re-form's. Returns how many of them this
  // rank books (end i owned).
  std::int64_t melt_apart(Body<D>& body) {
    Bonds<D>& b = body.bonds;
    std::int64_t booked = 0;
    for (const Picked& m : picked_) {
      if (!b.alive[m.bond]) continue;
      pending_.push_back({m.bond, m.load, m.energy});
      b.alive[m.bond] = 0;
      body.bond_melted[m.bond] = 1;
      if (books_bond_here(body, m.bond)) ++booked;
    }
    picked_.clear();
    return booked;
  }
  // Adds the energy the re-formed bonds released (J, the bonds booked on this rank) to `term`, bond by bond: as
  // for a broken bond (bond_release.hpp), the new bond, stress-free at x_n, stores at x_n+1 what its own
  // half-step work takes, so a re-form releases what a break would.
  void book_pending(const Body<D>& body, double dt, double& term) {
    for (const Pending& m : pending_)
      if (books_bond_here(body, m.bond)) term += released_bond_energy(body, m.bond, m.load, m.energy, dt);
    pending_.clear();
  }

 private:
  struct Picked {
    std::size_t bond;
    double rest_length;
    BondFrame<D> frame;
    BondLoad<D> load;
    double energy;
  };
  std::vector<Picked> picked_;
  struct Pending {
    std::size_t bond;
    BondLoad<D> load;
    double energy;
  };
  std::vector<Pending> pending_;
};

}  // namespace numfrac

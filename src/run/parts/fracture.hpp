// Fracture<D>: bonds break by the elliptical criterion sigma^2/sigma0^2 + tau^2/tau0^2 >= 1, per bond or on the
// particle-averaged stress (docs/models/fracture.md). Every criterion sees the state of the step; the bonds it
// picks break together after the step, and the energy they release goes to the ledger.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "kernels/contacts.hpp"
#include "kernels/particle_stress.hpp"
#include "physics/body.hpp"
#include "run/parts/bond_pass.hpp"
#include "run/parts/halo.hpp"
#include "scene/scene.hpp"

namespace numfrac {

// One broken bond, for the event log.
struct BreakEvent {
  std::int64_t step = 0;
  double time = 0.0;  // s
  std::int64_t gid_i = 0, gid_j = 0;
  std::int64_t bond = 0;   // index of the bond in the whole body
  std::int64_t order = 0;  // the event's place within its step: the bond index, or the recording particle's gid
  Vec3 position{};         // m, bond midpoint
  bool tensile = true;     // the tensile term of the criterion dominated
  double normal_stress = 0.0, shear_stress = 0.0;  // Pa, at failure
};

template <int D>
class Fracture {
 public:
  Fracture(const Scene& scene, const Body<D>& body);

  // Whether any bond can break (strengths given): the step runs this part only then.
  bool enabled() const { return enabled_; }

  // After the bond pass: picks the bonds that fail at this state (step, time: for the events).
  void find_breaking_bonds(const Body<D>& body, const BondPass<D>& pass, Halo<D>& halo, std::int64_t step, double time);
  // After the step: breaks the picked bonds (the next force evaluation no longer sees them).
  void break_picked(Body<D>& body, const BondPass<D>& pass);
  bool picked_any() const { return !breaking_.empty(); }

  // Breaks bond k between steps (last_load, last_energy: its loads and energy at the last pass; null: the
  // pass's stored ones, or recomputed from the current positions where it keeps none).
  void break_bond(Body<D>& body, const BondPass<D>& pass, std::size_t k, const BondLoad<D>* last_load = nullptr,
                  const double* last_energy = nullptr);
  // Books the energy released by the bonds broken after the last step. It needs both ends' v(t + dt/2): called
  // once the ghosts carry it.
  void book_pending_breaks(const Body<D>& body, double dt);

  // Particle-averaged stress tensors (Pa) from the pass's loads (a stored pass of its own where it keeps none).
  const std::vector<StressTensor<D>>& particle_stresses(const Body<D>& body, const BondPass<D>& pass);

  double broken_energy() const { return broken_energy_; }             // J, on this rank
  void set_broken_energy(double energy) { broken_energy_ = energy; }  // a checkpoint's restore
  std::int64_t breaks() const { return bond_breaks_; }                // on this rank so far (the contacts' version)
  std::vector<BreakEvent> take_events() { return std::exchange(events_, {}); }

 private:
  void find_by_bond(const Body<D>& body, const BondPass<D>& pass, const Halo<D>& halo, std::int64_t step, double time);
  void find_by_particle(const Body<D>& body, const BondPass<D>& pass, Halo<D>& halo, std::int64_t step, double time);
  // order: the event's place within its step (the recording particle's global id); -1: the bond's index.
  void record_break(const Body<D>& body, const Halo<D>& halo, std::size_t k, const BondStress& stress,
                    const BondStrength& strength, std::int64_t step, double time, std::int64_t order = -1);
  void keep_breaking_loads(const Body<D>& body, const BondPass<D>& pass);

  bool enabled_ = false;
  FractureSpec::Criterion criterion_;
  std::vector<BondStrength> particle_strength_of_material_;  // sigma0, tau0 (particle-averaged criterion)
  std::vector<double> density_of_material_;                  // kg/m^3, for particle volumes
  std::vector<StressTensor<D>> particle_stress_;
  std::vector<std::int64_t> particle_pick_;  // per particle: the bond it gives up this step, or -1
  std::vector<std::uint8_t> breaks_now_;     // per bond, this step
  std::vector<std::size_t> breaking_;
  // Where the pass keeps no loads: the loads and energies of breaking_'s bonds from this step's pass (the
  // positions move before the breaks are applied).
  std::vector<BondLoad<D>> breaking_load_;
  std::vector<double> breaking_energy_;
  struct PendingBreak {
    std::size_t bond;
    BondLoad<D> load;
    double energy;  // J, at the step's start
  };
  std::vector<PendingBreak> pending_breaks_;  // broken after the last step; energy booked with fresh ghosts
  std::vector<BreakEvent> events_;
  double broken_energy_ = 0.0;
  std::int64_t bond_breaks_ = 0;
};

}  // namespace numfrac

// Simulation<D>: one body and the parts that advance it, one step at a time, in a fixed phase order. Each part
// does one job and owns its state (src/run/parts/); step() is the list of phases. The run loop (run_loop.hpp)
// drives it and does the I/O. docs/architecture.md, "The step", says how to add a part.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "partition/migration.hpp"
#include "partition/repartition.hpp"
#include "physics/body.hpp"
#include "run/parts/bond_pass.hpp"
#include "run/parts/boundaries.hpp"
#include "run/parts/calving.hpp"
#include "run/parts/contacts.hpp"
#include "run/parts/energy_ledger.hpp"
#include "run/parts/external_forces.hpp"
#include "run/parts/fracture.hpp"
#include "run/parts/freezing.hpp"
#include "run/parts/halo.hpp"
#include "run/parts/integrator.hpp"
#include "run/parts/melting.hpp"
#include "run/parts/plasticity.hpp"
#include "run/parts/probes.hpp"
#include "run/parts/rigid_boundaries.hpp"
#include "run/parts/step_bound.hpp"
#include "run/phase_timers.hpp"
#include "scene/scene.hpp"

namespace numfrac {

struct CheckpointAccess;  // src/run/checkpoint.cpp: reads and restores every part's state

template <int D>
class Simulation {
 public:
  Simulation(const Scene& scene, Body<D> body);
  // One rank's part of a distributed body (partition/domain.hpp: distribute_body made both).
  Simulation(const Scene& scene, Body<D> part, std::unique_ptr<Domain<D>> domain);
  // The parts hold references into the scene and the body: a Simulation stays where it was made.
  Simulation(const Simulation&) = delete;
  Simulation& operator=(const Simulation&) = delete;

  // One step: forces at t_n, then v(t_n + dt/2) and x(t_n + dt). With measure = true the ledger at t_n is
  // updated (step 0 is always measured). Throws UnstableError when a particle moves more than half its
  // radius in one step or the state becomes non-finite.
  void step(bool measure);

  // The bound at the current state. with_lanczos = false gives only the cheap Gershgorin bounds;
  // with_translation = false skips the rotations-held Lanczos bound (a second Lanczos run, only reported by
  // `numfrac check`). A distributed run takes the bound of the whole body (run/distributed.cpp).
  StepBound step_bound(bool with_lanczos = true, bool with_translation = true);
  // Fixes the step for the run (before the first step; the ledger assumes a constant dt).
  void set_dt(double dt);
  double dt() const { return dt_; }
  // The critical step the unstable message compares dt with (set by step_bound; a distributed run sets the
  // whole body's).
  void set_critical_step(double critical) { critical_step_ = critical; }

  std::int64_t step_index() const { return step_; }
  double time() const { return static_cast<double>(step_) * dt_; }
  const EnergyLedger& ledger() const { return ledger_; }
  const PhaseTimers& timers() const { return timers_; }
  PhaseTimers& timers() { return timers_; }

  Particles<D>& particles() { return body_.particles; }
  const Particles<D>& particles() const { return body_.particles; }
  const Bonds<D>& bonds() const { return body_.bonds; }
  const Body<D>& body() const { return body_; }
  const Boundaries<D>& boundaries() const { return boundaries_; }
  const Domain<D>* domain() const { return halo_.domain(); }

  // Live bonds and all bonds of the whole body (collective on a distributed body).
  std::size_t live_bonds() const;
  std::size_t total_bonds() const;
  std::size_t total_particles() const;

  // Bond forces and torques at the current state into particles().force/torque; returns the elastic
  // energy. Used by the step, the step bound and by tests that check forces directly.
  double compute_bond_forces(bool need_energy);
  BondLoads bond_loads() const { return bond_pass_.loads_mode(); }
  double bond_pass_buffer_bytes() const { return bond_pass_.buffer_bytes(body_); }

  // Fracture: breaks bond k between steps (the energy it releases goes to the ledger's broken_bonds); the
  // particle-averaged stress tensors (Pa) of the last bond evaluation; break events since the last call, in
  // bond order within a step.
  bool fracture_enabled() const { return fracture_.enabled(); }
  void break_bond(std::size_t k) { fracture_.break_bond(body_, bond_pass_, k); }
  const std::vector<StressTensor<D>>& compute_particle_stresses() {
    return fracture_.particle_stresses(body_, bond_pass_);
  }
  std::vector<BreakEvent> take_events() { return fracture_.take_events(); }

  // Melting and freezing of bonds ([materials.NAME.rheology], docs/models/melting-freezing.md): whether any
  // material has a rheology, and the bonds melted so far (collective: the whole body's count).
  bool melting_enabled() const { return melting_.enabled(); }
  std::int64_t bonds_melted() const;
  const Melting<D>& melting() const { return melting_; }

  // Plasticity ([materials.NAME.plasticity], docs/models/plasticity.md): whether any material yields, and the
  // bonds re-formed at yield so far (collective: the whole body's count).
  bool plasticity_enabled() const { return plasticity_.enabled(); }
  std::int64_t bonds_yielded() const;
  const Plasticity<D>& plasticity() const { return plasticity_; }

  // Freezing at a distance ([materials.NAME.freezing], docs/models/melting-freezing.md): whether any material
  // makes new bonds, and how many it made so far (bonds [freezing().set_up_bonds(), bonds().size())).
  bool freezing_enabled() const { return freezing_.enabled(); }
  std::int64_t bonds_frozen() const {
    return static_cast<std::int64_t>(total_bonds()) - static_cast<std::int64_t>(freezing_.set_up_bonds());
  }
  const Freezing<D>& freezing() const { return freezing_; }

  // A periodic body's mean stress over its cell (Pa, row-major; docs/models/periodic.md), from the bond loads
  // of the last force evaluation: sigma = -(1/V) sum over bonds of r (x) f_j (r = x_j - x_i, f_j the force on
  // end j; V the deformed cell's volume, in 2D its area times the thickness). Collective.
  StressTensor<D> cell_stress() const;

  bool contacts_enabled() const { return contacts_.enabled(); }
  const ContactLaw& contact_law() const { return contacts_.law(); }
  std::size_t contacts_touching() const { return contacts_.sums().touching; }
  std::int64_t contact_list_builds() const { return contacts_.list_builds(); }
  std::size_t contact_candidates() const { return contacts_.candidates(); }
  std::size_t contacts_touching_across_faces() const { return contacts_.touching_across_faces(); }
  double contact_bytes() const { return contacts_.bytes(); }
  // The walls and indenters (rigid boundaries, walls first, each in name order): the total contact force on
  // each (N) and its reference point (m) at the last measured step (every step when one has a mass).
  const RigidBoundaries<D>& rigid() const { return rigid_; }
  RigidBoundaries<D>& rigid() { return rigid_; }
  // Material m's damping rate (1/s) from the next step on (Integrator::set_damping; not checkpointed).
  void set_material_damping(std::size_t material, double g) { integrator_.set_damping(material, g); }
  // The contacts part (its law and the springs with each rigid boundary: run/parts/fretting.hpp reads them).
  const Contacts<D>& contacts() const { return contacts_; }
  const std::vector<Vec<D>>& wall_forces() const { return rigid_.forces(); }
  // Once a Hertz contact's overlap went beyond what the contact step bound assumes: a warning naming the
  // largest overlap seen so far and what step would cover it (empty until then; checked at measured steps).
  const std::string& contact_warning() const { return contact_warning_; }

  // Probes ([probes.NAME]): measured inside the step, at its start's state; the run loop takes the rows.
  Probes<D>& probes() { return probes_; }

  // Calving ([calving], docs/calving.md): icebergs detected every calving.every steps, after the step.
  Calving<D>& calving() { return calving_; }
  const Calving<D>& calving() const { return calving_; }

  // A state-dependent body force (before the first step): its force joins gravity and the loads, its work the
  // ledger's external work.
  void add_force_field(std::unique_ptr<ForceField<D>> field) { external_forces_.add(std::move(field)); }
  // The force fields (the scene's [ocean] and [bed] ones first) and their forces at the last step.
  const ExternalForces<D>& external_forces() const { return external_forces_; }

  // Distributed bodies, between steps (collective): moves each owned particle a to rank destination[a], with
  // its bonds, springs and wall contacts (partition/migration.hpp).
  void migrate(const std::vector<int>& destination);
  // The same with bonds this rank sends as if it held them (a checkpoint's bonds made at run time).
  void migrate(const std::vector<int>& destination, const std::vector<AddedBond>& added);
  // Freezing on several ranks (collective): every particle stays, the bonds made at run time reach both ends'
  // owners and the ghost plans and bond ranges are rebuilt.
  void migrate_in_place(const std::vector<AddedBond>& added = {});
  // Repartitions the current graph (live bonds, particle costs) with Zoltan over the ranks (no rank gathers
  // it) and migrates to it. Returns the number of particles that changed rank and the new edge cut.
  std::pair<std::int64_t, std::int64_t> repartition();
  // Distributed bodies: per owned particle, its modelled cost (partition/repartition.hpp, CostModel), and
  // what the last repartition found (its partitioner's time, the moved particles, cut, imbalance before and
  // after). The repartitioner is Zoltan's, run over the ranks' own parts of the live-bond graph.
  std::vector<double> particle_costs(const CostModel& model) const;
  void set_repartitioning(const RepartitionOptions& options, const CostModel& model) {
    repartition_options_ = options;
    cost_model_ = model;
  }
  const CostModel& cost_model() const { return cost_model_; }
  const RepartitionOutcome& last_repartition() const { return last_repartition_; }

 private:
  friend struct CheckpointAccess;
  void measure_ledger(const LeapfrogSums& s, double elastic);
  // A shearing periodic cell (docs/models/periodic.md): S = sum over the bonds to images across y of
  // -f_j,x n_y L_y (N m), the cell's generalized force on its shear strain, counted on end i's rank.
  double cell_shear_force() const;
  double energy_floor() const;
  std::vector<double> interleave_calving(const std::vector<double>& contact, std::size_t contact_values,
                                         std::size_t owned) const;
  std::vector<double> take_calving(const std::vector<double>& extras, std::size_t contact_values, std::size_t owned);

  // The parts (each its own file in src/run/parts/), in the order they are made.
  Scene scene_;
  Body<D> body_;
  Halo<D> halo_;
  BondPass<D> bond_pass_;
  Boundaries<D> boundaries_;
  Contacts<D> contacts_;
  RigidBoundaries<D> rigid_;
  Fracture<D> fracture_;
  Melting<D> melting_;
  Plasticity<D> plasticity_;
  Freezing<D> freezing_;
  ExternalForces<D> external_forces_;
  Integrator<D> integrator_;
  LedgerBook ledger_book_;
  Probes<D> probes_;
  Calving<D> calving_;

  EnergyLedger ledger_;
  PhaseTimers timers_;
  std::string contact_warning_;
  double largest_overlap_warned_ = 0.0;  // the overlap ratio contact_warning_ names
  // The shearing cell's work on the body, booked as external work like a prescribed motion's (J):
  // sum_k S_k (gamma_k+1 - gamma_k-1) / 2, and the start term 1/2 S_0 (gamma_0 - gamma_-1).
  double cell_work_sum_ = 0.0, cell_work_start_ = 0.0, cell_shear_force_ = 0.0;
  RepartitionOptions repartition_options_;
  CostModel cost_model_;
  RepartitionOutcome last_repartition_;
  double critical_step_ = 0.0;  // s, from the last step_bound(); 0 = not computed
  double dt_ = 0.0;
  std::int64_t step_ = 0;
};

}  // namespace numfrac

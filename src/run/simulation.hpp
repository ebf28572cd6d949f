// Simulation<D>: owns the body and advances it one step at a time in a fixed phase order (ARCHITECTURE.md
// section 3). The run loop (run_loop.hpp) drives it and does the I/O.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "integrate/leapfrog.hpp"
#include "kernels/contacts.hpp"
#include "kernels/bond_forces.hpp"
#include "partition/domain.hpp"
#include "scene/builder.hpp"
#include "scene/scene.hpp"

namespace numfrac {

// Energy ledger at time t_n (J). Closes when kinetic + elastic + damping_dissipated - external_work equals
// initial_total.
struct EnergyLedger {
  std::int64_t step = 0;
  double time = 0.0;
  double kinetic_translation = 0.0;  // leapfrog kinetic energy 1/2 m v(t-dt/2).v(t+dt/2)
  double kinetic_rotation = 0.0;
  double elastic = 0.0;
  double damping_dissipated = 0.0;
  double external_work = 0.0;  // work of gravity, applied loads and boundary reactions
  double broken_bonds = 0.0;   // elastic energy released by broken bonds (docs/models/fracture.md, Energy)
  double contact_work = 0.0;   // work of contact forces (particles and walls) on the particles; <= 0 when dissipative
  double contact_elastic = 0.0;  // stored in the contact springs now (information: part of -contact_work)
  double initial_total = 0.0;
  // Round-off scale: the elastic energy of every bond at strain 1e-9. A ledger whose terms are all below it
  // (a body at rest) reports a relative imbalance against this instead of against round-off.
  double energy_floor = 0.0;

  double kinetic() const { return kinetic_translation + kinetic_rotation; }
  double imbalance() const {
    return kinetic() + elastic + damping_dissipated + broken_bonds - external_work - contact_work - initial_total;
  }
  // |imbalance| over the largest magnitude in the ledger (at least energy_floor).
  double relative_imbalance() const;
};

// Critical time steps (s): 2 / omega_max.
struct StepBound {
  double gershgorin = 0.0;              // safe upper bound of omega_max (block Gershgorin), all modes
  double gershgorin_translation = 0.0;  // translational rows only
  double gershgorin_rotation = 0.0;     // rotational rows only
  double lanczos = 0.0;                 // sharp: Lanczos on the linearised operator, all modes
  double lanczos_translation = 0.0;     // sharp, with rotations held (0: not asked for)
  int lanczos_iterations = 0;           // of both Lanczos runs: one bond pass each, plus two per run (at rest, restore)
  double contact = std::numeric_limits<double>::infinity();  // s, 2/omega of the stiffest contact (contacts on)
};

// halo: waiting for ghost messages that the interior bonds did not hide; reduce: the collective sums of the
// ledger and the stability guard; migrate: repartitions (all three zero on one rank).
enum class Phase : int { bonds, contacts, fracture, integrate, halo, reduce, migrate, diagnostics, output, count };
inline const char* phase_name(Phase p) {
  static const char* names[] = {"bonds",  "contacts", "fracture",    "integrate", "halo",
                                "reduce", "migrate",  "diagnostics", "output"};
  return names[static_cast<int>(p)];
}

struct PhaseTimers {
  std::array<double, static_cast<int>(Phase::count)> seconds{};
  double& operator[](Phase p) { return seconds[static_cast<int>(p)]; }
  double operator[](Phase p) const { return seconds[static_cast<int>(p)]; }
};

// Adds the wall time of its scope to one phase.
class ScopedPhase {
 public:
  ScopedPhase(PhaseTimers& t, Phase p) : timers_(t), phase_(p), start_(std::chrono::steady_clock::now()) {}
  ~ScopedPhase() {
    timers_[phase_] += std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

 private:
  PhaseTimers& timers_;
  Phase phase_;
  std::chrono::steady_clock::time_point start_;
};

// One broken bond, for the event log.
struct BreakEvent {
  std::int64_t step = 0;
  double time = 0.0;  // s
  std::int64_t gid_i = 0, gid_j = 0;
  std::int64_t bond = 0;   // index of the bond in the whole body
  std::int64_t order = 0;  // the event's place within its step: the bond index, or the recording particle's gid
  Vec3 position{};  // m, bond midpoint
  bool tensile = true;  // the tensile term of the criterion dominated
  double normal_stress = 0.0, shear_stress = 0.0;  // Pa, at failure
};

template <int D>
class Simulation {
 public:
  Simulation(const Scene& scene, Body<D> body);
  // One rank's part of a distributed body (partition/domain.hpp: distribute_body made both).
  Simulation(const Scene& scene, Body<D> part, std::unique_ptr<Domain<D>> domain);

  // The bound at the current state. with_lanczos = false gives only the cheap Gershgorin bounds;
  // with_translation = false skips the rotations-held Lanczos bound (a second Lanczos run, only reported by
  // `numfrac check`). One rank only: a distributed run takes the bound of the whole body (run_loop.cpp).
  StepBound step_bound(bool with_lanczos = true, bool with_translation = true);
  // Fixes the step for the run (before the first step; the ledger assumes a constant dt).
  void set_dt(double dt);
  double dt() const { return dt_; }
  // The critical step the unstable message compares dt with (set by step_bound; a distributed run sets the
  // whole body's).
  void set_critical_step(double critical);

  // One step: forces at t_n, then v(t_n + dt/2) and x(t_n + dt). With measure = true the ledger at t_n is
  // updated (step 0 is always measured). Throws UnstableError when a particle moves more than half its
  // radius in one step or the state becomes non-finite.
  void step(bool measure);

  std::int64_t step_index() const { return step_; }
  double time() const { return static_cast<double>(step_) * dt_; }
  const EnergyLedger& ledger() const { return ledger_; }
  const PhaseTimers& timers() const { return timers_; }
  PhaseTimers& timers() { return timers_; }

  Particles<D>& particles() { return body_.particles; }
  const Particles<D>& particles() const { return body_.particles; }
  const Bonds<D>& bonds() const { return body_.bonds; }
  const Body<D>& body() const { return body_; }
  // Particle-averaged stress tensors (Pa) from the last bond evaluation (a step or compute_bond_forces).
  const std::vector<StressTensor<D>>& compute_particle_stresses();
  // Distributed bodies, between steps (collective): moves each owned particle a to rank destination[a], with
  // its bonds, springs and wall contacts (partition/migration.hpp).
  void migrate(const std::vector<int>& destination);
  // Cuts the current graph (live bonds) anew with METIS on rank 0 and migrates to it. Returns the number of
  // particles that changed rank and the new edge cut.
  std::pair<std::int64_t, std::int64_t> repartition();

  // Live bonds and all bonds of the whole body (collective on a distributed body).
  std::size_t live_bonds() const;
  std::size_t total_bonds() const;
  std::size_t total_particles() const;
  const Domain<D>* domain() const { return domain_.get(); }

  // Bond forces and torques at the current state into particles().force/torque; returns the elastic
  // energy. Used by the step and by tests that check forces directly.
  double compute_bond_forces(bool need_energy);

  // Breaks bond k between steps; the energy it releases goes to the ledger's broken_bonds.
  void break_bond(std::size_t k) { break_bond(k, nullptr, nullptr); }
  BondLoads bond_loads() const { return bond_loads_; }
  // Bytes the bond pass holds besides the per-bond results: the streamed pass's rings (one per thread,
  // bounded by the whole owned range's window), else 0.
  double bond_pass_buffer_bytes() const;
  bool fracture_enabled() const { return fracture_enabled_; }
  // Break events since the last call, in bond order within a step.
  std::vector<BreakEvent> take_events() { return std::exchange(events_, {}); }

  bool contacts_enabled() const { return contacts_enabled_; }
  const ContactLaw& contact_law() const { return contact_law_; }
  std::size_t contacts_touching() const { return contact_sums_.touching; }
  std::int64_t contact_list_builds() const { return contact_list_.builds; }
  std::size_t contact_candidates() const { return contact_list_.size(); }
  // Bytes the contact list and the contact work hold now (the memory report).
  double contact_bytes() const;
  // Total contact force on each wall (scene order) at the last step, N.
  const std::vector<Vec<D>>& wall_forces() const { return wall_force_; }
  // Wall w's plane point at time t (it moves at its constant velocity).
  Vec<D> wall_point(std::size_t w, double t) const { return walls_[w].point + t * walls_[w].velocity; }

 private:
  void update_prescribed_velocities(double t_mid);
  void find_breaking_bonds();
  void find_breaking_bonds_by_particle();
  double bond_failure_measure(std::size_t k) const;  // 0 for broken or unbreakable bonds
  // order: the event's place within its step (the recording particle's global id, particle criterion); -1: the
  // bond's index.
  void record_break(std::size_t k, const BondStress& stress, const BondStrength& strength, std::int64_t order = -1);
  void book_pending_breaks();
  void evaluate_bond_block(const BondTypeRange& block);
  BondPassOptions bond_pass_options() const;
  // Bond k's loads from the last pass: stored, or recomputed from the current positions (the same bits
  // while the positions are those the pass saw).
  BondLoad<D> bond_load(std::size_t k) const;
  void keep_breaking_loads();
  // last_load, last_energy: the bond's loads and energy at the last pass (null: work_'s stored ones, or, where
  // the pass keeps none, recomputed from the current positions: after a step those are x(t + dt), so a
  // public break_bond there books a slightly different energy than in the stored mode; step() always passes
  // both).
  void break_bond(std::size_t k, const BondLoad<D>* last_load, const double* last_energy);
  bool counts_here(std::size_t k) const { return static_cast<std::size_t>(body_.bonds.i[k]) < body_.particles.n_owned; }
  void initialise();
  void build_local_structures();
  void assign_motion_rules();
  void rebuild_contact_ghosts();
  [[noreturn]] void throw_unstable(const LeapfrogSums& s, double worst, int worst_rank);
  void setup_contacts();
  void compute_contact_forces();
  double gershgorin_omega2(bool translation, bool rotation) const;
  double lanczos_omega2(bool rotations, int* iterations);

  Scene scene_;
  Body<D> body_;
  std::unique_ptr<Domain<D>> domain_;  // null on one rank
  std::vector<BondTypeRange> interior_ranges_, boundary_ranges_;  // distributed: bonds without / with a ghost end
  struct PendingBreak {
    std::size_t bond;
    BondLoad<D> load;
    double energy;  // J, at the step's start
  };
  std::vector<PendingBreak> pending_breaks_;  // broken after the last step; energy booked with fresh ghosts
  double max_radius_ = 0.0;  // m, over the whole body
  BondAdjacency adjacency_;
  BondWork<D> work_;
  std::vector<BondTypeRange> type_ranges_;
  std::vector<double> damping_of_material_;
  std::vector<double> density_of_material_;  // kg/m^3, for particle volumes
  std::vector<std::uint8_t> motion_rule_;       // per particle: kFreeParticle or index into the two below
  std::vector<std::size_t> prescribed_group_;   // index into scene_.groups
  std::vector<Vec<D>> prescribed_velocity_;
  std::vector<AppliedForce<D>> applied_;
  bool fracture_enabled_ = false;
  BondLoads bond_loads_ = BondLoads::stored;
  std::vector<std::uint8_t> breaks_now_;  // per bond, this step
  std::vector<BondStrength> particle_strength_of_material_;  // sigma0, tau0 (particle-averaged criterion)
  std::vector<StressTensor<D>> particle_stress_;
  std::vector<std::int64_t> particle_pick_;  // per particle: the bond it gives up this step, or -1
  std::vector<std::size_t> breaking_;
  // bonding.loads = "streamed": the loads of breaking_'s bonds from this step's pass (the positions move
  // before the breaks are applied, and the pass kept no loads).
  std::vector<BondLoad<D>> breaking_load_;
  std::vector<double> breaking_energy_;  // with breaking_load_: the energies the non-stored passes do not keep
  bool bond_pass_done_ = false;          // a bond pass has run (break_bond: book the break as pending)
  std::vector<BreakEvent> events_;
  double broken_energy_ = 0.0;
  std::int64_t bond_breaks_ = 0;  // bonds broken on this rank so far (the contacts' bond_alive version)
  bool contacts_enabled_ = false;
  ContactLaw contact_law_;
  double contact_skin_ = 0.0;  // m
  ContactList<D> contact_list_;
  ContactWork<D> contact_work_;
  std::vector<Wall<D>> walls_;
  std::vector<Vec<D>> wall_force_;
  ContactSums contact_sums_;  // of the last step: pairs and wall contacts (whole body, at measured steps)
  double contact_sum_ = 0.0, contact_start_ = 0.0;
  double critical_step_ = 0.0;  // s, from the last step_bound(); 0 = not computed
  double dt_ = 0.0;
  std::int64_t step_ = 0;
  // Ledger accumulators: sums of dt * power, and the start corrections (see leapfrog.hpp).
  double damping_sum_ = 0.0, external_sum_ = 0.0;
  double damping_start_ = 0.0, external_start_ = 0.0;
  EnergyLedger ledger_;
  PhaseTimers timers_;
};

}  // namespace numfrac

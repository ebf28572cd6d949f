// The energy ledger: what it reports (EnergyLedger) and the running sums that close it (LedgerBook).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "integrate/leapfrog.hpp"
#include "run/parts/part_state.hpp"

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
  double external_work = 0.0;    // work of gravity, applied loads and boundary reactions
  double broken_bonds = 0.0;     // elastic energy released by broken bonds (docs/models/fracture.md, Energy)
  double melted_energy = 0.0;    // elastic energy released by melted bonds (docs/models/melting-freezing.md)
  double plastic_work = 0.0;     // elastic energy released by bonds re-formed at yield (docs/models/plasticity.md)
  double contact_work = 0.0;     // work of contact forces (particles and walls) on the particles; <= 0 when dissipative
  double contact_elastic = 0.0;  // stored in the contact springs now (information: part of -contact_work)
  double initial_total = 0.0;
  // Each force field's work (J, in the order of field_names: water_pressure, drag, basal_friction): parts of
  // external_work, for information. Empty without force fields.
  std::vector<std::string> field_names;
  std::vector<double> field_work;
  // Round-off scale: the elastic energy of every bond at strain 1e-9. A ledger whose terms are all below it
  // (a body at rest) reports a relative imbalance against this instead of against round-off.
  double energy_floor = 0.0;

  double kinetic() const { return kinetic_translation + kinetic_rotation; }
  double imbalance() const {
    return kinetic() + elastic + damping_dissipated + broken_bonds + melted_energy + plastic_work - external_work -
           contact_work - initial_total;
  }
  // |imbalance| over the largest magnitude in the ledger (at least energy_floor).
  double relative_imbalance() const;

  // Checkpoints: every value, with the works of the scene's `fields` force fields (zero before the first
  // measuring step); the field names come from the scene again.
  void save_state(PartStateOut& out, std::size_t fields) const {
    for (const double v : {kinetic_translation, kinetic_rotation, elastic, damping_dissipated, external_work,
                           broken_bonds, melted_energy, contact_work, contact_elastic, initial_total, energy_floor})
      out.put(v);
    out.put(step);
    out.put(time);
    for (std::size_t f = 0; f < fields; ++f) out.put(f < field_work.size() ? field_work[f] : 0.0);
    out.put(plastic_work);
  }
  void restore_state(PartStateIn& in, std::size_t fields) {
    for (double* v : {&kinetic_translation, &kinetic_rotation, &elastic, &damping_dissipated, &external_work,
                      &broken_bonds, &melted_energy, &contact_work, &contact_elastic, &initial_total, &energy_floor})
      in.get(*v);
    in.get(step);
    in.get(time);
    field_work.assign(fields, 0.0);
    for (double& w : field_work) in.get(w);
    in.get(plastic_work);
  }
};

// One measured step's terms on this rank, before the sum over ranks. Each is a sum over particles (or bonds,
// counted on the rank of end i); `terms` names their order in the one collective sum.
struct LedgerTerms {
  double kinetic_translation = 0.0, kinetic_rotation = 0.0, elastic = 0.0, damping_dissipated = 0.0,
         external_work = 0.0, broken_bonds = 0.0, contact_work = 0.0, contact_elastic = 0.0, contacts_touching = 0.0,
         melted_energy = 0.0, plastic_work = 0.0;
  static constexpr std::array terms = {
      &LedgerTerms::kinetic_translation, &LedgerTerms::kinetic_rotation, &LedgerTerms::elastic,
      &LedgerTerms::damping_dissipated,  &LedgerTerms::external_work,    &LedgerTerms::broken_bonds,
      &LedgerTerms::contact_work,        &LedgerTerms::contact_elastic,  &LedgerTerms::contacts_touching,
      &LedgerTerms::melted_energy,       &LedgerTerms::plastic_work};
  std::vector<double> packed() const {
    std::vector<double> v;
    for (const auto member : terms) v.push_back(this->*member);
    return v;
  }
  void unpack(const std::vector<double>& v) {
    for (std::size_t k = 0; k < terms.size(); ++k) this->*terms[k] = v[k];
  }
};

// The ledger's running sums of dt * power for every non-conservative force, and the start corrections
// (integrate/leapfrog.hpp gives the identity they close).
class LedgerBook {
 public:
  // Every step, after the integrator.
  void book(const LeapfrogSums& s, double dt, bool first_step) {
    damping_sum_ += dt * s.damping_power;
    external_sum_ += dt * s.external_power;
    contact_sum_ += dt * s.contact_power;
    if (first_step) {
      damping_start_ = dt * s.damping_power - s.damping_correction;
      external_start_ = dt * s.external_power - s.external_correction;
      contact_start_ = dt * s.contact_power - s.contact_correction;
    }
  }
  // This rank's terms at a measured step.
  LedgerTerms terms(const LeapfrogSums& s, double elastic, double broken_energy, double contact_elastic,
                    std::size_t contacts_touching, double melted_energy = 0.0, double plastic_work = 0.0) const {
    LedgerTerms t;
    t.kinetic_translation = s.kinetic_translation;
    t.kinetic_rotation = s.kinetic_rotation;
    t.elastic = elastic;
    t.damping_dissipated = damping_sum_ - s.damping_correction - damping_start_;
    t.external_work = external_sum_ - s.external_correction - external_start_;
    t.broken_bonds = broken_energy;
    t.contact_work = contact_sum_ - s.contact_correction - contact_start_;
    t.contact_elastic = contact_elastic;
    t.contacts_touching = static_cast<double>(contacts_touching);
    t.melted_energy = melted_energy;
    t.plastic_work = plastic_work;
    return t;
  }
  // The ledger from the whole body's terms.
  void record(EnergyLedger& ledger, const LedgerTerms& t, std::int64_t step, double time) const {
    ledger.step = step;
    ledger.time = time;
    ledger.kinetic_translation = t.kinetic_translation;
    ledger.kinetic_rotation = t.kinetic_rotation;
    ledger.elastic = t.elastic;
    ledger.damping_dissipated = t.damping_dissipated;
    ledger.external_work = t.external_work;
    ledger.broken_bonds = t.broken_bonds;
    ledger.contact_work = t.contact_work;
    ledger.contact_elastic = t.contact_elastic;
    ledger.melted_energy = t.melted_energy;
    ledger.plastic_work = t.plastic_work;
    if (step == 0) ledger.initial_total = ledger.kinetic() + ledger.elastic;
  }

  // Checkpoints: this rank's running sums.
  void save_state(PartStateOut& out) const { state_fields(*this, out); }
  void restore_state(PartStateIn& in) { state_fields(*this, in); }

 private:
  template <class Self, class State>
  static void state_fields(Self& self, State& state) {
    for (auto* v : {&self.damping_sum_, &self.external_sum_, &self.contact_sum_, &self.damping_start_,
                    &self.external_start_, &self.contact_start_})
      state.field(*v);
  }
  double damping_sum_ = 0.0, external_sum_ = 0.0, contact_sum_ = 0.0;
  double damping_start_ = 0.0, external_start_ = 0.0, contact_start_ = 0.0;
};

}  // namespace numfrac

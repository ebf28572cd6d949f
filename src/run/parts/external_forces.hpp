// ExternalForces<D>: body forces that depend on the state (buoyancy, water pressure, drag, basal friction, ...),
// each a ForceField. The step evaluates them once, before the integrator, into one per-particle force that the
// integrator adds to gravity and the applied loads; the ledger books their work as external work, and this part
// books each field's own share of it (EnergyLedger::field_work). A scene without force fields allocates nothing
// and the integrator reads no array: the results keep their bits.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "kernels/reduce.hpp"
#include "model/particles.hpp"
#include "run/parts/bond_pass.hpp"
#include "run/parts/halo.hpp"
#include "run/parts/part_state.hpp"
#include "scene/scene.hpp"

namespace numfrac {

template <int D>
class ForceField {
 public:
  virtual ~ForceField() = default;
  virtual const char* name() const = 0;
  // Adds this field's force (N) on every owned particle at the current state and time t (s) into force[a].
  virtual void add(const Particles<D>& p, double t, std::vector<Vec<D>>& force) const = 0;
  // An implicit drag along a surface (basal friction): instead of add(), per owned particle its coefficient
  // (N s/m, 0: none) and unit normal into c and n; the integrator makes the force (LeapfrogInputs::drag_force).
  virtual bool implicit_drag() const { return false; }
  virtual void drag(const Particles<D>&, std::vector<double>& c, std::vector<Vec<D>>& n) const {
    c.clear();
    n.clear();
  }
};

template <int D>
class ExternalForces {
 public:
  // The scene's force fields ([ocean], [bed]: run/parts/ocean_forces.hpp); halo: their set-up's sums over ranks
  // (null: one rank).
  ExternalForces(const Scene& scene, const Body<D>& body, const BondPass<D>& bonds, const Halo<D>* halo = nullptr);

  void add(std::unique_ptr<ForceField<D>> field) {
    fields_.push_back(std::move(field));
    field_force_.emplace_back();
    work_.push_back({});
  }
  bool active() const { return !fields_.empty(); }
  std::size_t size() const { return fields_.size(); }
  const char* name(std::size_t f) const { return fields_[f]->name(); }
  // The sum of the fields on every owned particle at time t, each field's force kept for its work.
  void evaluate(const Particles<D>& p, double t) {
    force_.assign(p.n_owned, Vec<D>{});
    for (std::size_t f = 0; f < fields_.size(); ++f) {
      field_force_[f].assign(p.n_owned, Vec<D>{});
      if (fields_[f]->implicit_drag()) {
        // Its force is the integrator's, known after the step: its power at t - dt/2 is taken then.
        drag_field_ = f;
        fields_[f]->drag(p, drag_coefficient_, drag_normal_);
        velocity_old_.assign(p.velocity.begin(), p.velocity.begin() + static_cast<std::ptrdiff_t>(p.n_owned));
        continue;
      }
      fields_[f]->add(p, t, field_force_[f]);
      for (std::size_t a = 0; a < p.n_owned; ++a) force_[a] += field_force_[f][a];
      work_[f].power_old = power(p, field_force_[f]);
    }
  }
  // The implicit drag's inputs and its force's output for the integrator (null: no such field).
  const std::vector<double>* drag_coefficient() const { return has_drag() ? &drag_coefficient_ : nullptr; }
  const std::vector<Vec<D>>* drag_normal() const { return has_drag() ? &drag_normal_ : nullptr; }
  std::vector<Vec<D>>* drag_force() { return has_drag() ? &field_force_[drag_field_] : nullptr; }
  // After the integrator (velocities at t + dt/2): each field's work, booked as the ledger books the external
  // work (integrate/leapfrog.hpp): sum_k dt F_k.vbar_k - 1/2 dt F_n.v(t_n + dt/2) - 1/2 dt F_0.v(-dt/2).
  void book(const Particles<D>& p, double dt, bool first_step) {
    for (std::size_t f = 0; f < fields_.size(); ++f) {
      Work& w = work_[f];
      if (f == drag_field_) w.power_old = power_at(p.n_owned, field_force_[f], velocity_old_);
      w.power_new = power(p, field_force_[f]);
      w.sum += 0.5 * dt * (w.power_old + w.power_new);
      if (first_step) w.start = 0.5 * dt * w.power_old;
    }
  }
  // This rank's share of each field's work (J) at the step just booked; the caller sums it over ranks.
  std::vector<double> works(double dt) const {
    std::vector<double> out;
    for (const Work& w : work_) out.push_back(w.sum - 0.5 * dt * w.power_new - w.start);
    return out;
  }
  // Checkpoints: this rank's running sums of each field's work (the powers are evaluated again before use).
  void save_state(PartStateOut& out) const { state_fields(*this, out); }
  void restore_state(PartStateIn& in) { state_fields(*this, in); }
  // Per owned particle (N), or null without fields.
  const std::vector<Vec<D>>* force() const { return active() ? &force_ : nullptr; }
  // Field f's own force on every owned particle at the last evaluation (N).
  const std::vector<Vec<D>>& field_force(std::size_t f) const { return field_force_[f]; }

 private:
  struct Work {
    double power_old = 0.0, power_new = 0.0, sum = 0.0, start = 0.0;
  };
  template <class Self, class State>
  static void state_fields(Self& self, State& state) {
    for (auto& w : self.work_) {
      state.field(w.sum);
      state.field(w.start);
    }
  }
  static double power(const Particles<D>& p, const std::vector<Vec<D>>& f) {
    return power_at(p.n_owned, f, p.velocity);
  }
  static double power_at(std::size_t n, const std::vector<Vec<D>>& f, const std::vector<Vec<D>>& v) {
    return deterministic_sum<1>(n, [&](std::size_t a, std::array<double, 1>& acc) { acc[0] += dot(f[a], v[a]); })[0];
  }
  bool has_drag() const { return drag_field_ < fields_.size(); }
  std::vector<std::unique_ptr<ForceField<D>>> fields_;
  std::vector<Vec<D>> force_;
  std::vector<std::vector<Vec<D>>> field_force_;
  std::vector<Work> work_;
  std::size_t drag_field_ = static_cast<std::size_t>(-1);  // the implicit drag's field (none: -1)
  std::vector<double> drag_coefficient_;
  std::vector<Vec<D>> drag_normal_, velocity_old_;
};

}  // namespace numfrac

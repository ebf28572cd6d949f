// [gravity_ramp] (docs/models/gravity-ramp.md): gravity and the sea's pressure rise from zero to full over a
// settling time, r(t) = (1 - cos(pi t / T)) / 2 for t < T and 1 after, as force fields of ExternalForces:
// GravityRampField adds -(1 - r(t)) m g to every particle (with gravity itself, r(t) m g), and RampedField scales
// another field (the water pressure) by r(t). A body built unstressed then settles under a load that grows
// smoothly instead of one applied in a single step, whose dynamic overshoot doubles the stress it leaves.
#pragma once

#include <cmath>
#include <memory>
#include <vector>

#include "run/parts/external_forces.hpp"

namespace numfrac {

// The ramp's factor at time t (s) for a ramp over `time` (s): 0 at t = 0, 1 from t = time on, smooth between.
inline double gravity_ramp_factor(double t, double time) {
  if (t >= time) return 1.0;
  if (t <= 0.0) return 0.0;
  return 0.5 * (1.0 - std::cos(M_PI * t / time));
}

template <int D>
class GravityRampField final : public ForceField<D> {
 public:
  GravityRampField(const Vec<D>& gravity, double time) : gravity_(gravity), time_(time) {}
  const char* name() const override { return "gravity_ramp"; }
  void add(const Particles<D>& p, double t, std::vector<Vec<D>>& force) const override {
    const double withheld = 1.0 - gravity_ramp_factor(t, time_);
    if (withheld == 0.0) return;
    for (std::size_t a = 0; a < p.n_owned; ++a) force[a] -= (withheld * p.mass[a]) * gravity_;
  }

 private:
  Vec<D> gravity_;  // m/s^2
  double time_;     // s
};

// Another field scaled by the ramp's factor (the sea's hydrostatic pressure, which is proportional to g).
template <int D>
class RampedField final : public ForceField<D> {
 public:
  RampedField(std::unique_ptr<ForceField<D>> field, double time) : field_(std::move(field)), time_(time) {}
  const char* name() const override { return field_->name(); }
  void add(const Particles<D>& p, double t, std::vector<Vec<D>>& force) const override {
    const double factor = gravity_ramp_factor(t, time_);
    if (factor == 1.0) return field_->add(p, t, force);
    scratch_.assign(p.n_owned, Vec<D>{});
    field_->add(p, t, scratch_);
    for (std::size_t a = 0; a < p.n_owned; ++a) force[a] += factor * scratch_[a];
  }

 private:
  std::unique_ptr<ForceField<D>> field_;
  double time_;                          // s
  mutable std::vector<Vec<D>> scratch_;  // the field's own force before scaling, N
};

}  // namespace numfrac

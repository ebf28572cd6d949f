// ExternalForces<D>: body forces that depend on the state (buoyancy, water pressure, drag, basal friction, ...),
// each a ForceField. The step evaluates them once, before the integrator, into one per-particle force that the
// integrator adds to gravity and the applied loads; the ledger books their work as external work. A scene
// without force fields allocates nothing and the integrator reads no array: the results keep their bits.
#pragma once

#include <memory>
#include <vector>

#include "model/particles.hpp"
#include "scene/scene.hpp"

namespace numfrac {

template <int D>
class ForceField {
 public:
  virtual ~ForceField() = default;
  virtual const char* name() const = 0;
  // Adds this field's force (N) on every owned particle at the current state and time t (s) into force[a].
  virtual void add(const Particles<D>& p, double t, std::vector<Vec<D>>& force) const = 0;
};

template <int D>
class ExternalForces {
 public:
  // The scene's force fields. No scene key makes one yet; the ocean and bed forces are the first.
  explicit ExternalForces(const Scene& scene);

  void add(std::unique_ptr<ForceField<D>> field) { fields_.push_back(std::move(field)); }
  bool active() const { return !fields_.empty(); }
  // The sum of the fields on every owned particle at time t.
  void evaluate(const Particles<D>& p, double t) {
    force_.assign(p.n_owned, Vec<D>{});
    for (const auto& field : fields_) field->add(p, t, force_);
  }
  // Per owned particle (N), or null without fields.
  const std::vector<Vec<D>>* force() const { return active() ? &force_ : nullptr; }

 private:
  std::vector<std::unique_ptr<ForceField<D>>> fields_;
  std::vector<Vec<D>> force_;
};

template <int D>
ExternalForces<D>::ExternalForces(const Scene&) {}

}  // namespace numfrac

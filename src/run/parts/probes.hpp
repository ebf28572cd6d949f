// Probes<D>: measurements over regions of the body ([probes.NAME], docs/scene-file.md), one row of probes.csv
// per measuring step: the mean displacement, velocity and rotation of the region's particles, the mean of their
// particle stresses (kernels/particle_stress.hpp), and the force carried across a plane by the region's bonds.
// Every sum is a reproducible sum over ranks (partition/reproducible_sum.hpp), so the rows are the same bits on
// any ranks x threads. A scene without probes measures nothing; the step asks due(), one comparison.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "physics/body.hpp"
#include "run/parts/bond_pass.hpp"
#include "run/parts/halo.hpp"
#include "scene/scene.hpp"

namespace numfrac {

template <int D>
class Probes {
 public:
  Probes(const Scene& scene, const Body<D>& body);

  bool any() const { return !probes_.empty(); }
  // The interval of the probes without `every` (the run's diagnostics interval), before the first step.
  void set_default_every(std::int64_t every);
  // The run's last step: every probe measures there too, so that probes.csv ends with the final state's row
  // whatever the intervals (-1: none).
  void set_last_step(std::int64_t step) { last_step_ = step; }
  // Whether some probe measures at this step.
  bool due(std::int64_t step) const { return any() && (step == last_step_ || due_any(step)); }
  // The state at the step's start: positions x(t), velocities v(t - dt/2), the bond pass's loads at x(t).
  // Collective. Appends one row (step, time, then every probe's columns; NaN for a probe not due).
  void measure(const Body<D>& body, const BondPass<D>& pass, const Halo<D>& halo, std::int64_t step, double time);

  // probes.csv's header: step, time, then NAME.quantity_component per probe (docs/scene-file.md, Probes).
  std::vector<std::string> columns() const;
  std::vector<std::vector<double>> take_rows();

 private:
  bool due_any(std::int64_t step) const;
  std::size_t values_per_probe(const ProbeSpec& probe) const;

  std::vector<ProbeSpec> probes_;
  std::vector<std::int64_t> every_;
  std::int64_t last_step_ = -1;
  std::vector<double> density_of_material_;  // kg/m^3, for the particle volumes
  double volume_factor_ = 1.0;               // particle stress volumes (kernels/particle_stress.hpp)
  double tolerance_ = 0.0;                   // m, regions are grown by this (as groups are)
  std::vector<std::vector<double>> rows_;
};

}  // namespace numfrac

// Integrator<D>: the damped central-difference (leapfrog) step of every owned particle under the bond,
// contact and external forces, and the stability guard (integrate/leapfrog.hpp has the scheme).
#pragma once

#include <cstdint>
#include <vector>

#include "integrate/leapfrog.hpp"
#include "physics/body.hpp"
#include "run/parts/boundaries.hpp"
#include "run/parts/contacts.hpp"
#include "run/parts/external_forces.hpp"
#include "run/parts/halo.hpp"
#include "run/phase_timers.hpp"
#include "scene/scene.hpp"

namespace numfrac {

template <int D>
class Integrator {
 public:
  explicit Integrator(const Scene& scene);

  // v(t + dt/2), x(t + dt) and the orientations from the forces in the particles (and the contacts' and the
  // force fields'), the boundaries' prescribed velocities and applied loads, and gravity. measure: also the
  // ledger's corrections and kinetic energies.
  LeapfrogSums advance(Body<D>& body, const Boundaries<D>& boundaries, const Contacts<D>& contacts,
                       ExternalForces<D>& fields, double dt, bool measure) const;

  // Stops the run when a particle left its inertial path by more than half its radius in the step (dt |dv|:
  // the motion its bonds' and contacts' forces gave it, not its speed) or the state is not finite
  // (collective): UnstableError naming the step, time, particle and dt against the critical step (s, 0: not
  // computed).
  void check_stable(const Body<D>& body, const LeapfrogSums& s, const Halo<D>& halo, PhaseTimers& timers,
                    std::int64_t step, double dt, double critical_step) const;

  // Material m's damping rate g (1/s) from the next step on, for the free particles (controlled groups keep the
  // rate they were set up with): a body settled by damping and then loaded without it (tests/validation).
  void set_damping(std::size_t material, double g) { damping_of_material_.at(material) = g; }

 private:
  std::vector<double> damping_of_material_;  // 1/s
  Vec<D> gravity_{};                         // m/s^2
};

}  // namespace numfrac

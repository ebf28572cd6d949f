#include "run/parts/integrator.hpp"

#include <cmath>
#include <sstream>
#include <string>
#include <tuple>

#include "model/errors.hpp"

namespace numfrac {

template <int D>
Integrator<D>::Integrator(const Scene& scene) {
  for (const MaterialSpec& m : scene.materials) damping_of_material_.push_back(m.damping);
  for (int k = 0; k < D; ++k) gravity_[k] = scene.gravity[k];
}

template <int D>
LeapfrogSums Integrator<D>::advance(Body<D>& body, const Boundaries<D>& boundaries, const Contacts<D>& contacts,
                                    ExternalForces<D>& fields, double dt, bool measure) const {
  LeapfrogInputs<D> in;
  in.dt = dt;
  in.damping_of_material = &damping_of_material_;
  in.motion_rule = &boundaries.motion_rule();
  in.prescribed_velocity = &boundaries.prescribed_velocity();
  in.gravity = gravity_;
  in.applied = &boundaries.applied();
  in.controlled = boundaries.controlled_motion();
  if (in.controlled) in.first_controlled = boundaries.first_controlled();
  in.field_force = fields.force();
  in.drag_coefficient = fields.drag_coefficient();
  in.drag_normal = fields.drag_normal();
  in.drag_force = fields.drag_force();
  if (contacts.enabled() && !contacts.work().force.empty()) {  // empty: no contact loads this step (all zero)
    in.contact_force = &contacts.work().force;
    in.contact_torque = &contacts.work().torque;
  }
  in.measure = measure;
  return leapfrog_step(body.particles, in);
}

template <int D>
void Integrator<D>::check_stable(const Body<D>& body, const LeapfrogSums& s, const Halo<D>& halo, PhaseTimers& timers,
                                 std::int64_t step, double dt, double critical_step) const {
  double worst = s.max_step_ratio;
  int worst_rank = 0;
  if (halo.distributed()) {
    ScopedPhase timer(timers, Phase::reduce);
    std::tie(worst, worst_rank) = halo.max_and_rank(worst);
  }
  if (worst <= 0.5) return;
  std::string text;
  if (halo.rank() == worst_rank) {
    const Particles<D>& p = body.particles;
    const std::size_t a = s.fastest;
    const double time = static_cast<double>(step) * dt;
    std::ostringstream msg;
    msg << "unstable at step " << step << " (t = " << time << " s): particle " << p.global_id[a] << " at (";
    for (int k = 0; k < D; ++k) msg << (k ? ", " : "") << p.position[a][k];
    msg << ") m ";
    if (std::isfinite(s.max_step_ratio))
      msg << "left its inertial path by " << s.max_step_ratio
          << " times its radius in one step (dt |v(t+dt/2) - v(t-dt/2)|; |v| = " << norm(p.velocity[a])
          << " m/s): neighbours' forces that flip it each step, the signature of a step above the critical one";
    else msg << "has a non-finite position or velocity";
    msg << "; dt = " << dt << " s";
    if (critical_step > 0.0)
      msg << " is " << dt / critical_step << " of the computed critical step " << critical_step << " s";
    msg << ". Lower time.dt (or time.safety with dt = \"auto\").";
    text = msg.str();
  }
  halo.broadcast(text, worst_rank);
  throw UnstableError(text);
}

template class Integrator<2>;
template class Integrator<3>;

}  // namespace numfrac

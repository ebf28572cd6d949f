// Prescribed loads and motions: a scalar function of time (TimeFunction) and the control of one degree of
// freedom (ComponentControl): free, fixed, or velocity-, displacement- or force-controlled with the value a
// time function (docs/models/controls.md). Used by groups (per translation and rotation component) and by
// rigid boundaries (walls, indenters), so that every controlled thing follows one rule.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace numfrac {

struct TimeFunction {
  enum class Kind { constant, ramp, sine, table };
  Kind kind = Kind::constant;
  double value = 0.0;  // constant
  // ramp: `from` until t = start, linear to `to` at t = end, `to` after (s; start < end).
  double from = 0.0, to = 0.0, start = 0.0, end = 0.0;
  // sine: offset + amplitude sin(2 pi frequency (t - start) + phase) (Hz, rad) from t = start on, its start value
  // before (start 0 by default: the sine at every t).
  double offset = 0.0, amplitude = 0.0, frequency = 0.0, phase = 0.0;
  // table: knots (times strictly increasing), linear between them, the end values held outside.
  std::vector<double> times, values;

  static TimeFunction constant_value(double v) {
    TimeFunction f;
    f.value = v;
    return f;
  }

  double operator()(double t) const {
    switch (kind) {
      case Kind::constant: return value;
      case Kind::ramp:
        if (t <= start) return from;
        if (t >= end) return to;
        return from + (to - from) * ((t - start) / (end - start));
      case Kind::sine: {
        // start = 0 gives t - 0 = t: the bits of the plain sine at every t.
        const double since = start > 0.0 && t < start ? 0.0 : t - start;
        return offset + amplitude * std::sin(2.0 * M_PI * frequency * since + phase);
      }
      case Kind::table: {
        if (t <= times.front()) return values.front();
        if (t >= times.back()) return values.back();
        // The first knot after t; t is strictly inside (times.front(), times.back()).
        const std::size_t k = static_cast<std::size_t>(std::upper_bound(times.begin(), times.end(), t) - times.begin());
        const double s = (t - times[k - 1]) / (times[k] - times[k - 1]);
        // At a knot s = 0 and the knot's value comes back exactly.
        return values[k - 1] + s * (values[k] - values[k - 1]);
      }
    }
    return 0.0;
  }
};

// The control of one degree of freedom: a translation component (velocity m/s, displacement m, force N) or a
// rotation component (angular velocity rad/s, rotation rad, moment N m). Displacements and rotations are
// counted from the start of the run.
enum class ControlMode { free, fixed, velocity, displacement, force };

struct ComponentControl {
  ControlMode mode = ControlMode::free;
  TimeFunction value;  // unused when free or fixed
  bool controls_motion() const {
    return mode == ControlMode::fixed || mode == ControlMode::velocity || mode == ControlMode::displacement;
  }
};

// One leapfrog step of a controlled degree of freedom with its own inertia (a rigid boundary, or a group moving
// as one in this component): its velocity at t + dt/2 from v(t - dt/2), its coordinate x(t) and initial
// coordinate x0, its mass (or moment of inertia) and the sum `reaction` of every other force on it at t. Free
// and force-controlled dofs follow m dv/dt = value(t) + reaction; the others follow their prescription, a
// displacement so that x(t + dt) = x0 + value(t + dt) (to round-off).
inline double controlled_velocity(const ComponentControl& c, double t, double dt, double x0, double x, double v_old,
                                  double mass, double reaction) {
  switch (c.mode) {
    case ControlMode::free: return v_old + (dt / mass) * reaction;
    case ControlMode::fixed: return 0.0;
    case ControlMode::velocity: return c.value(t + 0.5 * dt);
    case ControlMode::displacement: return (x0 + c.value(t + dt) - x) / dt;
    case ControlMode::force: return v_old + (dt / mass) * (c.value(t) + reaction);
  }
  return 0.0;
}

// As controlled_velocity, with the mass-proportional damping rate g (1/s) acting on a free or force-controlled
// dof as on a free particle (the damped kick of integrate/leapfrog.hpp):
// v(t + dt/2) = [(1 - g dt/2) v(t - dt/2) + dt (value(t) + reaction) / mass] / (1 + g dt/2).
inline double damped_controlled_velocity(const ComponentControl& c, double t, double dt, double x0, double x,
                                         double v_old, double mass, double reaction, double g) {
  if (c.mode != ControlMode::free && c.mode != ControlMode::force)
    return controlled_velocity(c, t, dt, x0, x, v_old, mass, reaction);
  const double h = 0.5 * g * dt;
  const double load = c.mode == ControlMode::force ? c.value(t) + reaction : reaction;
  return ((1.0 - h) * v_old + (dt / mass) * load) / (1.0 + h);
}

}  // namespace numfrac

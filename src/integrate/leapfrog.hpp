// Central-difference step (NUMFRAC paper Eq. 4) in its algebraically identical velocity (leapfrog) form:
//   v(t+dt/2) = [(1 - g dt/2) v(t-dt/2) + dt F(t)/m] / (1 + g dt/2),   x(t+dt) = x(t) + dt v(t+dt/2)
// with C = g M (mass-proportional damping, rate g in 1/s), and the same for rotations with the inertia.
// 3D orientations advance by the exact rotation of omega dt (unit quaternion).
//
// The energy ledger uses the scheme's own discrete identity (exact for linear forces): with
// vbar = (v(t-dt/2) + v(t+dt/2))/2 and the leapfrog kinetic energy K = 1/2 m v(t-dt/2).v(t+dt/2),
//   K_n + U_n = E_0 + sum_k dt G_k.vbar_k - 1/2 dt G_n.v(t_n+dt/2) - 1/2 dt G_0.v(-dt/2)
// for every non-conservative force G (damping, gravity, applied loads, boundary reactions).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "kernels/reduce.hpp"
#include "model/particles.hpp"

namespace numfrac {

inline constexpr std::uint8_t kFreeParticle = 0xFF;

template <int D>
struct AppliedForce {
  std::uint32_t group_bit = 0;
  Vec<D> per_particle{};  // N
};

template <int D>
struct LeapfrogInputs {
  double dt = 0.0;                                    // s
  const std::vector<double>* damping_of_material;     // 1/s
  const std::vector<std::uint8_t>* motion_rule;       // per particle: kFreeParticle or a prescribed index
  const std::vector<Vec<D>>* prescribed_velocity;     // per prescribed index, at t + dt/2 (m/s)
  Vec<D> gravity{};                                   // m/s^2
  const std::vector<AppliedForce<D>>* applied;
  // Contact forces and torques per particle (null: contacts off); their work is booked apart for the ledger.
  const std::vector<Vec<D>>* contact_force = nullptr;
  const std::vector<AngularVector<D>>* contact_torque = nullptr;
};

// What one step's loop reduces (deterministically) for the ledger and the stability guard.
struct LeapfrogSums {
  double damping_power = 0.0;      // sum g m |vbar|^2 (+ rotations), W
  double external_power = 0.0;     // sum G.vbar for gravity, loads and boundary reactions, W
  double damping_correction = 0.0; // 1/2 dt sum g m vbar.v(t+dt/2), J
  double external_correction = 0.0;// 1/2 dt sum G.v(t+dt/2), J
  double contact_power = 0.0;      // sum Fc.vbar + Tc.wbar of the contact forces, W
  double contact_correction = 0.0; // 1/2 dt sum Fc.v(t+dt/2) + Tc.w(t+dt/2), J
  double kinetic_translation = 0.0;  // leapfrog kinetic energy, J
  double kinetic_rotation = 0.0;
  double max_step_ratio = 0.0;     // largest |x(t+dt) - x(t)| / radius
  std::size_t fastest = 0;         // the particle with that largest ratio
};

namespace detail {
inline double ang_norm2(double w) { return w * w; }
inline double ang_norm2(const Vec3& w) { return dot(w, w); }
inline void advance_orientation(double& theta, double omega, double dt) { theta += dt * omega; }
inline void advance_orientation(Quat& q, const Vec3& omega, double dt) {
  q = normalized(quat_from_rotation_vector(dt * omega) * q);
}
}  // namespace detail

template <int D>
LeapfrogSums leapfrog_step(Particles<D>& p, const LeapfrogInputs<D>& in) {
  using Ang = AngularVector<D>;
  const double dt = in.dt;
  const std::vector<std::uint8_t>& rule = *in.motion_rule;
  enum Slot { damp, ext, damp_corr, ext_corr, cont, cont_corr, kin_t, kin_r, ratio, who, slots };
  const auto r = deterministic_reduce<slots>(
      p.n_owned,
      [&](std::size_t a, std::array<double, slots>& acc) {
        const double m = p.mass[a], inertia = p.inertia[a];
        Vec<D> external = m * in.gravity;
        for (const AppliedForce<D>& f : *in.applied)
          if (p.group_bits[a] & f.group_bit) external += f.per_particle;
        Vec<D> contact{};
        Ang contact_torque{};
        if (in.contact_force) {
          contact = (*in.contact_force)[a];
          contact_torque = (*in.contact_torque)[a];
        }
        const Vec<D> total = p.force[a] + external + contact;
        const Vec<D> v_old = p.velocity[a];
        const Ang w_old = p.angular_velocity[a];
        Vec<D> v_new;
        Ang w_new{};
        if (rule[a] == kFreeParticle) {
          const double g = (*in.damping_of_material)[p.material[a]];
          const double h = 0.5 * g * dt;
          const double scale = 1.0 / (1.0 + h);
          v_new = scale * ((1.0 - h) * v_old + (dt / m) * total);
          w_new = scale * ((1.0 - h) * w_old + (dt / inertia) * (p.torque[a] + contact_torque));
          const Vec<D> v_bar = 0.5 * (v_old + v_new);
          const Ang w_bar = 0.5 * (w_old + w_new);
          acc[damp] += g * (m * dot(v_bar, v_bar) + inertia * detail::ang_norm2(w_bar));
          acc[damp_corr] += 0.5 * dt * g * (m * dot(v_bar, v_new) + inertia * angular_dot(w_bar, w_new));
          acc[ext] += dot(external, v_bar);
          acc[ext_corr] += 0.5 * dt * dot(external, v_new);
          acc[cont] += dot(contact, v_bar) + angular_dot(contact_torque, w_bar);
          acc[cont_corr] += 0.5 * dt * (dot(contact, v_new) + angular_dot(contact_torque, w_new));
        } else {
          // Prescribed translation, rotation held: the boundary reaction G makes m dv/dt = F + G.
          v_new = (*in.prescribed_velocity)[rule[a]];
          const Vec<D> reaction = (m / dt) * (v_new - v_old) - p.force[a] - contact;
          const Vec<D> v_bar = 0.5 * (v_old + v_new);
          const Ang w_bar = 0.5 * w_old;
          const Ang torque_reaction = (-inertia / dt) * w_old - p.torque[a] - contact_torque;
          acc[ext] += dot(reaction, v_bar) + angular_dot(torque_reaction, w_bar);
          acc[ext_corr] += 0.5 * dt * dot(reaction, v_new);
          acc[cont] += dot(contact, v_bar) + angular_dot(contact_torque, w_bar);
          acc[cont_corr] += 0.5 * dt * dot(contact, v_new);
        }
        acc[kin_t] += 0.5 * m * dot(v_old, v_new);
        acc[kin_r] += 0.5 * inertia * angular_dot(w_old, w_new);
        p.velocity[a] = v_new;
        p.angular_velocity[a] = w_new;
        p.position[a] += dt * v_new;
        detail::advance_orientation(p.orientation[a], w_new, dt);
        const double step_ratio = dt * norm(v_new) / p.radius[a];
        // `!(<=)` also catches NaN.
        if (!(step_ratio <= acc[ratio]) && !(acc[ratio] != acc[ratio])) {
          acc[ratio] = step_ratio;
          acc[who] = static_cast<double>(a);
        }
      },
      [](std::array<double, slots>& total, const std::array<double, slots>& block) {
        for (int k = damp; k <= kin_r; ++k) total[k] += block[k];
        if (!(block[ratio] <= total[ratio]) && !(total[ratio] != total[ratio])) {
          total[ratio] = block[ratio];
          total[who] = block[who];
        }
      });
  LeapfrogSums s;
  s.damping_power = r[damp];
  s.external_power = r[ext];
  s.damping_correction = r[damp_corr];
  s.external_correction = r[ext_corr];
  s.contact_power = r[cont];
  s.contact_correction = r[cont_corr];
  s.kinetic_translation = r[kin_t];
  s.kinetic_rotation = r[kin_r];
  s.max_step_ratio = r[ratio];
  s.fastest = static_cast<std::size_t>(r[who]);
  return s;
}

}  // namespace numfrac

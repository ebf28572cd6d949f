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
#include <type_traits>
#include <vector>

#include "integrate/leapfrog_lanes.hpp"
#include "kernels/reduce.hpp"
#include "model/particles.hpp"

namespace numfrac {

// A particle's motion rule: free, an index below LeapfrogInputs::first_controlled (a fixed or prescribed-velocity
// group: translation prescribed, rotation held), or first_controlled + the index of its ControlledMotion.
inline constexpr std::uint32_t kFreeParticle = 0xFFFFFFFF;

// How a controlled particle moves in one component (docs/models/controls.md): by the damped step like a free
// particle, at a given velocity, or to a given displacement from its initial position at t + dt.
enum class ComponentRule : std::uint8_t { free, velocity, target };

// The motion of the particles of one combination of controlled groups over one step. rigid: every component
// follows the group's rigid motion, x(t + dt) = center + center_step + turn (x(t) - center), spin = spin_rate.
template <int D>
struct ControlledMotion {
  static constexpr int R = D == 2 ? 1 : 3;
  std::array<ComponentRule, D> translation{};
  Vec<D> translation_value{};  // m/s (velocity) or m (target: the displacement at t + dt)
  std::array<ComponentRule, R> rotation{};
  std::array<double, R> rotation_value{};  // rad/s (velocity only)
  bool rigid = false;
  Vec<D> center{};                   // m, the group's centroid at t
  Vec<D> center_step{};              // m, its translation over the step
  std::array<double, D * D> turn{};  // row-major rotation over the step
  AngularVector<D> spin_rate{};      // rad/s
};

// The applied loads, spread over their groups' members, and which of them act on each set of groups
// (Particles::group_set): the members of set s take per_particle[index[k]] for k in [first[s], first[s + 1]),
// in the order of the scene's groups.
template <int D>
struct AppliedLoads {
  std::vector<Vec<D>> per_particle;  // N, one per force group
  std::vector<std::uint32_t> first, index;
  bool empty() const { return per_particle.empty(); }
};

template <int D>
struct LeapfrogInputs {
  double dt = 0.0;                                 // s
  const std::vector<double>* damping_of_material;  // 1/s
  const std::vector<std::uint32_t>* motion_rule;   // per particle: kFreeParticle or a prescribed index
  const std::vector<Vec<D>>* prescribed_velocity;  // per prescribed index, at t + dt/2 (m/s)
  // Controlled particles (null: none): rule first_controlled + k moves by controlled[k].
  const std::vector<ControlledMotion<D>>* controlled = nullptr;
  std::uint32_t first_controlled = kFreeParticle;
  Vec<D> gravity{};                          // m/s^2
  const AppliedLoads<D>* applied = nullptr;  // null: none
  // State-dependent body forces per owned particle, N (null: none), added to gravity and the applied loads.
  const std::vector<Vec<D>>* field_force = nullptr;
  // Contact forces and torques per particle (null: contacts off); their work is booked apart for the ledger.
  const std::vector<Vec<D>>* contact_force = nullptr;
  const std::vector<AngularVector<D>>* contact_torque = nullptr;
  // Implicit viscous drag along a surface (basal friction, docs/models/basal-friction.md; null: none): per owned
  // particle its coefficient c (N s/m; 0: none) and the surface's unit normal n. A free particle takes
  // F = -c (I - n n^T) v(t+dt/2), solved with the damped kick; a controlled one the explicit -c (I - n n^T) v(t-dt/2).
  // Either is written to drag_force (N) and booked as external work.
  const std::vector<double>* drag_coefficient = nullptr;
  const std::vector<Vec<D>>* drag_normal = nullptr;
  std::vector<Vec<D>>* drag_force = nullptr;
  // Whether this step measures the ledger: the corrections and the kinetic energy are summed only then (the
  // powers, which the ledger integrates over every step, always).
  bool measure = true;
  // Step runs of kLeapfrogLanes free particles in the vector lanes (integrate/leapfrog_lanes.hpp), the same
  // bits as the scalar loop; false: every particle by the scalar loop (the lanes' twin in tests and benchmarks).
  bool lanes = true;
};

// What one step's loop reduces (deterministically) for the ledger and the stability guard.
// The corrections and kinetic energies are zero unless LeapfrogInputs::measure.
struct LeapfrogSums {
  double damping_power = 0.0;        // sum g m |vbar|^2 (+ rotations), W
  double external_power = 0.0;       // sum G.vbar for gravity, loads and boundary reactions, W
  double damping_correction = 0.0;   // 1/2 dt sum g m vbar.v(t+dt/2), J
  double external_correction = 0.0;  // 1/2 dt sum G.v(t+dt/2), J
  double contact_power = 0.0;        // sum Fc.vbar + Tc.wbar of the contact forces, W
  double contact_correction = 0.0;   // 1/2 dt sum Fc.v(t+dt/2) + Tc.w(t+dt/2), J
  double kinetic_translation = 0.0;  // leapfrog kinetic energy, J
  double kinetic_rotation = 0.0;
  double max_step_ratio = 0.0;  // largest dt |v(t+dt/2) - v(t-dt/2)| / radius (off the inertial path)
  std::size_t fastest = 0;      // the particle with that largest ratio
};

namespace detail {
inline double ang_norm2(double w) { return w * w; }
inline double ang_norm2(const Vec3& w) { return dot(w, w); }
inline double& component(double& w, int) { return w; }
inline double& component(Vec3& w, int k) { return w[k]; }
inline double component(const double& w, int) { return w; }
inline double component(const Vec3& w, int k) { return w[k]; }
inline void advance_orientation(double& theta, double omega, double dt) { theta += dt * omega; }
// q <- exp(omega dt) q. One step turns a particle by far less than 0.05 rad, where the series of cos(a/2) and
// sin(a/2)/a to a^8 are exact to round-off (next terms below 1e-22); larger turns take sin and cos.
inline void advance_orientation(Quat& q, const Vec3& omega, double dt) {
  const Vec3 phi = dt * omega;
  const double a2 = dot(phi, phi);
  Quat turn;
  if (a2 < 0.05 * 0.05) {
    const double cos_half =
        1.0 - a2 * (1.0 / 8.0 - a2 * (1.0 / 384.0 - a2 * (1.0 / 46080.0 - a2 * (1.0 / 10321920.0))));
    const double sinc_half =
        0.5 - a2 * (1.0 / 48.0 - a2 * (1.0 / 3840.0 - a2 * (1.0 / 645120.0 - a2 * (1.0 / 185794560.0))));
    turn = {cos_half, sinc_half * phi[0], sinc_half * phi[1], sinc_half * phi[2]};
  } else {
    turn = quat_from_rotation_vector(phi);
  }
  const Quat r = turn * q;
  // The product of two unit quaternions has |r|^2 = 1 + O(1e-16): one Newton step for 1/sqrt from 1,
  // 1.5 - 0.5 |r|^2, has the relative error 3/8 (|r|^2 - 1)^2, below 4e-17 under the 1e-8 guard (round-off),
  // and needs no sqrt or division. Further from unit length (never in a run) the exact normalisation is taken.
  const double n2 = r.w * r.w + r.x * r.x + r.y * r.y + r.z * r.z;
  const double inv = std::fabs(n2 - 1.0) < 1e-8 ? 1.5 - 0.5 * n2 : 1.0 / std::sqrt(n2);
  q = {inv * r.w, inv * r.x, inv * r.y, inv * r.z};
}
}  // namespace detail

// One pass over the owned particles. The ledger sums run in fixed blocks of kReductionBlock particles and the
// block sums in block order (kernels/reduce.hpp): bit-identical for any thread count. The loop body is written
// out (no per-particle callback) so that the compiler keeps the accumulators in registers. Runs of
// kLeapfrogLanes free particles are stepped in the vector lanes, which return each particle's terms; they are
// added here in particle order, so the sums are the scalar loop's bits.
template <int D>
LeapfrogSums leapfrog_step(Particles<D>& p, const LeapfrogInputs<D>& in) {
  using V = Vec<D>;
  using Ang = AngularVector<D>;
  const double dt = in.dt;
  const std::size_t n = p.n_owned;
  const std::uint32_t* const rule = in.motion_rule->data();
  const ControlledMotion<D>* const controlled = in.controlled ? in.controlled->data() : nullptr;
  const std::uint32_t first_controlled = in.first_controlled;
  const V* const initial_position = p.initial_position.data();
  const double* const damping_of = in.damping_of_material->data();
  const V* const prescribed = in.prescribed_velocity->data();
  const bool any_applied = in.applied && !in.applied->empty();
  const V* const applied_load = any_applied ? in.applied->per_particle.data() : nullptr;
  const std::uint32_t* const applied_first = any_applied ? in.applied->first.data() : nullptr;
  const std::uint32_t* const applied_index = any_applied ? in.applied->index.data() : nullptr;
  const V* const field_force = in.field_force ? in.field_force->data() : nullptr;
  const V* const contact_force = in.contact_force ? in.contact_force->data() : nullptr;
  const Ang* const contact_torque = in.contact_torque ? in.contact_torque->data() : nullptr;
  const double* const drag_coefficient = in.drag_coefficient ? in.drag_coefficient->data() : nullptr;
  const V* const drag_normal = in.drag_normal ? in.drag_normal->data() : nullptr;
  V* const drag_force = in.drag_force ? in.drag_force->data() : nullptr;
  V* const position = p.position.data();
  V* const velocity = p.velocity.data();
  Ang* const angular_velocity = p.angular_velocity.data();
  Orientation<D>* const orientation = p.orientation.data();
  const V* const force = p.force.data();
  const Ang* const torque = p.torque.data();
  const double* const mass = p.mass.data();
  const double* const inertia_of = p.inertia.data();
  const double* const radius = p.radius.data();
  const std::uint16_t* const material = p.material.data();
  const std::uint32_t* const group_set = p.group_set.data();
  const V gravity = in.gravity;
  // Per material: the damped kick's factors 1/(1 + g dt/2) and (1 - g dt/2)/(1 + g dt/2), once, not per particle.
  const std::size_t n_materials = in.damping_of_material->size();
  std::vector<double> kick_scale(n_materials), kick_keep(n_materials);
  for (std::size_t m = 0; m < n_materials; ++m) {
    const double h = 0.5 * damping_of[m] * dt;
    kick_scale[m] = 1.0 / (1.0 + h);
    kick_keep[m] = (1.0 - h) * kick_scale[m];
  }

  struct Block {
    double damp = 0, ext = 0, damp_corr = 0, ext_corr = 0, cont = 0, cont_corr = 0, kin_t = 0, kin_r = 0;
    double ratio2 = 0;  // largest (dt |v_new - v_old| / radius)^2, NaN once any is NaN
    std::size_t who = 0;
  };
  constexpr int R = FreeParticleLanes<D>::R, Q = FreeParticleLanes<D>::Q;
  auto all_free = [&](std::size_t a) {
    bool free = true;
    for (int l = 0; l < kLeapfrogLanes; ++l)
      free = free && rule[a + l] == kFreeParticle && !(drag_coefficient && drag_coefficient[a + l] > 0.0);
    return free;
  };
  auto orientation_component = [](Orientation<D>& q, int c) -> double& {
    if constexpr (D == 3) return c == 0 ? q.w : c == 1 ? q.x : c == 2 ? q.y : q.z;
    else return q;
  };
  // The lanes' inputs for particles [a, a + kLeapfrogLanes), the forces summed as the scalar loop sums them.
  auto fill_lanes = [&](std::size_t a, FreeParticleLanes<D>& lanes) {
    for (int l = 0; l < kLeapfrogLanes; ++l) {
      const std::size_t i = a + static_cast<std::size_t>(l);
      const double m = mass[i];
      V external = m * gravity;
      if (any_applied)
        for (std::uint32_t k = applied_first[group_set[i]]; k < applied_first[group_set[i] + 1]; ++k)
          external += applied_load[applied_index[k]];
      if (field_force) external += field_force[i];
      V contact{};
      Ang contact_t{};
      if (contact_force) {
        contact = contact_force[i];
        contact_t = contact_torque[i];
      }
      const V total = force[i] + external + contact;
      const Ang spin_load = torque[i] + contact_t;
      lanes.mass[l] = m;
      lanes.inertia[l] = inertia_of[i];
      lanes.radius[l] = radius[i];
      lanes.damping[l] = damping_of[material[i]];
      lanes.kick_scale[l] = kick_scale[material[i]];
      lanes.kick_keep[l] = kick_keep[material[i]];
      for (int c = 0; c < D; ++c) {
        lanes.total[c][l] = total[c];
        lanes.external[c][l] = external[c];
        lanes.contact[c][l] = contact[c];
        lanes.velocity[c][l] = velocity[i][c];
        lanes.position[c][l] = position[i][c];
      }
      for (int c = 0; c < R; ++c) {
        lanes.spin_load[c][l] = detail::component(spin_load, c);
        lanes.contact_torque[c][l] = detail::component(contact_t, c);
        lanes.angular_velocity[c][l] = detail::component(angular_velocity[i], c);
      }
      for (int c = 0; c < Q; ++c) lanes.orientation[c][l] = orientation_component(orientation[i], c);
    }
  };
  const std::size_t blocks = (n + kReductionBlock - 1) / kReductionBlock;
  std::vector<Block> partial(blocks);
  // Two instances of the loop, with and without the measure-only sums, so that neither tests the flag per
  // particle.
  auto pass = [&](auto measure_tag) {
    constexpr bool measure = decltype(measure_tag)::value;
    // The lanes' results into the particles and their terms into the block's sums, particle by particle.
    auto take_lanes = [&](std::size_t a, const FreeParticleLanes<D>& lanes, Block& acc) {
      for (int l = 0; l < kLeapfrogLanes; ++l) {
        const std::size_t i = a + static_cast<std::size_t>(l);
        acc.damp += lanes.damping_power[l];
        acc.ext += lanes.external_power[l];
        acc.cont += lanes.contact_power[l];
        if constexpr (measure) {
          acc.damp_corr += lanes.damping_correction[l];
          acc.ext_corr += lanes.external_correction[l];
          acc.cont_corr += lanes.contact_correction[l];
          acc.kin_t += lanes.kinetic_translation[l];
          acc.kin_r += lanes.kinetic_rotation[l];
        }
        for (int c = 0; c < D; ++c) {
          velocity[i][c] = lanes.velocity[c][l];
          position[i][c] = lanes.position[c][l];
        }
        for (int c = 0; c < R; ++c) detail::component(angular_velocity[i], c) = lanes.angular_velocity[c][l];
        for (int c = 0; c < Q; ++c) orientation_component(orientation[i], c) = lanes.orientation[c][l];
        if (lanes.outside_series[l]) detail::advance_orientation(orientation[i], angular_velocity[i], dt);
        const double step_ratio2 = lanes.step_ratio2[l];
        if (!(step_ratio2 <= acc.ratio2) && !(acc.ratio2 != acc.ratio2)) {
          acc.ratio2 = step_ratio2;
          acc.who = i;
        }
      }
    };
    // Blocks taken one at a time (a thread slowed by another process takes fewer; a block's sums are its own).
#pragma omp parallel for schedule(dynamic)
    for (std::size_t blk = 0; blk < blocks; ++blk) {
      Block acc;
      const std::size_t end = std::min(n, (blk + 1) * kReductionBlock);
      FreeParticleLanes<D> lanes;
      for (std::size_t a = blk * kReductionBlock; a < end; ++a) {
        if (in.lanes && a + kLeapfrogLanes <= end && all_free(a)) {
          fill_lanes(a, lanes);
          step_free_particle_lanes(lanes, dt, measure);
          take_lanes(a, lanes, acc);
          a += kLeapfrogLanes - 1;
          continue;
        }
        const double m = mass[a], inertia = inertia_of[a];
        V external = m * gravity;
        if (any_applied)
          for (std::uint32_t k = applied_first[group_set[a]]; k < applied_first[group_set[a] + 1]; ++k)
            external += applied_load[applied_index[k]];
        if (field_force) external += field_force[a];
        V contact{};
        Ang contact_t{};
        if (contact_force) {
          contact = contact_force[a];
          contact_t = contact_torque[a];
        }
        const V v_old = velocity[a];
        const bool dragged = drag_coefficient && drag_coefficient[a] > 0.0;
        if (dragged && rule[a] != kFreeParticle) {
          // A controlled particle: the drag explicit, at v(t - dt/2), as any external force.
          const V tangential = v_old - dot(v_old, drag_normal[a]) * drag_normal[a];
          drag_force[a] = -drag_coefficient[a] * tangential;
          external += drag_force[a];
        }
        const V total = force[a] + external + contact;
        const Ang w_old = angular_velocity[a];
        V v_new;
        Ang w_new{};
        if (rule[a] == kFreeParticle) {
          const double g = damping_of[material[a]];
          const double scale = kick_scale[material[a]], keep = kick_keep[material[a]];
          v_new = keep * v_old + (scale * dt / m) * total;
          w_new = keep * w_old + (scale * dt / inertia) * (torque[a] + contact_t);
          if (dragged) {
            // (1 + g dt/2) v_new = (1 - g dt/2) v_old + dt (total - c P v_new) / m, P = I - n n^T: the normal part
            // is the kick's, the tangential part that kick's over (1 + g dt/2 + x), x = dt c / m (stable for any c).
            const V n_bed = drag_normal[a];
            const double x = dt * drag_coefficient[a] / m;
            v_new -= (x / (1.0 + 0.5 * g * dt + x)) * (v_new - dot(v_new, n_bed) * n_bed);
            drag_force[a] = -drag_coefficient[a] * (v_new - dot(v_new, n_bed) * n_bed);
            external += drag_force[a];
          }
          const V v_bar = 0.5 * (v_old + v_new);
          const Ang w_bar = 0.5 * (w_old + w_new);
          acc.damp += g * (m * dot(v_bar, v_bar) + inertia * detail::ang_norm2(w_bar));
          acc.ext += dot(external, v_bar);
          acc.cont += dot(contact, v_bar) + angular_dot(contact_t, w_bar);
          if constexpr (measure) {
            acc.damp_corr += 0.5 * dt * g * (m * dot(v_bar, v_new) + inertia * angular_dot(w_bar, w_new));
            acc.ext_corr += 0.5 * dt * dot(external, v_new);
            acc.cont_corr += 0.5 * dt * (dot(contact, v_new) + angular_dot(contact_t, w_new));
          }
        } else if (rule[a] >= first_controlled) {
          // Per component: the free ones by the damped step, the others as their group prescribes, with the
          // reaction G_c = m (v_new - v_old)_c / dt - F_c booked as external work.
          const ControlledMotion<D>& c = controlled[rule[a] - first_controlled];
          constexpr int R = ControlledMotion<D>::R;
          const double g = damping_of[material[a]];
          const double scale = kick_scale[material[a]], keep = kick_keep[material[a]];
          const V v_free = keep * v_old + (scale * dt / m) * total;
          const Ang w_free = keep * w_old + (scale * dt / inertia) * (torque[a] + contact_t);
          std::array<bool, D> t_free{};
          std::array<bool, R> r_free{};
          if (c.rigid) {
            const V r = position[a] - c.center;
            V turned{};
            for (int i = 0; i < D; ++i)
              for (int j = 0; j < D; ++j) turned[i] += c.turn[static_cast<std::size_t>(i * D + j)] * r[j];
            v_new = (1.0 / dt) * (c.center_step + (turned - r));
            w_new = c.spin_rate;
          } else {
            for (int k = 0; k < D; ++k) {
              const ComponentRule mode = c.translation[static_cast<std::size_t>(k)];
              t_free[static_cast<std::size_t>(k)] = mode == ComponentRule::free;
              v_new[k] = mode == ComponentRule::free ? v_free[k]
                         : mode == ComponentRule::velocity
                             ? c.translation_value[k]
                             : (initial_position[a][k] + c.translation_value[k] - position[a][k]) / dt;
            }
            for (int k = 0; k < R; ++k) {
              r_free[static_cast<std::size_t>(k)] = c.rotation[static_cast<std::size_t>(k)] == ComponentRule::free;
              detail::component(w_new, k) = r_free[static_cast<std::size_t>(k)]
                                                ? detail::component(w_free, k)
                                                : c.rotation_value[static_cast<std::size_t>(k)];
            }
          }
          const V v_bar = 0.5 * (v_old + v_new);
          const Ang w_bar = 0.5 * (w_old + w_new);
          for (int k = 0; k < D; ++k) {
            if (t_free[static_cast<std::size_t>(k)]) {
              acc.damp += g * m * v_bar[k] * v_bar[k];
              acc.ext += external[k] * v_bar[k];
              if constexpr (measure) {
                acc.damp_corr += 0.5 * dt * g * m * v_bar[k] * v_new[k];
                acc.ext_corr += 0.5 * dt * external[k] * v_new[k];
              }
            } else {
              const double reaction = (m / dt) * (v_new[k] - v_old[k]) - force[a][k] - contact[k];
              acc.ext += reaction * v_bar[k];
              if constexpr (measure) acc.ext_corr += 0.5 * dt * reaction * v_new[k];
            }
          }
          for (int k = 0; k < R; ++k) {
            const double wb = detail::component(w_bar, k), wn = detail::component(w_new, k);
            if (r_free[static_cast<std::size_t>(k)]) {
              acc.damp += g * inertia * wb * wb;
              if constexpr (measure) acc.damp_corr += 0.5 * dt * g * inertia * wb * wn;
            } else {
              const double reaction = (inertia / dt) * (wn - detail::component(w_old, k)) -
                                      detail::component(torque[a], k) - detail::component(contact_t, k);
              acc.ext += reaction * wb;
              if constexpr (measure) acc.ext_corr += 0.5 * dt * reaction * wn;
            }
          }
          acc.cont += dot(contact, v_bar) + angular_dot(contact_t, w_bar);
          if constexpr (measure) acc.cont_corr += 0.5 * dt * (dot(contact, v_new) + angular_dot(contact_t, w_new));
        } else {
          // Prescribed translation, rotation held: the boundary reaction G makes m dv/dt = F + G.
          v_new = prescribed[rule[a]];
          const V reaction = (m / dt) * (v_new - v_old) - force[a] - contact;
          const V v_bar = 0.5 * (v_old + v_new);
          const Ang w_bar = 0.5 * w_old;
          const Ang torque_reaction = (-inertia / dt) * w_old - torque[a] - contact_t;
          acc.ext += dot(reaction, v_bar) + angular_dot(torque_reaction, w_bar);
          acc.cont += dot(contact, v_bar) + angular_dot(contact_t, w_bar);
          if constexpr (measure) {
            acc.ext_corr += 0.5 * dt * dot(reaction, v_new);
            acc.cont_corr += 0.5 * dt * dot(contact, v_new);
          }
        }
        if constexpr (measure) {
          acc.kin_t += 0.5 * m * dot(v_old, v_new);
          acc.kin_r += 0.5 * inertia * angular_dot(w_old, w_new);
        }
        velocity[a] = v_new;
        angular_velocity[a] = w_new;
        position[a] += dt * v_new;
        detail::advance_orientation(orientation[a], w_new, dt);
        // The guard's measure: how far the step left the particle's inertial path, dt |v_new - v_old| (the second
        // difference of its position, dt^2 F/m), over its radius. Rigid motion at any speed leaves it near 0; an
        // unstable mode, whose velocity flips sign each step, makes it twice the step.
        const V kick = v_new - v_old;
        const double step_ratio2 = dt * dt * dot(kick, kick) / (radius[a] * radius[a]);
        // `!(<=)` also catches NaN; a NaN, once found, stays.
        if (!(step_ratio2 <= acc.ratio2) && !(acc.ratio2 != acc.ratio2)) {
          acc.ratio2 = step_ratio2;
          acc.who = a;
        }
      }
      partial[blk] = acc;
    }
  };
  if (in.measure) pass(std::true_type{});
  else pass(std::false_type{});
  LeapfrogSums s;
  double ratio2 = 0.0;
  for (const Block& b : partial) {
    s.damping_power += b.damp;
    s.external_power += b.ext;
    s.damping_correction += b.damp_corr;
    s.external_correction += b.ext_corr;
    s.contact_power += b.cont;
    s.contact_correction += b.cont_corr;
    s.kinetic_translation += b.kin_t;
    s.kinetic_rotation += b.kin_r;
    if (!(b.ratio2 <= ratio2) && !(ratio2 != ratio2)) {
      ratio2 = b.ratio2;
      s.fastest = b.who;
    }
  }
  s.max_step_ratio = std::sqrt(ratio2);
  return s;
}

}  // namespace numfrac

// Boundaries<D>: the scene's groups as boundary conditions: fixed and prescribed-velocity particles (their
// motion rule), applied forces spread over a group, per-component control (free, fixed, velocity,
// displacement, force or moment per translation and rotation component, a group moving as one rigid body),
// and initial velocities (docs/scene-file.md, [groups]; docs/models/controls.md).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "integrate/leapfrog.hpp"
#include "physics/body.hpp"
#include "run/parts/halo.hpp"
#include "run/parts/part_state.hpp"
#include "scene/scene.hpp"

namespace numfrac {

template <int D>
class Boundaries {
 public:
  static constexpr int R = D == 2 ? 1 : 3;
  using Ang = AngularVector<D>;

  // Without a halo: one rank (the group sums are this process's).
  Boundaries(const Scene& scene, const Body<D>& body);
  // Throws InputError (on every rank) when a component of a particle is controlled twice.
  Boundaries(const Scene& scene, const Body<D>& body, const Halo<D>& halo);

  // The motion rule of every local particle, after the body was built or migrated. A particle in several
  // groups: fixed wins over a prescribed velocity; the first such group counts. Returns a message naming the
  // groups and the particle when a component is controlled twice (empty: none).
  std::string assign(const Body<D>& body);
  // The initial velocities of the free and controlled particles (once, at set-up).
  void set_initial_velocities(Body<D>& body) const;
  // The prescribed velocities at t_mid = t + dt/2 (fixed and velocity groups only).
  void update(double t_mid);
  // Everything at t with step dt: the prescribed velocities, and the controlled groups' motion from the forces
  // on their members (particles' force and torque, plus the contact and field forces where not null, gravity
  // and the applied loads). Collective on a distributed body.
  void update(const Body<D>& body, const Halo<D>& halo, double t, double dt, const std::vector<Vec<D>>* contact_force,
              const std::vector<Ang>* contact_torque, const std::vector<Vec<D>>* field_force);

  const std::vector<std::uint32_t>& motion_rule() const { return motion_rule_; }
  // Whether particle a moves by its own equation in some component (free, or controlled): the step bound
  // counts it.
  bool free(std::size_t a) const { return motion_rule_[a] == kFreeParticle || motion_rule_[a] >= first_controlled(); }
  const std::vector<Vec<D>>& prescribed_velocity() const { return prescribed_velocity_; }
  const AppliedLoads<D>& applied() const { return applied_; }
  const std::vector<ControlledMotion<D>>* controlled_motion() const { return controlled_.empty() ? nullptr : &motion_; }
  std::uint32_t first_controlled() const { return static_cast<std::uint32_t>(prescribed_group_.size()); }

  // A controlled group's state, for diagnostics and tests: centroid (m), the sum of the forces on its members
  // at the last update (N: bonds, contacts, gravity, loads; without the control's own), its velocity (m/s,
  // rigid or force-controlled components), rotation (rad, accumulated) and angular velocity (rad/s).
  struct GroupState {
    std::size_t group = 0;  // index into the scene's groups
    Vec<D> center{}, member_force{}, velocity{};
    std::array<double, R> member_moment{};  // N m: about the centroid (rigid) or the sum of the particles'
    std::array<double, R> rotation{}, spin{};
  };
  const GroupState* controlled_state(const std::string& name) const;

  // Checkpoints: the controlled groups' state between steps (the same on every rank).
  void save_state(PartStateOut& out) const { state_fields(*this, out); }
  void restore_state(PartStateIn& in) { state_fields(*this, in); }

 private:
  struct ControlledGroup {
    std::size_t group = 0;
    std::vector<std::size_t> members;  // owned local indices
    double mass = 0.0, particle_inertia = 0.0, damping = 0.0;
    Vec<D> initial_center{};
    // State between steps (the same on every rank): shared or rigid velocity at t - dt/2, spin, the rigid
    // group's angular momentum about its centroid, accumulated rotation and orientation (body-fixed moments).
    Vec<D> velocity{};
    std::array<double, R> spin{}, angular_momentum{}, rotation{};
    Quat orientation{};
    GroupState report;
    ControlledMotion<D> motion;  // this step's, over the components it controls (the others free)
  };
  const ComponentControl& rotation_control(const GroupSpec& g, int k) const { return g.rotation[D == 2 ? 2 : k]; }
  void build(const Scene& scene, const Body<D>& body);
  bool needs_sums(const ControlledGroup& c) const;
  void set_up_controlled(const Body<D>& body, const Halo<D>* halo);

  std::vector<GroupSpec> groups_;
  std::vector<double> damping_of_material_;  // 1/s
  Vec<D> gravity_{};
  std::vector<std::uint32_t> motion_rule_;     // per particle: kFreeParticle or an index (leapfrog.hpp)
  std::vector<std::size_t> prescribed_group_;  // index into groups_
  std::vector<Vec<D>> prescribed_velocity_;
  // A velocity group with velocity_fields gives each of its particles a prescribed index of its own, after the
  // groups' (group_slots_ of them): prescribed index group_slots_ + k holds field_velocity_[k], the fields'
  // velocity at that particle's initial map point (assign() numbers them).
  std::shared_ptr<const RasterColumns> columns_;
  std::size_t group_slots_ = 0;
  std::vector<Vec<D>> field_velocity_;
  Vec<D> field_velocity_at(const GroupSpec& g, const Vec<D>& initial_position) const;
  AppliedLoads<D> applied_;
  // Per set of groups (Body::group_sets): the prescribed index of its particles (kFreeParticle: none) and its
  // controlled groups (indices into controlled_, ascending).
  std::vector<std::uint32_t> prescribed_of_set_;
  std::vector<std::vector<std::size_t>> controlled_of_set_;
  // The state checkpoints hold, listed once for writing (PartStateOut) and reading (PartStateIn).
  template <class Self, class State>
  static void state_fields(Self& self, State& state) {
    for (auto& c : self.controlled_) {
      state.field(c.velocity);
      state.field(c.spin);
      state.field(c.angular_momentum);
      state.field(c.rotation);
      state.field(c.orientation);
      state.field(c.report);
    }
  }
  std::vector<ControlledGroup> controlled_;
  // One motion per distinct combination of controlled groups on this rank's particles, and per component the
  // controlled group (index into controlled_) that prescribes it, -1: free.
  std::vector<ControlledMotion<D>> motion_;
  std::vector<std::vector<std::size_t>> combination_;
  std::vector<std::array<int, D>> translation_owner_;
  std::vector<std::array<int, R>> rotation_owner_;
  std::vector<Vec<D>> initial_center_;  // per scene group: mass centroid of the initial positions
  // The controlled groups' per-step sums: each summed quantity's terms, and the sums (kept to reuse their
  // storage).
  std::vector<std::vector<double>> sum_terms_;
  std::vector<double> sums_;
};

}  // namespace numfrac

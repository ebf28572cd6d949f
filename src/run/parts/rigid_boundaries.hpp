// RigidBoundaries<D>: the scene's walls (planes) and indenters (spheres, 2D discs, 3D cylinders) as rigid bodies
// with per-component control (physics/control.hpp): each translation component (and a sphere's or disc's
// rotation) is fixed, free, or velocity-, displacement- or force-controlled. Free and force-controlled
// components move with the body's mass under the contact force, reduced over particles and ranks with the
// reproducible sum (the same bits on any ranks x threads), in the same leapfrog step as the particles; their
// work joins the energy ledger (docs/models/rigid-boundaries.md).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "integrate/leapfrog.hpp"
#include "kernels/contacts.hpp"
#include "physics/body.hpp"
#include "physics/control.hpp"
#include "run/parts/halo.hpp"
#include "run/parts/part_state.hpp"
#include "scene/scene.hpp"

namespace numfrac {

template <int D>
class RigidBoundaries {
 public:
  // An indenter that starts overlapping a particle by more than kStartOverlapTolerance of its radius is an
  // InputError naming it (collective).
  static constexpr double kStartOverlapTolerance = 0.01;
  RigidBoundaries(const Scene& scene, const Body<D>& body, const Halo<D>& halo);

  std::size_t size() const { return surfaces_.size(); }
  const std::string& name(std::size_t b) const { return names_[b]; }
  bool is_indenter(std::size_t b) const {
    return surfaces_[b].shape == RigidSurface<D>::Shape::sphere ||
           surfaces_[b].shape == RigidSurface<D>::Shape::cylinder;
  }
  // The surfaces at the current time t_n (position x(t_n), velocity v(t_n - dt/2)).
  const std::vector<RigidSurface<D>>& surfaces() const { return surfaces_; }
  // Whether some component moves with the body's mass (its force is then reduced every step).
  bool dynamic() const { return dynamic_; }
  // Sets body b's friction coefficient from now on (not checkpointed: for tests that press frictionless, then shear).
  void set_friction(std::size_t b, double friction) { surfaces_[b].friction = friction; }

  // After the contacts of step `step` (t = step dt): the contact force and moment on each body (every step on
  // one rank or when a body is dynamic, else at measured steps), then v(t + dt/2) and x(t + dt); the work of the free
  // and force-controlled components into sums (on rank 0, so that the sum over ranks counts it once).
  void advance(const std::vector<RigidContactOut<D>>& contact, const Halo<D>& halo, std::int64_t step, double dt,
               bool measure, LeapfrogSums& sums);

  // Of the last reduced step: the reference point (m), the total contact force (N) and its moment about the
  // reference point (N m) on each body; its velocity (m/s) at that time less dt/2.
  const std::vector<Vec<D>>& positions() const { return position_at_force_; }
  const std::vector<Vec<D>>& velocities() const { return velocity_at_force_; }
  const std::vector<Vec<D>>& forces() const { return force_; }
  const std::vector<AngularVector<D>>& moments() const { return moment_; }

  // Checkpoints: every body's coordinates and velocities, and the last reduced step's report (the same on
  // every rank).
  void save_state(PartStateOut& out) const;
  void restore_state(PartStateIn& in);

 private:
  // The state checkpoints hold, listed once for writing (PartStateOut) and reading (PartStateIn).
  template <class Self, class State>
  static void state_fields(Self& self, State& state) {
    for (std::size_t b = 0; b < self.states_.size(); ++b) {
      for (auto& d : self.states_[b].translation) state.field(d.x), state.field(d.v);
      for (auto& d : self.states_[b].rotation) state.field(d.x), state.field(d.v);
      state.field(self.position_at_force_[b]);
      state.field(self.velocity_at_force_[b]);
      state.field(self.force_[b]);
      state.field(self.moment_[b]);
    }
  }
  std::vector<std::shared_ptr<const BedSurface>> beds_;  // the height fields the surfaces point to, kept alive
  struct Dof {
    ComponentControl control;
    double x0 = 0.0, x = 0.0, v = 0.0;  // coordinate at t = 0 and now, velocity v(t - dt/2)
  };
  struct State {
    std::array<Dof, D> translation;
    std::array<Dof, D == 2 ? 1 : 3> rotation;
    double mass = 0.0, inertia = 0.0;  // kg, kg m^2 (0: no dynamic component)
  };
  void publish(std::size_t b);

  std::vector<std::string> names_;
  std::vector<State> states_;
  std::vector<RigidSurface<D>> surfaces_;
  std::vector<Vec<D>> position_at_force_, velocity_at_force_, force_;
  std::vector<AngularVector<D>> moment_;
  bool dynamic_ = false;
};

}  // namespace numfrac

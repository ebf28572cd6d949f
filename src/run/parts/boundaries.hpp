// Boundaries<D>: the scene's groups as boundary conditions: fixed and prescribed-velocity particles (their
// motion rule), applied forces spread over a group, and initial velocities (docs/scene-file.md, [groups]).
#pragma once

#include <cstdint>
#include <vector>

#include "integrate/leapfrog.hpp"
#include "physics/body.hpp"
#include "scene/scene.hpp"

namespace numfrac {

template <int D>
class Boundaries {
 public:
  Boundaries(const Scene& scene, const Body<D>& body);

  // The motion rule of every local particle, after the body was built or migrated. A particle in several
  // groups: fixed wins over a prescribed velocity; the first such group counts.
  void assign(const Body<D>& body);
  // The initial velocities of the free particles (once, at set-up).
  void set_initial_velocities(Body<D>& body) const;
  // The prescribed velocities at t_mid = t + dt/2.
  void update(double t_mid);

  const std::vector<std::uint8_t>& motion_rule() const { return motion_rule_; }
  bool free(std::size_t a) const { return motion_rule_[a] == kFreeParticle; }
  const std::vector<Vec<D>>& prescribed_velocity() const { return prescribed_velocity_; }
  const std::vector<AppliedForce<D>>& applied() const { return applied_; }

 private:
  std::vector<GroupSpec> groups_;
  std::vector<std::uint8_t> motion_rule_;      // per particle: kFreeParticle or index into the two below
  std::vector<std::size_t> prescribed_group_;  // index into groups_
  std::vector<Vec<D>> prescribed_velocity_;
  std::vector<AppliedForce<D>> applied_;
};

}  // namespace numfrac

#include "run/parts/boundaries.hpp"

#include <cmath>

namespace numfrac {

template <int D>
Boundaries<D>::Boundaries(const Scene& scene, const Body<D>& body) : groups_(scene.groups) {
  for (int pass = 0; pass < 2; ++pass) {
    const auto wanted = pass == 0 ? GroupSpec::Kind::fixed : GroupSpec::Kind::velocity;
    for (std::size_t g = 0; g < groups_.size(); ++g)
      if (groups_[g].kind == wanted) prescribed_group_.push_back(g);
  }
  prescribed_velocity_.resize(prescribed_group_.size());
  for (std::size_t g = 0; g < groups_.size(); ++g) {
    const GroupSpec& spec = groups_[g];
    if (spec.kind != GroupSpec::Kind::force) continue;
    AppliedForce<D> f;
    f.group_bit = 1u << g;
    for (int k = 0; k < D; ++k) f.per_particle[k] = spec.force[k] / static_cast<double>(body.group_size[g]);
    applied_.push_back(f);
  }
  assign(body);
}

template <int D>
void Boundaries<D>::assign(const Body<D>& body) {
  const Particles<D>& p = body.particles;
  motion_rule_.assign(p.size(), kFreeParticle);
  std::uint8_t index = 0;
  for (int pass = 0; pass < 2; ++pass) {
    const auto wanted = pass == 0 ? GroupSpec::Kind::fixed : GroupSpec::Kind::velocity;
    for (std::size_t g = 0; g < groups_.size(); ++g) {
      if (groups_[g].kind != wanted) continue;
      for (std::size_t a = 0; a < p.size(); ++a)
        if ((p.group_bits[a] >> g & 1u) && motion_rule_[a] == kFreeParticle) motion_rule_[a] = index;
      ++index;
    }
  }
}

template <int D>
void Boundaries<D>::set_initial_velocities(Body<D>& body) const {
  Particles<D>& q = body.particles;
  for (std::size_t g = 0; g < groups_.size(); ++g) {
    const GroupSpec& spec = groups_[g];
    if (spec.kind != GroupSpec::Kind::initial_velocity) continue;
    for (std::size_t a = 0; a < q.size(); ++a)
      if ((q.group_bits[a] >> g & 1u) && motion_rule_[a] == kFreeParticle)
        for (int c = 0; c < D; ++c)
          q.velocity[a][c] =
              spec.initial_velocity[c] + spec.initial_strain_rate[c] * (q.position[a][c] - spec.strain_rate_origin[c]);
  }
}

template <int D>
void Boundaries<D>::update(double t_mid) {
  for (std::size_t k = 0; k < prescribed_group_.size(); ++k) {
    const GroupSpec& g = groups_[prescribed_group_[k]];
    Vec<D> v{};
    if (g.kind == GroupSpec::Kind::velocity) {
      const double wave = std::sin(2.0 * M_PI * g.frequency * t_mid + g.phase);
      for (int c = 0; c < D; ++c) v[c] = g.velocity[c] + g.velocity_amplitude[c] * wave;
    }
    prescribed_velocity_[k] = v;
  }
}

template class Boundaries<2>;
template class Boundaries<3>;

}  // namespace numfrac

// Builders: Scene -> particles on a lattice inside the shape, bonds by proximity, group membership,
// bond-law parameters from the material calibration.
#pragma once

#include <vector>

#include "model/bonds.hpp"
#include "model/particles.hpp"
#include "physics/calibration.hpp"
#include "scene/scene.hpp"

namespace numfrac {

template <int D>
struct Body {
  Particles<D> particles;
  Bonds<D> bonds;
  std::vector<BondType> bond_types;           // law parameters, indexed by Bonds::type; 0 is the default
  std::vector<BondCalibration> calibration;  // per bond type, for reports
  std::vector<std::size_t> group_size;            // particles per scene group
  // Strength factor of each particle for the particle-averaged criterion (disorder); empty = 1.
  std::vector<double> particle_strength_factor;
};

// Throws InputError for scenes that make no particles, groups that select none, and materials the lattice
// cannot represent.
template <int D>
Body<D> build_body(const Scene& scene);

// Particle mass, inertia and radius for a lattice site: mass = density * the lattice's volume per site
// (so the body has the material's density), radius = spacing / 2.
struct SiteProperties {
  double mass, inertia, radius;
};
SiteProperties lattice_site(const Scene& scene, const MaterialSpec& material);

}  // namespace numfrac

// The ocean and bed force fields (ForceField<D>, run/parts/external_forces.hpp) that a scene's [ocean] and [bed]
// tables make: hydrostatic water pressure on the exposed surface (buoyancy and the push on a calving front),
// drag, and basal friction. docs/models/water-pressure.md, drag.md and basal-friction.md give the laws.
#pragma once

#include <memory>
#include <vector>

#include "physics/basal_friction.hpp"
#include "physics/body.hpp"
#include "physics/drag.hpp"
#include "physics/water_pressure.hpp"
#include "run/parts/bond_pass.hpp"
#include "scene/scene.hpp"

namespace numfrac {

template <int D>
class ForceField;

// A lattice body's surface as patches: each lattice direction in which a particle has no live bond (its
// "missing neighbours") is one flat patch of the surface, with the outward normal n (that direction, turned
// with the particle), the centre x + (h/2) n half-way to the missing neighbour, and the area a = 2 D V / (Z h)
// (V the particle's volume m/rho, Z the lattice's coordination, h the spacing). On any flat face of the lattice
// the patches' area vectors sum to the face's area, and over a whole body to zero, so that a linear pressure
// over them integrates exactly (the divergence theorem). With several lattice bodies ([bodies.NAME]) each
// particle takes its material's body's lattice (the reader refuses a material shared by two lattices).
template <int D>
class LatticeSurface {
 public:
  LatticeSurface(const Scene& scene, const Body<D>& body, const BondPass<D>& bonds);
  // The largest lattice spacing (m): no patch centre lies further from its particle than half of it.
  double spacing() const { return spacing_; }
  // The patch's extent along one in-plane direction (m): 2D a / thickness, 3D sqrt(a).
  double patch_width(double area) const;
  // Calls f(n, centre, area) for each patch of owned particle a at the current state; none for an interior
  // particle (every bond alive).
  template <class F>
  void for_each_patch(std::size_t a, F&& f) const;

 private:
  const Body<D>& body_;
  const BondPass<D>& bonds_;
  // Per material: its lattice's nearest-neighbour directions (unit, in the particles' body frame), spacing h,
  // a / V = 2 D / (Z h), and 1/rho.
  std::vector<std::vector<Vec<D>>> directions_;
  std::vector<double> spacing_of_, area_per_volume_, inverse_density_;
  double spacing_ = 0.0, thickness_ = 1.0;
};

// The scene's ocean and bed fields, in this order: water pressure, drag, basal friction (absent ones left out).
template <int D>
std::vector<std::unique_ptr<ForceField<D>>> make_ocean_fields(const Scene& scene, const Body<D>& body,
                                                              const BondPass<D>& bonds);

}  // namespace numfrac

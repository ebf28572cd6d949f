// The ocean and bed force fields (ForceField<D>, run/parts/external_forces.hpp) that a scene's [ocean] and [bed]
// tables make: hydrostatic water pressure on the exposed surface (buoyancy and the push on a calving front),
// drag, and basal friction. docs/models/water-pressure.md, drag.md and basal-friction.md give the laws.
#pragma once

#include <array>
#include <memory>
#include <vector>

#include "physics/basal_friction.hpp"
#include "physics/body.hpp"
#include "physics/drag.hpp"
#include "physics/water_pressure.hpp"
#include "run/parts/bond_pass.hpp"
#include "run/parts/halo.hpp"
#include "scene/scene.hpp"

namespace numfrac {

template <int D>
class ForceField;

// The body's surface as patches, per material: a lattice's or a random packing's.
//
// Lattice: each lattice direction in which a particle has no live bond (its "missing neighbours") is one flat
// patch of the surface, with the outward normal n (that direction, turned with the particle), the centre
// x + (h/2) n half-way to the missing neighbour, and the area a = 2 D V / (Z h) (V the particle's volume m/rho,
// Z the lattice's coordination, h the spacing). On any flat face of the lattice the patches' area vectors sum to
// the face's area, and over a whole body to zero, so that a linear pressure over them integrates exactly (the
// divergence theorem). With several lattice bodies ([bodies.NAME]) each particle takes its material's body's
// lattice (the reader refuses a material shared by two lattices).
//
// Random packing (no lattice directions): each particle has one patch, its area vector A = -G sum_b (x_b - x_a)
// over its live bonds, centred on the particle, with G = V T^-1 the material's fabric tensor inverse (V the
// material's volume sum m/rho, T = sum over its bonds of r r^T at the built state). A bond adds +G r and -G r to
// its ends, so the vectors sum to zero over a body; broken bonds open faces as on a lattice. The water pressure
// on a packing (packing_force) is -p_a A_a with its fabric part made exact. For one material and a linear p,
// -p_a A_a = sum_b (p_a + p_b)/2 G r_ab
// (a pair force per bond, equal and opposite at its ends: the compression the pressure causes, and the push that
// opens a crack) - G T_a grad p (T_a = 1/2 sum_b r_ab r_ab^T, for a linear p), and the second part, a body force
// of volume G T_a that is short of the particle's own V_a where it has fewer bonds than the mean (the surface
// layers), is replaced by -V_a grad p. The pair forces sum to zero, so the resultant on a body is -sum_a V_a grad p
// for any pressure: rho_w g times the submerged share of each particle's volume (a particle whose bonds all broke
// still floats).
template <int D>
class BodySurface {
 public:
  // halo: the sums over ranks of the packings' fabric tensors (null: one rank).
  BodySurface(const Scene& scene, const Body<D>& body, const BondPass<D>& bonds, const Halo<D>* halo);
  // No patch centre lies more than this (m) above or below its particle, nor spans more than this.
  double spacing() const { return spacing_; }
  // The patch's extent along one in-plane direction (m): 2D a / thickness, 3D sqrt(a).
  double patch_width(double area) const;
  // The vertical half-extent (m) over which a patch's pressure is averaged: a lattice patch's own (half its width
  // times sqrt(1 - n_z^2)), a packing particle's radius (the pressure of its column of height 2r).
  double half_extent(std::size_t a, const Vec<D>& n, double area) const;
  // Calls f(n, centre, area) for each patch of owned particle a at the current state; none for an interior
  // lattice particle (every bond alive).
  template <class F>
  void for_each_patch(std::size_t a, F&& f) const;
  // Whether owned particle a is a random packing's (its water pressure is packing_force, not its patch's).
  bool packing(std::size_t a) const { return packing_[body_.particles.material[a]] != 0; }
  // The water pressure's force on owned packing particle a at the current state, pressure(k) the mean pressure
  // (Pa) over particle k's height (k owned or a ghost), gradient = -dp/dz at a (Pa/m, of that mean):
  //   sum over live bonds b of (p_a + p_b)/2 G_ab r_ab  +  V_a gradient e_z,   r_ab = x_b - x_a,
  // G_ab the mean of the two ends' materials' G, V_a = m_a / rho.
  template <class Pressure>
  Vec<D> packing_force(std::size_t a, Pressure&& pressure, double gradient) const;

 private:
  const Body<D>& body_;
  const BondPass<D>& bonds_;
  // Per material: its lattice's nearest-neighbour directions (unit, in the particles' body frame; empty for a
  // packing's), spacing h, a / V = 2 D / (Z h), and 1/rho.
  std::vector<std::vector<Vec<D>>> directions_;
  std::vector<double> spacing_of_, area_per_volume_, inverse_density_;
  std::vector<char> packing_;                      // per material: a packing's (one bond-sum patch per particle)
  std::vector<std::array<double, D * D>> fabric_;  // per packing material: G = V T^-1 (m), row-major
  double spacing_ = 0.0, thickness_ = 1.0;
};

// The scene's ocean and bed fields, in this order: water pressure, drag, basal friction (absent ones left out).
template <int D>
std::vector<std::unique_ptr<ForceField<D>>> make_ocean_fields(const Scene& scene, const Body<D>& body,
                                                              const BondPass<D>& bonds, const Halo<D>* halo = nullptr);

}  // namespace numfrac

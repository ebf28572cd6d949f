// Builders: Scene -> particles on a lattice inside the shape, bonds by proximity, group membership,
// bond-law parameters from the material calibration.
#pragma once

#include <array>
#include <functional>
#include <optional>
#include <vector>

#include "physics/body.hpp"
#include "physics/calibration.hpp"
#include "scene/scene.hpp"

namespace numfrac {

// Throws InputError for scenes that make no particles, groups that select none, and materials the lattice
// cannot represent.
template <int D>
Body<D> build_body(const Scene& scene);

// Lattice sites per cell of a uniform grid (cubes of side cell_side from the shape's bounding box), counted
// without building a particle: what a distributed set-up partitions before any rank builds (docs/parallel.md).
struct LatticeCensus {
  Vec3 lo{};
  double cell_side = 0.0;
  std::array<std::int64_t, 3> dims{1, 1, 1};
  std::vector<std::int64_t> count;  // per cell, x fastest
  std::int64_t sites = 0;
  std::int64_t cell_of(const Vec3& x) const;
};
LatticeCensus lattice_census(const Scene& scene, double cell_side);

// The lattice body's particles whose census cell keep_cell() accepts (global ids as in build_body), with the
// bonds among them. Group sizes count these particles only (the caller sums them over ranks).
template <int D>
Body<D> build_lattice_part(const Scene& scene, const LatticeCensus& census,
                           const std::function<bool(std::int64_t)>& keep_cell);

// Throws InputError naming the first group that selects no particle.
void check_group_sizes(const Scene& scene, const std::vector<std::size_t>& group_size);

// The part of build_body for scenes with several [bodies.NAME] (src/scene/bodies.cpp): each body built
// alone, then joined; the report of each is in Body::bodies.
template <int D>
Body<D> build_bodies(const Scene& scene);

// The part of build_body for scenes with a [packing] (src/scene/packed_body.cpp).
template <int D>
Body<D> build_packed_body(const Scene& scene);

// Particle mass, inertia and radius for a lattice site: mass = density * the lattice's volume per site
// (so the body has the material's density), radius = spacing / 2.
struct SiteProperties {
  double mass, inertia, radius;
};
SiteProperties lattice_site(const Scene& scene, const MaterialSpec& material);

}  // namespace numfrac

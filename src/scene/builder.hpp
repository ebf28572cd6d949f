// Builders: Scene -> particles on a lattice inside the shape, bonds by proximity, group membership,
// bond-law parameters from the material calibration.
#pragma once

#include <array>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "physics/body.hpp"
#include "physics/calibration.hpp"
#include "scene/packing.hpp"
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

// A distributed set-up of an imported particle set (PackingSpec::deferred; src/run/distributed.cpp): what the
// ranks compute together. Each function is collective: every rank calls it, in the same order.
struct PackingCollectives {
  std::function<double(double)> max;                    // the largest value over the ranks
  std::function<void(std::vector<std::int64_t>&)> sum;  // element-wise sums over the ranks, in place
  // A fold in rank order (the ranks' row blocks are in row order): rank 0 applies `step` to `carried`, each
  // later rank to the previous rank's result; every rank returns the last rank's. So a sum over rows keeps the
  // bits of one loop over the whole set.
  std::function<std::vector<double>(std::vector<double>, const std::function<void(std::vector<double>&)>&)> chain;
  // Sums of per-bond terms in the whole body's bond order (by type, then the ends' global ids): `key` gives
  // (type, gid_i, gid_j) per bond, `values` `width` terms per bond, each bond given by one rank. across_types:
  // `width` sums, each over all bonds in that order (one loop over the bonds); else `types` x `width` sums, one
  // per type.
  std::function<std::vector<double>(const std::vector<std::array<std::int64_t, 3>>& key,
                                    const std::vector<double>& values, std::size_t width, std::size_t types,
                                    bool across_types)>
      bond_sums;
  // Throws the same InputError on every rank if any rank has an error (`error` not null): the one with the
  // lowest key (lowest rank on a tie), so that one message names the first bad row or pair.
  std::function<void(const std::string* error, double key)> agree;
};

// The whole set's figures that build_affine_body computes over every row, from the ranks' row blocks (rank r
// holds a contiguous block of rows, the blocks in rank order).
struct ImportedSetFigures {
  std::int64_t rows = 0;
  double bulk_fraction = 0.0;
  bool fraction_estimated_from_all = false;
  double packing_fraction = 0.0;
  Vec3 lo{}, hi{};      // the positions' bounding box
  double margin = 0.0;  // 4 largest radii: interior particles lie that far inside the box
  std::int64_t interior = 0;
  double bulk_volume = 0.0;  // the interior particles' volume (before dividing by the fraction)
  double radius_min = 0.0, radius_max = 0.0, radius_sum = 0.0;
  std::array<double, 5> radius_percentiles{};
};
template <int D>
ImportedSetFigures imported_set_figures(const Scene& scene, const ParticleSet& block, const PackingCollectives& all);

// A rank's part of an imported set: `subset` holds the file's rows of its cells and of the layer of cells around
// them (the bonds' reach), in row order, `global_id` their rows and `owned` which ones it owns. The particles,
// their bonds with an owned end and every bond's law are those build_body gives the whole set, bit for bit.
// Group sizes count the subset (the caller sums owned ones over the ranks); group sets are the subset's.
template <int D>
Body<D> build_imported_part(const Scene& scene, const ParticleSet& subset, const std::vector<std::int64_t>& global_id,
                            const std::vector<std::uint8_t>& owned, const ImportedSetFigures& whole,
                            const PackingCollectives& all);

// Particle mass, inertia and radius for a lattice site: mass = density * the lattice's volume per site
// (so the body has the material's density), radius = spacing / 2.
struct SiteProperties {
  double mass, inertia, radius;
};
SiteProperties lattice_site(const Scene& scene, const MaterialSpec& material);

}  // namespace numfrac

// Periodic lattices (docs/models/periodic.md): the lattice's repeating cell, the checks a periodic scene
// must pass, the bonded pairs across the periodic faces, and the image slots those bonds reach.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "physics/body.hpp"
#include "scene/scene.hpp"

namespace numfrac {

// Edges (m) of the lattice's rectangular repeating cell along x, y, z (builder.cpp lays the sites out so):
// triangular d x sqrt(3) d (two rows), FCC a = sqrt(2) d on each axis, simple cubic d.
Vec3 lattice_cell_edges(LatticeType type, double spacing);

// "" when the box's edge along `axis` is a whole number of lattice cells, else what is wrong and which
// lengths would fit (the scene reader names the key).
std::string periodic_length_problem(const Scene& scene, int axis);

// InputError for the periodic scenes numfrac cannot build: an imported packing or one that does not tile a
// periodic edge, the streamed loads, an edge not longer than two bond reaches (a particle would be bonded to
// two images of one partner).
void check_periodic_scene(const Scene& scene);

// The cell of a periodic scene (the box shape's edges, the shear), for Body::cell.
PeriodicCell periodic_cell_of(const Scene& scene);

// A bonded pair: end j's copy `cells` cell edges away is within reach of end i (cells all 0: no crossing).
struct PeriodicPair {
  std::int32_t i, j;
  std::array<std::int8_t, 3> cells;
};

// All pairs (i < j) of sites closer than `range` directly or across the periodic faces, each once, sorted by
// (i, j).
std::vector<PeriodicPair> periodic_close_pairs(const std::vector<Vec3>& sites, double range, const Scene& scene);

// The shift (m) of the undeformed cell for `cells` edges.
Vec3 periodic_offset(const PeriodicCell& cell, const std::array<std::int8_t, 3>& cells);

// Turns bond k's end j into an image slot where bond_cells[k] is not all 0: one slot per (origin, cells), after
// the owned particles, in (origin global id, cells) order; sets body.cell and body.images.
template <int D>
void attach_periodic_images(Body<D>& body, const PeriodicCell& cell,
                            const std::vector<std::array<std::int8_t, 3>>& bond_cells);

}  // namespace numfrac

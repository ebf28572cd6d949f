// Decomposition of a body across ranks (docs/parallel.md).
// The bond graph (particles as vertices, bonds as edges) is cut by METIS k-way into one part per rank. Above
// `coarsen_above` particles the graph is first coarsened onto the cells of a grid (cells as vertices weighted by
// their particles, edges weighted by the bonds between cells), so the partitioner's cost and memory follow the
// number of cells, not of particles.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "model/vec.hpp"

namespace numfrac {

struct PartitionOptions {
  int parts = 1;
  // Particles above which the graph is coarsened onto grid cells of about `particles_per_cell` particles
  // (fewer when that would leave less than 32 cells per part).
  std::size_t coarsen_above = 2'000'000;
  std::size_t particles_per_cell = 64;
};

struct PartitionResult {
  std::vector<int> owner;  // per particle (global id order): its part
  bool coarsened = false;
  std::size_t graph_vertices = 0;
  std::int64_t edge_cut = 0;  // bonds whose ends are in different parts
  double seconds = 0.0;
};

// positions: particle centres (m); bond_i/bond_j: the ends of every bond (particle indices). Deterministic: the
// same input gives the same parts on any machine and rank count (METIS with a fixed seed, one thread).
PartitionResult partition_bond_graph(const std::vector<Vec3>& positions, const std::vector<std::int32_t>& bond_i,
                                     const std::vector<std::int32_t>& bond_j, const PartitionOptions& options);

}  // namespace numfrac

namespace numfrac {

// Parts for the cells of a grid (count[c] particles in cell c, dims cells along x, y, z, x fastest), cut by
// METIS on the graph of occupied cells (each linked to its occupied neighbours, face, edge and corner,
// weighted by the smaller count). Returns the part of every cell; empty cells get -1.
std::vector<int> partition_cells(const std::vector<std::int64_t>& count, const std::array<std::int64_t, 3>& dims,
                                 int parts);

// What a partition costs each rank: `numfrac partition` prints it; docs/parallel.md predicts scaling from it.
struct PartStatistics {
  std::vector<std::size_t> owned, bonds, interior_bonds, bond_ghosts, contact_ghosts, neighbours;
  // Values (8 bytes each) a rank receives per step in the ghost update: ghosts x state values.
  std::vector<std::size_t> halo_bytes;
};

// contact_reach: 0 without contacts, else the contact ghosts' reach (2 largest radii + skin, m): the particles
// of other parts within it of a part's owned bounding box and in a cell (of side reach) next to one holding a
// particle of that part, as Domain::rebuild_contact_ghosts selects them.
// state_values: doubles per ghost per update (2D 6, 3D 13).
PartStatistics partition_statistics(const std::vector<Vec3>& positions, int dimension,
                                    const std::vector<std::int32_t>& bond_i, const std::vector<std::int32_t>& bond_j,
                                    const std::vector<int>& owner, int parts, double contact_reach, int state_values);

}  // namespace numfrac

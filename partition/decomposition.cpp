#include "partition/decomposition.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>
#include <unordered_map>

#include <metis.h>

namespace numfrac {
namespace {

// CSR graph for METIS from an edge list (both directions, duplicates merged into weights, self-loops dropped).
struct Graph {
  std::vector<idx_t> xadj, adjncy, adjwgt, vwgt;
};

Graph make_graph(std::size_t n, const std::vector<std::int64_t>& ea, const std::vector<std::int64_t>& eb,
                 std::vector<idx_t> vertex_weight, const std::vector<idx_t>& edge_weight = {}) {
  struct Edge {
    std::int64_t from, to;
    idx_t weight;
  };
  std::vector<Edge> edges;
  edges.reserve(2 * ea.size());
  for (std::size_t k = 0; k < ea.size(); ++k) {
    if (ea[k] == eb[k]) continue;
    const idx_t w = edge_weight.empty() ? 1 : edge_weight[k];
    edges.push_back({ea[k], eb[k], w});
    edges.push_back({eb[k], ea[k], w});
  }
  std::sort(edges.begin(), edges.end(),
            [](const Edge& x, const Edge& y) { return x.from != y.from ? x.from < y.from : x.to < y.to; });
  Graph g;
  g.xadj.assign(n + 1, 0);
  for (std::size_t e = 0; e < edges.size();) {
    std::size_t f = e;
    idx_t w = 0;
    while (f < edges.size() && edges[f].from == edges[e].from && edges[f].to == edges[e].to) w += edges[f++].weight;
    g.adjncy.push_back(static_cast<idx_t>(edges[e].to));
    g.adjwgt.push_back(w);
    ++g.xadj[static_cast<std::size_t>(edges[e].from) + 1];
    e = f;
  }
  std::partial_sum(g.xadj.begin(), g.xadj.end(), g.xadj.begin());
  g.vwgt = std::move(vertex_weight);
  return g;
}

std::vector<idx_t> metis_parts(Graph& g, int parts) {
  idx_t n = static_cast<idx_t>(g.xadj.size() - 1);
  std::vector<idx_t> part(static_cast<std::size_t>(n), 0);
  if (parts <= 1 || n == 0) return part;
  if (n < parts) {
    // Fewer vertices than parts: one vertex each, the rest of the parts empty.
    for (idx_t v = 0; v < n; ++v) part[static_cast<std::size_t>(v)] = v;
    return part;
  }
  idx_t ncon = 1, nparts = parts, objval = 0;
  idx_t options[METIS_NOPTIONS];
  METIS_SetDefaultOptions(options);
  options[METIS_OPTION_SEED] = 20261216;
  options[METIS_OPTION_CONTIG] = 0;
  options[METIS_OPTION_UFACTOR] = 30;  // 3 % imbalance allowed (METIS' default for k-way)
  const int status = METIS_PartGraphKway(&n, &ncon, g.xadj.data(), g.adjncy.data(), g.vwgt.data(), nullptr,
                                         g.adjwgt.empty() ? nullptr : g.adjwgt.data(), &nparts, nullptr, nullptr,
                                         options, &objval, part.data());
  if (status != METIS_OK)
    throw std::runtime_error("METIS_PartGraphKway failed (status " + std::to_string(status) + ") for " +
                             std::to_string(parts) + " parts of " + std::to_string(n) + " vertices");
  return part;
}

}  // namespace

PartitionResult partition_bond_graph(const std::vector<Vec3>& positions, const std::vector<std::int32_t>& bond_i,
                                     const std::vector<std::int32_t>& bond_j, const PartitionOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t n = positions.size();
  PartitionResult result;
  result.owner.assign(n, 0);
  if (options.parts > 1 && n > 0) {
    std::vector<std::int64_t> ea(bond_i.begin(), bond_i.end()), eb(bond_j.begin(), bond_j.end());
    if (n <= options.coarsen_above) {
      // Vertex weight: 1 + the particle's bonds (the work of its gather and integration, roughly).
      std::vector<idx_t> weight(n, 1);
      for (std::size_t k = 0; k < bond_i.size(); ++k) {
        ++weight[static_cast<std::size_t>(bond_i[k])];
        ++weight[static_cast<std::size_t>(bond_j[k])];
      }
      Graph g = make_graph(n, ea, eb, std::move(weight));
      const std::vector<idx_t> part = metis_parts(g, options.parts);
      for (std::size_t a = 0; a < n; ++a) result.owner[a] = static_cast<int>(part[a]);
      result.graph_vertices = n;
    } else {
      // Cells of a grid hold about particles_per_cell particles each; cells are the vertices.
      Vec3 lo = positions[0], hi = positions[0];
      for (const Vec3& x : positions)
        for (int c = 0; c < 3; ++c) {
          lo[c] = std::min(lo[c], x[c]);
          hi[c] = std::max(hi[c], x[c]);
        }
      int dims_used = 0;
      double volume = 1.0;
      for (int c = 0; c < 3; ++c)
        if (hi[c] > lo[c]) {
          ++dims_used;
          volume *= hi[c] - lo[c];
        }
      // At least 32 cells per part, so that cells stay small against a part and METIS can balance them.
      const double cells_wanted =
          std::min(double(n), std::max({1.0, double(n) / double(options.particles_per_cell), 32.0 * options.parts}));
      const double side = dims_used ? std::pow(volume / cells_wanted, 1.0 / dims_used) : 1.0;
      std::array<std::int64_t, 3> dims{1, 1, 1};
      for (int c = 0; c < 3; ++c)
        if (hi[c] > lo[c]) dims[c] = std::max<std::int64_t>(1, static_cast<std::int64_t>((hi[c] - lo[c]) / side) + 1);
      std::vector<std::int64_t> cell_key(n);
      for (std::size_t a = 0; a < n; ++a) {
        std::int64_t key = 0;
        for (int c = 2; c >= 0; --c) {
          const auto q =
              std::clamp<std::int64_t>(static_cast<std::int64_t>((positions[a][c] - lo[c]) / side), 0, dims[c] - 1);
          key = key * dims[c] + q;
        }
        cell_key[a] = key;
      }
      // Number the occupied cells in key order.
      std::vector<std::int64_t> keys(cell_key);
      std::sort(keys.begin(), keys.end());
      keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
      std::vector<std::int64_t> vertex(n);
      std::vector<idx_t> weight(keys.size(), 0);
      for (std::size_t a = 0; a < n; ++a) {
        vertex[a] = std::lower_bound(keys.begin(), keys.end(), cell_key[a]) - keys.begin();
        ++weight[static_cast<std::size_t>(vertex[a])];
      }
      for (std::size_t k = 0; k < ea.size(); ++k) {
        weight[static_cast<std::size_t>(vertex[static_cast<std::size_t>(ea[k])])] += 1;
        ea[k] = vertex[static_cast<std::size_t>(ea[k])];
        eb[k] = vertex[static_cast<std::size_t>(eb[k])];
      }
      Graph g = make_graph(keys.size(), ea, eb, std::move(weight));
      const std::vector<idx_t> part = metis_parts(g, options.parts);
      for (std::size_t a = 0; a < n; ++a) result.owner[a] = static_cast<int>(part[static_cast<std::size_t>(vertex[a])]);
      result.coarsened = true;
      result.graph_vertices = keys.size();
    }
  }
  for (std::size_t k = 0; k < bond_i.size(); ++k)
    if (result.owner[static_cast<std::size_t>(bond_i[k])] != result.owner[static_cast<std::size_t>(bond_j[k])])
      ++result.edge_cut;
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

}  // namespace numfrac

namespace numfrac {

std::vector<int> partition_cells(const std::vector<std::int64_t>& count, const std::array<std::int64_t, 3>& dims,
                                 int parts) {
  std::vector<std::int64_t> vertex(count.size(), -1);
  std::vector<idx_t> weight;
  for (std::size_t c = 0; c < count.size(); ++c)
    if (count[c] > 0) {
      vertex[c] = static_cast<std::int64_t>(weight.size());
      weight.push_back(static_cast<idx_t>(count[c]));
    }
  std::vector<std::int64_t> ea, eb;
  std::vector<idx_t> ew;
  for (std::int64_t z = 0; z < dims[2]; ++z)
    for (std::int64_t y = 0; y < dims[1]; ++y)
      for (std::int64_t x = 0; x < dims[0]; ++x) {
        const auto c = static_cast<std::size_t>((z * dims[1] + y) * dims[0] + x);
        if (vertex[c] < 0) continue;
        for (std::int64_t dz = -1; dz <= 1; ++dz)
          for (std::int64_t dy = -1; dy <= 1; ++dy)
            for (std::int64_t dx = -1; dx <= 1; ++dx) {
              const std::int64_t X = x + dx, Y = y + dy, Z = z + dz;
              if (X < 0 || Y < 0 || Z < 0 || X >= dims[0] || Y >= dims[1] || Z >= dims[2]) continue;
              const auto d = static_cast<std::size_t>((Z * dims[1] + Y) * dims[0] + X);
              if (d <= c || vertex[d] < 0) continue;
              ea.push_back(vertex[c]);
              eb.push_back(vertex[d]);
              ew.push_back(static_cast<idx_t>(std::max<std::int64_t>(1, std::min(count[c], count[d]))));
            }
      }
  Graph g = make_graph(weight.size(), ea, eb, weight, ew);
  const std::vector<idx_t> part = metis_parts(g, parts);
  std::vector<int> cell_part(count.size(), -1);
  for (std::size_t c = 0; c < count.size(); ++c)
    if (vertex[c] >= 0) cell_part[c] = static_cast<int>(part[static_cast<std::size_t>(vertex[c])]);
  return cell_part;
}

PartStatistics partition_statistics(const std::vector<Vec3>& positions, int dimension,
                                    const std::vector<std::int32_t>& bond_i, const std::vector<std::int32_t>& bond_j,
                                    const std::vector<int>& owner, int parts, double contact_reach, int state_values) {
  const auto P = static_cast<std::size_t>(parts);
  const std::size_t n = positions.size();
  PartStatistics s;
  s.owned.assign(P, 0);
  s.bonds.assign(P, 0);
  s.interior_bonds.assign(P, 0);
  s.bond_ghosts.assign(P, 0);
  s.contact_ghosts.assign(P, 0);
  s.neighbours.assign(P, 0);
  s.halo_bytes.assign(P, 0);
  for (std::size_t a = 0; a < n; ++a) ++s.owned[static_cast<std::size_t>(owner[a])];
  std::vector<std::pair<int, std::int32_t>> ghost;  // (part, particle)
  for (std::size_t k = 0; k < bond_i.size(); ++k) {
    const int oi = owner[static_cast<std::size_t>(bond_i[k])], oj = owner[static_cast<std::size_t>(bond_j[k])];
    ++s.bonds[static_cast<std::size_t>(oi)];
    if (oi == oj) {
      ++s.interior_bonds[static_cast<std::size_t>(oi)];
      continue;
    }
    ++s.bonds[static_cast<std::size_t>(oj)];
    ghost.emplace_back(oi, bond_j[k]);
    ghost.emplace_back(oj, bond_i[k]);
  }
  std::sort(ghost.begin(), ghost.end());
  ghost.erase(std::unique(ghost.begin(), ghost.end()), ghost.end());
  for (const auto& [part, particle] : ghost) ++s.bond_ghosts[static_cast<std::size_t>(part)];
  // Contact ghosts: a grid of cells of side `reach` finds the particles near each part's box.
  std::vector<std::vector<std::int32_t>> contact(P);
  if (contact_reach > 0.0 && n > 0) {
    std::vector<Vec3> lo(P, Vec3{HUGE_VAL, HUGE_VAL, HUGE_VAL}), hi(P, Vec3{-HUGE_VAL, -HUGE_VAL, -HUGE_VAL});
    Vec3 body_lo = positions[0], body_hi = positions[0];
    for (std::size_t a = 0; a < n; ++a) {
      const auto r = static_cast<std::size_t>(owner[a]);
      for (int c = 0; c < 3; ++c) {
        lo[r][c] = std::min(lo[r][c], positions[a][c]);
        hi[r][c] = std::max(hi[r][c], positions[a][c]);
        body_lo[c] = std::min(body_lo[c], positions[a][c]);
        body_hi[c] = std::max(body_hi[c], positions[a][c]);
      }
    }
    std::array<std::int64_t, 3> dims{1, 1, 1};
    for (int c = 0; c < dimension; ++c)
      dims[c] = std::max<std::int64_t>(1, static_cast<std::int64_t>((body_hi[c] - body_lo[c]) / contact_reach) + 1);
    auto cell_coord = [&](double x, int c) {
      return std::clamp<std::int64_t>(static_cast<std::int64_t>(std::floor((x - body_lo[c]) / contact_reach)), 0,
                                      dims[c] - 1);
    };
    std::vector<std::int64_t> key(n);
    for (std::size_t a = 0; a < n; ++a)
      key[a] = (cell_coord(positions[a][2], 2) * dims[1] + cell_coord(positions[a][1], 1)) * dims[0] +
               cell_coord(positions[a][0], 0);
    std::vector<std::int32_t> sorted(n);
    std::iota(sorted.begin(), sorted.end(), 0);
    std::sort(sorted.begin(), sorted.end(), [&](std::int32_t x, std::int32_t y) {
      return key[static_cast<std::size_t>(x)] < key[static_cast<std::size_t>(y)];
    });
    std::vector<std::int64_t> sorted_key(n);
    for (std::size_t q = 0; q < n; ++q) sorted_key[q] = key[static_cast<std::size_t>(sorted[q])];
    // The cell rule of Domain::rebuild_contact_ghosts: particle a (of part o) goes to part r only if one of
    // the 3^D cells of side reach around it holds a particle of r within reach of o's box.
    const double side = contact_reach * (1.0 + 1e-9);
    using CellKey = std::array<std::int64_t, 3>;
    auto fine_cell = [&](const Vec3& x) {
      CellKey k{0, 0, 0};
      for (int c = 0; c < dimension; ++c) k[c] = static_cast<std::int64_t>(std::floor(x[c] / side));
      return k;
    };
    std::vector<std::pair<CellKey, std::int32_t>> by_fine_cell(n);
    for (std::size_t a = 0; a < n; ++a) by_fine_cell[a] = {fine_cell(positions[a]), static_cast<std::int32_t>(a)};
    std::sort(by_fine_cell.begin(), by_fine_cell.end());
    auto near_part_box = [&](std::size_t part, const Vec3& x) {
      bool near = true;
      for (int c = 0; c < dimension && near; ++c)
        near = x[c] >= lo[part][c] - contact_reach && x[c] <= hi[part][c] + contact_reach;
      return near;
    };
    auto touches_part = [&](std::int32_t a, std::size_t r) {
      const auto o = static_cast<std::size_t>(owner[static_cast<std::size_t>(a)]);
      const CellKey home = fine_cell(positions[static_cast<std::size_t>(a)]);
      const std::int64_t reach_z = dimension == 3 ? 1 : 0;
      for (std::int64_t dz = -reach_z; dz <= reach_z; ++dz)
        for (std::int64_t dy = -1; dy <= 1; ++dy)
          for (std::int64_t dx = -1; dx <= 1; ++dx) {
            const CellKey k{home[0] + dx, home[1] + dy, home[2] + dz};
            auto q = std::lower_bound(by_fine_cell.begin(), by_fine_cell.end(), std::make_pair(k, std::int32_t{-1}));
            for (; q != by_fine_cell.end() && q->first == k; ++q) {
              const auto b = static_cast<std::size_t>(q->second);
              if (static_cast<std::size_t>(owner[b]) == r && near_part_box(o, positions[b])) return true;
            }
          }
      return false;
    };
    std::size_t ghost_at = 0;
    for (std::size_t r = 0; r < P; ++r) {
      if (s.owned[r] == 0) continue;
      std::vector<std::int32_t> bonded;
      while (ghost_at < ghost.size() && static_cast<std::size_t>(ghost[ghost_at].first) == r)
        bonded.push_back(ghost[ghost_at++].second);
      std::array<std::int64_t, 3> from{0, 0, 0}, to{0, 0, 0};
      for (int c = 0; c < dimension; ++c) {
        from[c] = cell_coord(lo[r][c] - contact_reach, c);
        to[c] = cell_coord(hi[r][c] + contact_reach, c);
      }
      for (std::int64_t z = from[2]; z <= to[2]; ++z)
        for (std::int64_t y = from[1]; y <= to[1]; ++y) {
          const std::int64_t row_begin = (z * dims[1] + y) * dims[0] + from[0],
                             row_end = (z * dims[1] + y) * dims[0] + to[0];
          auto q = std::lower_bound(sorted_key.begin(), sorted_key.end(), row_begin) - sorted_key.begin();
          for (; q < static_cast<std::ptrdiff_t>(n) && sorted_key[static_cast<std::size_t>(q)] <= row_end; ++q) {
            const std::int32_t a = sorted[static_cast<std::size_t>(q)];
            if (static_cast<std::size_t>(owner[static_cast<std::size_t>(a)]) == r) continue;
            bool near = true;
            for (int c = 0; c < dimension && near; ++c)
              near = positions[static_cast<std::size_t>(a)][c] >= lo[r][c] - contact_reach &&
                     positions[static_cast<std::size_t>(a)][c] <= hi[r][c] + contact_reach;
            if (near && !std::binary_search(bonded.begin(), bonded.end(), a) && touches_part(a, r))
              contact[r].push_back(a);
          }
        }
      s.contact_ghosts[r] = contact[r].size();
    }
  }
  // Neighbours: the parts a part receives ghosts from (the update is symmetric for bond ghosts).
  std::vector<std::vector<int>> from(P);
  for (const auto& [part, particle] : ghost)
    from[static_cast<std::size_t>(part)].push_back(owner[static_cast<std::size_t>(particle)]);
  for (std::size_t r = 0; r < P; ++r) {
    for (const std::int32_t a : contact[r]) from[r].push_back(owner[static_cast<std::size_t>(a)]);
    std::sort(from[r].begin(), from[r].end());
    from[r].erase(std::unique(from[r].begin(), from[r].end()), from[r].end());
    s.neighbours[r] = from[r].size();
    s.halo_bytes[r] =
        (s.bond_ghosts[r] + s.contact_ghosts[r]) * static_cast<std::size_t>(state_values) * sizeof(double);
  }
  return s;
}

}  // namespace numfrac

// Contact detection and contact forces.
// Detection: particles are binned into cubic cells of side >= the largest contact reach (counting sort, O(N));
// each particle's candidates are the particles of higher global id in its own and neighbouring cells closer
// than r_i + r_j + skin; on a rank, pairs of two ghosts are left out. The list (a Verlet list) keeps only the
// candidates that can touch: pairs without a bond, or whose bond is broken. A pair joined by a live bond is
// left out (an intact solid's candidates are nearly all bonded neighbours, so the list holds what its cracks
// hold, not what the body holds); when that bond breaks its pair is added to the list at the next evaluation.
// The list is rebuilt only when some particle has moved more than half the skin since the last build, so
// between rebuilds no pair can come into contact unseen. Bonds never heal, so a listed pair stays unbonded.
// Forces: each listed pair is evaluated once into a per-pair result; each particle sums its pairs in a fixed
// order (a CSR of particle -> pairs, by partner global id), so results are bit-identical for any thread
// count and any partition across ranks, as for bonds.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "kernels/gather.hpp"
#include "kernels/reduce.hpp"
#include "model/bonds.hpp"
#include "model/particles.hpp"
#include "model/periodic.hpp"
#include "physics/basal_friction.hpp"
#include "physics/contact.hpp"

namespace numfrac {

// Particles binned into a grid of cells at least `cell` wide (counting sort): cell c holds
// sorted[cell_start[c] .. cell_start[c+1]). Cells are merged when sparse, so memory stays O(N).
template <int D>
struct CellGrid {
  std::array<std::int64_t, 3> dims{1, 1, 1};
  std::array<double, 3> size{1, 1, 1};  // m, per axis
  std::array<double, 3> lo{0, 0, 0};    // m
  std::vector<std::size_t> cell_start;
  std::vector<std::uint32_t> sorted;

  std::int64_t coordinate(const Vec<D>& x, int c) const {
    return std::clamp<std::int64_t>(static_cast<std::int64_t>((x[c] - lo[c]) / size[c]), 0, dims[c] - 1);
  }
  std::size_t index(const std::array<std::int64_t, 3>& q) const {
    return static_cast<std::size_t>((q[2] * dims[1] + q[1]) * dims[0] + q[0]);
  }
  std::size_t cells() const { return static_cast<std::size_t>(dims[0] * dims[1] * dims[2]); }
};

template <int D>
void bin_points(const std::vector<Vec<D>>& position, double cell, CellGrid<D>& grid) {
  const std::size_t n = position.size();
  Vec<D> lo, hi;
  for (int c = 0; c < D; ++c) lo[c] = hi[c] = n ? position[0][c] : 0.0;
  for (std::size_t a = 0; a < n; ++a)
    for (int c = 0; c < D; ++c) {
      lo[c] = std::min(lo[c], position[a][c]);
      hi[c] = std::max(hi[c], position[a][c]);
    }
  grid.dims = {1, 1, 1};
  grid.size = {1, 1, 1};
  grid.lo = {0, 0, 0};
  // Capped at 2^20 cells per axis (a body that has flown apart gets coarser cells, still correct).
  for (int c = 0; c < D; ++c)
    grid.dims[c] = std::clamp<std::int64_t>(static_cast<std::int64_t>((hi[c] - lo[c]) / cell) + 1, 1, 1 << 20);
  while (grid.dims[0] * grid.dims[1] * grid.dims[2] > static_cast<std::int64_t>(4 * n + 64))
    for (int c = 0; c < D; ++c) grid.dims[c] = std::max<std::int64_t>(1, (grid.dims[c] + 1) / 2);
  for (int c = 0; c < D; ++c) {
    grid.lo[c] = lo[c];
    grid.size[c] = std::max(cell, (hi[c] - lo[c]) / double(grid.dims[c]) * (1.0 + 1e-12));
  }
  const std::size_t cells = grid.cells();
  grid.cell_start.assign(cells + 1, 0);
  std::vector<std::uint32_t> cell_of(n);
  for (std::size_t a = 0; a < n; ++a) {
    std::array<std::int64_t, 3> q{0, 0, 0};
    for (int c = 0; c < D; ++c) q[c] = grid.coordinate(position[a], c);
    cell_of[a] = static_cast<std::uint32_t>(grid.index(q));
    ++grid.cell_start[cell_of[a] + 1];
  }
  for (std::size_t c = 0; c < cells; ++c) grid.cell_start[c + 1] += grid.cell_start[c];
  grid.sorted.resize(n);
  std::vector<std::size_t> fill(grid.cell_start.begin(), grid.cell_start.end() - 1);
  for (std::size_t a = 0; a < n; ++a) grid.sorted[fill[cell_of[a]]++] = static_cast<std::uint32_t>(a);
}

template <int D>
void bin_particles(const Particles<D>& p, double cell, CellGrid<D>& grid) {
  bin_points(p.position, cell, grid);
}

// Contacts across periodic faces (docs/models/periodic.md): a pair's end j is then read `cells` whole cells
// away (model/periodic.hpp, image_shift), and the search runs over the particles' primary copies in the cell
// and the copies of them within reach of it. The image slots of bonds (one per bond across a face) take no
// part: their origin stands for them. Null where the body has no periodic axis (the plain path, unchanged).
template <int D>
struct PeriodicContacts {
  const PeriodicCell* cell = nullptr;
  std::vector<std::int32_t> origin;               // per local particle: itself, or an image slot's origin
  std::vector<std::array<std::int8_t, 3>> cells;  // per local particle: 0, or an image slot's cells
  bool is_image(std::size_t a) const { return static_cast<std::size_t>(origin[a]) != a; }
};

template <int D>
PeriodicContacts<D> periodic_contacts(const Particles<D>& p, const PeriodicCell& cell,
                                      const std::vector<PeriodicImage>& images) {
  PeriodicContacts<D> out;
  out.cell = &cell;
  out.origin.resize(p.size());
  for (std::size_t a = 0; a < p.size(); ++a) out.origin[a] = static_cast<std::int32_t>(a);
  out.cells.assign(p.size(), {});
  for (const PeriodicImage& image : images) {
    out.origin[static_cast<std::size_t>(image.slot)] = image.origin;
    out.cells[static_cast<std::size_t>(image.slot)] = image.cells;
  }
  return out;
}

using PeriodicCells = std::array<std::int8_t, 3>;
inline PeriodicCells negated(const PeriodicCells& m) {
  return {static_cast<std::int8_t>(-m[0]), static_cast<std::int8_t>(-m[1]), static_cast<std::int8_t>(-m[2])};
}

template <int D>
struct ContactList {
  // The pairs that can touch, by i then gid(j) as built, then the pairs of bonds broken since the build.
  std::vector<std::uint32_t> i, j;         // local indices, gid(i) < gid(j)
  std::vector<std::int64_t> bond;          // the (broken) bond between the ends, -1 for none
  std::vector<ContactState<D>> history;    // the contact's springs
  std::vector<std::uint8_t> touching;      // in contact at the last evaluation
  std::vector<std::int64_t> gid_i, gid_j;  // global ids of the ends (carrying springs over a rebuild)
  // Periodic cells only: per pair, the whole cells end j is read at (x_j + F (m L)); empty otherwise.
  std::vector<PeriodicCells> cells;
  double shear_at_build = 0.0;  // the cell's shear strain at the build
  int reach_cells_y = 1;        // the largest |m_y| a pair within reach can have (images across y drift)
  // particle -> pairs CSR (both ends), for the deterministic gather
  std::vector<std::size_t> offset;
  std::vector<std::uint32_t> pair;
  std::vector<std::uint8_t> is_end_j;
  std::vector<std::uint8_t> bond_seen_broken;  // per bond: broken when the list last took breaks in
  std::vector<Vec<D>> position_at_build;
  double skin = 0.0;  // m
  std::int64_t builds = 0;
  std::int64_t bond_version = -1;     // the bond_alive version the list has taken in (-1: not yet)
  std::size_t bonded_candidates = 0;  // pairs within reach at the build left out for their live bond
  std::size_t size() const { return i.size(); }
};

// Index of the bond (live or broken) between local particles a and b, or -1 (a's bonds: a dozen at most). A pair
// with a broken bond and one made at run time (freezing at a distance) gives the live one.
template <int D>
std::int64_t find_bond(const BondAdjacency& adj, const Bonds<D>& bonds, std::size_t a, std::size_t b) {
  std::int64_t found = -1;
  for (std::size_t s = adj.offset[a]; s < adj.offset[a + 1]; ++s) {
    const auto k = static_cast<std::size_t>(adj.bond[s]);
    if (static_cast<std::size_t>(adj.is_end_j[s] ? bonds.i[k] : bonds.j[k]) != b) continue;
    if (bonds.alive[k]) return static_cast<std::int64_t>(k);
    found = static_cast<std::int64_t>(k);
  }
  return found;
}

// The same across periodic faces: the bond (live or broken) between a and b read `m` cells away, or -1.
template <int D>
std::int64_t find_bond(const BondAdjacency& adj, const Bonds<D>& bonds, std::size_t a, std::size_t b,
                       const PeriodicCells& m, const PeriodicContacts<D>& periodic) {
  for (std::size_t s = adj.offset[a]; s < adj.offset[a + 1]; ++s) {
    const auto k = static_cast<std::size_t>(adj.bond[s]);
    const auto j = static_cast<std::size_t>(bonds.j[k]);
    // a is end i: its partner is end j's origin, `cells` away; a is end j (or its image): end i, -cells away.
    const bool match = adj.is_end_j[s] ? static_cast<std::size_t>(bonds.i[k]) == b && negated(periodic.cells[j]) == m
                                       : static_cast<std::size_t>(periodic.origin[j]) == b && periodic.cells[j] == m;
    if (match) return static_cast<std::int64_t>(k);
  }
  return -1;
}

// The particle -> pairs CSR of `list` over n particles, each particle's pairs by partner global id.
template <int D>
void index_pairs_by_particle(const std::vector<std::int64_t>& gid, std::size_t n, ContactList<D>& list) {
  const std::size_t pairs = list.size();
  list.offset.assign(n + 1, 0);
  for (std::size_t s = 0; s < pairs; ++s) {
    ++list.offset[list.i[s] + 1];
    ++list.offset[list.j[s] + 1];
  }
  for (std::size_t a = 0; a < n; ++a) list.offset[a + 1] += list.offset[a];
  list.pair.resize(2 * pairs);
  list.is_end_j.resize(2 * pairs);
  {
    std::vector<std::size_t> fill(list.offset.begin(), list.offset.end() - 1);
    for (std::size_t s = 0; s < pairs; ++s) {
      list.pair[fill[list.i[s]]] = static_cast<std::uint32_t>(s);
      list.is_end_j[fill[list.i[s]]++] = 0;
      list.pair[fill[list.j[s]]] = static_cast<std::uint32_t>(s);
      list.is_end_j[fill[list.j[s]]++] = 1;
    }
  }
#pragma omp parallel for schedule(dynamic, 256)
  for (std::size_t a = 0; a < n; ++a) {
    const std::size_t begin = list.offset[a], end = list.offset[a + 1];
    auto partner = [&](std::size_t e) { return gid[list.is_end_j[e] ? list.i[list.pair[e]] : list.j[list.pair[e]]]; };
    bool sorted_already = true;
    for (std::size_t e = begin + 1; e < end && sorted_already; ++e) sorted_already = partner(e - 1) < partner(e);
    if (sorted_already) continue;
    std::vector<std::pair<std::int64_t, std::size_t>> order;
    for (std::size_t e = begin; e < end; ++e) order.emplace_back(partner(e), e);
    std::sort(order.begin(), order.end());
    std::vector<std::uint32_t> pair_sorted;
    std::vector<std::uint8_t> end_sorted;
    for (const auto& o : order) {
      pair_sorted.push_back(list.pair[o.second]);
      end_sorted.push_back(list.is_end_j[o.second]);
    }
    std::copy(pair_sorted.begin(), pair_sorted.end(), list.pair.begin() + static_cast<std::ptrdiff_t>(begin));
    std::copy(end_sorted.begin(), end_sorted.end(), list.is_end_j.begin() + static_cast<std::ptrdiff_t>(begin));
  }
}

// n_owned: pairs need at least one end below it (the rank's own particles; all of them on one rank).
// Pairs joined by a live bond (bonds.alive) are left out. periodic: the cell's faces join (null: none).
template <int D>
void build_contact_list(const Particles<D>& p, const BondAdjacency& adj, const Bonds<D>& bonds, double skin,
                        ContactList<D>& list, std::size_t n_owned, const PeriodicContacts<D>* periodic = nullptr) {
  const std::size_t n = p.size();
  const std::vector<std::int64_t>& gid = p.global_id;
  double max_radius = 0.0;
  for (std::size_t a = 0; a < n; ++a) max_radius = std::max(max_radius, p.radius[a]);
  const double search = 2.0 * max_radius + skin;
  // The points binned: the particles themselves, or across periodic faces every particle's primary copy
  // (x + F (n L), moved into the cell) and its copies within reach of the cell, each with its cells.
  std::vector<Vec<D>> copies;
  std::vector<std::uint32_t> copy_of;
  std::vector<PeriodicCells> copy_cells, primary_cells;
  std::vector<Vec<D>> primary;
  int reach_cells_y = 1;
  if (periodic) {
    const CellFrame<D> frame(*periodic->cell, search);
    primary.resize(n);
    primary_cells.resize(n);
    int largest_y = 0;
    for (std::size_t b = 0; b < n; ++b) {
      if (periodic->is_image(b)) continue;
      Vec3 s = frame.fractional(p.position[b]);
      const PeriodicCells n1 = frame.primary(s);
      for (int k = 0; k < D; ++k) s[k] += n1[k];
      primary_cells[b] = n1;
      primary[b] = p.position[b] + image_shift<D>(*periodic->cell, n1);
      largest_y = std::max(largest_y, std::abs(static_cast<int>(n1[1])));
      frame.for_each_copy(s, [&](const PeriodicCells& e) {
        PeriodicCells t = n1;
        for (int k = 0; k < 3; ++k) t[k] = static_cast<std::int8_t>(t[k] + e[k]);
        copies.push_back(p.position[b] + image_shift<D>(*periodic->cell, t));
        copy_of.push_back(static_cast<std::uint32_t>(b));
        copy_cells.push_back(t);
      });
    }
    reach_cells_y = 2 * largest_y + 1;
  }
  const std::vector<Vec<D>>& points = periodic ? copies : p.position;
  const std::vector<Vec<D>>& home_position = periodic ? primary : p.position;
  CellGrid<D> grid;
  bin_points(points, search, grid);
  // emit(b, bond, cells) for each candidate b of a; returns how many were left out for a live bond.
  auto visit = [&](std::size_t a, auto&& emit) {
    std::size_t bonded = 0;
    if (periodic && periodic->is_image(a)) return bonded;
    std::array<std::int64_t, 3> home{0, 0, 0};
    for (int c = 0; c < D; ++c) home[c] = grid.coordinate(home_position[a], c);
    const std::int64_t reach_z = D == 3 ? 1 : 0;
    for (std::int64_t dz = -reach_z; dz <= reach_z; ++dz)
      for (std::int64_t dy = -1; dy <= 1; ++dy)
        for (std::int64_t dx = -1; dx <= 1; ++dx) {
          const std::array<std::int64_t, 3> q{home[0] + dx, home[1] + dy, home[2] + dz};
          bool inside = true;
          for (int c = 0; c < 3; ++c) inside = inside && q[c] >= 0 && q[c] < grid.dims[c];
          if (!inside) continue;
          const std::size_t id = grid.index(q);
          for (std::size_t s = grid.cell_start[id]; s < grid.cell_start[id + 1]; ++s) {
            const std::size_t point = grid.sorted[s];
            const std::size_t b = periodic ? copy_of[point] : point;
            if (gid[b] <= gid[a] || (a >= n_owned && b >= n_owned)) continue;
            const Vec<D> d = points[point] - home_position[a];
            const double reach = p.radius[a] + p.radius[b] + skin;
            if (!(dot(d, d) < reach * reach)) continue;
            PeriodicCells m{};
            if (periodic)
              for (int k = 0; k < 3; ++k) m[k] = static_cast<std::int8_t>(copy_cells[point][k] - primary_cells[a][k]);
            const std::int64_t k = periodic ? find_bond(adj, bonds, a, b, m, *periodic) : find_bond(adj, bonds, a, b);
            if (k >= 0 && bonds.alive[static_cast<std::size_t>(k)]) {
              ++bonded;
              continue;
            }
            emit(b, k, m);
          }
        }
    return bonded;
  };
  // Two passes (count, then fill in order of j) give the CSR without locks.
  std::vector<std::size_t> count(n + 1, 0);
  std::size_t bonded = 0;
#pragma omp parallel for schedule(dynamic, 256) reduction(+ : bonded)
  for (std::size_t a = 0; a < n; ++a)
    bonded += visit(a, [&](std::size_t, std::int64_t, const PeriodicCells&) { ++count[a + 1]; });
  for (std::size_t a = 0; a < n; ++a) count[a + 1] += count[a];
  ContactList<D> next;
  next.skin = skin;
  next.builds = list.builds + 1;
  next.bonded_candidates = bonded;
  const std::size_t pairs = count[n];
  next.i.resize(pairs);
  next.j.resize(pairs);
  next.bond.resize(pairs);
  next.history.assign(pairs, ContactState<D>{});
  next.touching.assign(pairs, 0);
  if (periodic) {
    next.cells.resize(pairs);
    next.shear_at_build = periodic->cell->shear_strain(periodic->cell->time);
    next.reach_cells_y = reach_cells_y;
  }
#pragma omp parallel for schedule(dynamic, 256)
  for (std::size_t a = 0; a < n; ++a) {
    const std::size_t first = count[a];
    std::size_t at = first;
    visit(a, [&](std::size_t b, std::int64_t k, const PeriodicCells& m) {
      next.i[at] = static_cast<std::uint32_t>(a);
      next.j[at] = static_cast<std::uint32_t>(b);
      next.bond[at] = k;
      if (periodic) next.cells[at] = m;
      ++at;
    });
    // By gid(j) (one pair per partner), the bond marks and cells with them (buffers per thread: this runs once
    // per particle).
    thread_local std::vector<std::pair<std::int64_t, std::size_t>> order;
    thread_local std::vector<std::uint32_t> j_of;
    thread_local std::vector<std::int64_t> bond_of;
    thread_local std::vector<PeriodicCells> cells_of;
    order.clear();
    j_of.assign(next.j.begin() + static_cast<std::ptrdiff_t>(first), next.j.begin() + static_cast<std::ptrdiff_t>(at));
    bond_of.assign(next.bond.begin() + static_cast<std::ptrdiff_t>(first),
                   next.bond.begin() + static_cast<std::ptrdiff_t>(at));
    if (periodic)
      cells_of.assign(next.cells.begin() + static_cast<std::ptrdiff_t>(first),
                      next.cells.begin() + static_cast<std::ptrdiff_t>(at));
    for (std::size_t s = first; s < at; ++s) order.push_back({gid[next.j[s]], s - first});
    std::sort(order.begin(), order.end());
    for (std::size_t s = first; s < at; ++s) {
      const std::size_t from = order[s - first].second;
      next.j[s] = j_of[from];
      next.bond[s] = bond_of[from];
      if (periodic) next.cells[s] = cells_of[from];
    }
  }
  // Bonds broken by now are in the list where their ends are within reach; those that break later are taken
  // in by add_broken_bond_pairs.
  next.bond_seen_broken.resize(bonds.size());
  for (std::size_t k = 0; k < bonds.size(); ++k) next.bond_seen_broken[k] = !bonds.alive[k];
  // Carry the tangential springs of lasting contacts over, matched by the pair's global ids (a rebuild of
  // the ghosts renumbers local indices).
  {
    auto keyed = [](const std::vector<std::int64_t>& gi, const std::vector<std::int64_t>& gj) {
      std::vector<std::size_t> idx(gi.size());
      for (std::size_t s = 0; s < idx.size(); ++s) idx[s] = s;
      std::sort(idx.begin(), idx.end(),
                [&](std::size_t x, std::size_t y) { return gi[x] != gi[y] ? gi[x] < gi[y] : gj[x] < gj[y]; });
      return idx;
    };
    std::vector<std::int64_t> new_i(pairs), new_j(pairs);
    for (std::size_t s = 0; s < pairs; ++s) {
      new_i[s] = gid[next.i[s]];
      new_j[s] = gid[next.j[s]];
    }
    const std::vector<std::size_t> old_order = keyed(list.gid_i, list.gid_j), new_order = keyed(new_i, new_j);
    for (std::size_t u = 0, v = 0; u < old_order.size() && v < new_order.size();) {
      const std::size_t s = old_order[u], t = new_order[v];
      const auto old_key = std::make_pair(list.gid_i[s], list.gid_j[s]);
      const auto new_key = std::make_pair(new_i[t], new_j[t]);
      if (old_key < new_key) {
        ++u;
      } else if (new_key < old_key) {
        ++v;
      } else {
        next.history[t] = list.history[s];
        next.touching[t] = list.touching[s];
        ++u;
        ++v;
      }
    }
    next.gid_i = std::move(new_i);
    next.gid_j = std::move(new_j);
  }
  index_pairs_by_particle(gid, n, next);
  next.position_at_build = p.position;
  list = std::move(next);
}

// Whether one of the particles [0, n) has moved more than half the skin since the list was built. A shearing
// periodic cell (cell non-null) also moves the images across y along x: half that drift counts too.
template <int D>
bool contact_list_stale(const Particles<D>& p, const ContactList<D>& list, std::size_t n,
                        const PeriodicCell* cell = nullptr) {
  if (list.position_at_build.size() < n || list.builds == 0) return true;
  const double limit = 0.25 * list.skin * list.skin;
  const auto moved = deterministic_reduce<1>(
      n,
      [&](std::size_t a, std::array<double, 1>& acc) {
        const Vec<D> d = p.position[a] - list.position_at_build[a];
        acc[0] = std::max(acc[0], dot(d, d));
      },
      [](std::array<double, 1>& total, const std::array<double, 1>& block) {
        total[0] = std::max(total[0], block[0]);
      });
  if (cell && cell->shear_rate != 0.0) {
    const double drift =
        std::fabs(cell->shear_strain(cell->time) - list.shear_at_build) * cell->length[1] * list.reach_cells_y;
    return std::sqrt(moved[0]) + 0.5 * drift > 0.5 * list.skin;
  }
  return moved[0] > limit;
}

template <int D>
struct ContactWork {
  std::vector<ContactResult<D>> result;  // per pair of the list
  std::vector<Vec<D>> force;             // per particle, N (the gather)
  std::vector<AngularVector<D>> torque;  // per particle, N m
  std::int64_t list_build = -1;          // the list build `result` is indexed by
};

// The point velocity of particle a at the arm s n from its centre.
template <int D>
Vec<D> contact_point_velocity(const Particles<D>& p, std::size_t a, const Vec<D>& arm) {
  return p.velocity[a] + contact_detail::spin_velocity(p.angular_velocity[a], arm);
}

// What a contact loop counts: contacts touching now and the energy in their springs.
struct ContactSums {
  std::size_t touching = 0;
  double elastic = 0.0;  // J
};

// Adds the pairs of the bonds broken since the list last took breaks in (their ends were left out of the
// build while the bond held; they can touch from now on, wherever they are). Pairs of two ghosts are left
// out, as in the build. Returns whether any pair was added.
// Across periodic faces (periodic non-null) a bond to an image slot gives the pair of its origin, `cells` away.
template <int D>
bool add_broken_bond_pairs(const Particles<D>& p, const Bonds<D>& bonds, ContactList<D>& list, ContactWork<D>& work,
                           std::size_t n_owned, const PeriodicContacts<D>* periodic = nullptr) {
  bool added = false;
  list.bond_seen_broken.resize(bonds.size(), 0);
  for (std::size_t k = 0; k < bonds.size(); ++k) {
    if (bonds.alive[k] || list.bond_seen_broken[k]) continue;
    list.bond_seen_broken[k] = 1;
    std::uint32_t a = static_cast<std::uint32_t>(bonds.i[k]), b = static_cast<std::uint32_t>(bonds.j[k]);
    PeriodicCells m{};
    if (periodic) {
      m = periodic->cells[b];
      b = static_cast<std::uint32_t>(periodic->origin[b]);
    }
    if (a >= n_owned && b >= n_owned) continue;
    if (p.global_id[b] < p.global_id[a]) {
      std::swap(a, b);
      m = negated(m);
    }
    if (periodic) list.cells.push_back(m);
    list.i.push_back(a);
    list.j.push_back(b);
    list.bond.push_back(static_cast<std::int64_t>(k));
    list.history.push_back(ContactState<D>{});
    list.touching.push_back(0);
    list.gid_i.push_back(p.global_id[a]);
    list.gid_j.push_back(p.global_id[b]);
    added = true;
  }
  if (added) {
    index_pairs_by_particle(p.global_id, p.size(), list);
    work.result.resize(list.size(), ContactResult<D>{});
  }
  return added;
}

// Evaluates every pair of the list. bond_alive_version changes whenever bonds.alive does (a count of breaks):
// the pairs of newly broken bonds are added then. The sums count the pairs whose end i is below n_owned (on a
// rank: each pair once over all ranks).
// Across periodic faces (periodic non-null) end j of a pair is read at its cells (model/periodic.hpp).
template <int D>
ContactSums evaluate_contacts(const Particles<D>& p, const Bonds<D>& bonds, std::int64_t bond_alive_version,
                              const ContactLaw& law, double dt, ContactList<D>& list, ContactWork<D>& work,
                              std::size_t n_owned, const PeriodicContacts<D>* periodic = nullptr) {
  // A pair that is not touching keeps a zero result and history, so only pairs that touch now or did at the
  // last evaluation are written.
  if (work.list_build != list.builds) {
    work.list_build = list.builds;
    work.result.assign(list.size(), ContactResult<D>{});
  }
  if (list.bond_version != bond_alive_version) {
    add_broken_bond_pairs(p, bonds, list, work, n_owned, periodic);
    list.bond_version = bond_alive_version;
  }
  const auto sums = deterministic_sum<2>(list.size(), [&](std::size_t s, std::array<double, 2>& acc) {
    auto part = [&] {
      if (list.touching[s]) {
        work.result[s] = ContactResult<D>{};
        list.history[s] = ContactState<D>{};
        list.touching[s] = 0;
      }
    };
    const std::size_t a = list.i[s], b = list.j[s];
    const bool across = periodic && list.cells[s] != PeriodicCells{};
    const Vec<D> d = across ? (p.position[b] + image_shift<D>(*periodic->cell, list.cells[s])) - p.position[a]
                            : p.position[b] - p.position[a];
    const double distance = norm(d);
    const double radii_overlap = p.radius[a] + p.radius[b] - distance;
    double overlap = radii_overlap;
    if (law.broken_bonds_touch_at_rest_length && list.bond[s] >= 0) {
      const double rest = bonds.rest_length[static_cast<std::size_t>(list.bond[s])];
      if (rest < p.radius[a] + p.radius[b]) overlap = rest - distance;
    }
    if (overlap <= 0.0 || distance <= 0.0) return part();
    const Vec<D> n = (1.0 / distance) * d;
    // arms to the contact point (midway through the radii's overlap)
    const double r_a = p.radius[a] - 0.5 * radii_overlap, r_b = p.radius[b] - 0.5 * radii_overlap;
    Vec<D> v_rel = contact_point_velocity(p, b, (-r_b) * n) - contact_point_velocity(p, a, r_a * n);
    if (across) v_rel += image_velocity_shift<D>(*periodic->cell, list.cells[s]);
    const double m_eff = p.mass[a] * p.mass[b] / (p.mass[a] + p.mass[b]);
    const double r_eff = p.radius[a] * p.radius[b] / (p.radius[a] + p.radius[b]);
    const AngularVector<D> w_rel = p.angular_velocity[b] - p.angular_velocity[a];
    work.result[s] = evaluate_contact<D>(law, law.stiffness, law.friction, n, overlap, v_rel, w_rel, r_a, r_b, m_eff,
                                         r_eff, dt, list.history[s]);
    list.touching[s] = 1;
    if (a < n_owned) {
      acc[0] += 1.0;
      acc[1] += work.result[s].elastic;
    }
  });
  return {static_cast<std::size_t>(sums[0]), sums[1]};
}

// Sums the pair results per particle into work.force / work.torque (overwriting them).
template <int D>
void gather_contact_forces(const ContactList<D>& list, std::size_t n_particles, ContactWork<D>& work) {
  work.force.resize(n_particles);
  work.torque.resize(n_particles);
  gather_pair_loads<D>(list.offset, list.pair, list.is_end_j, work.result, n_particles, work.force, work.torque);
}

// ---- Rigid boundaries (walls and indenters; src/run/parts/rigid_boundaries.hpp moves them) ----

// A rigid surface at the current time: a plane (particles live on the side its normal points to), a sphere
// (2D: a disc) or, in 3D, a cylinder of infinite length along its axis. It is the contact's end i, of infinite
// radius (plane) or its own radius, moving with velocity and angular velocity (its rotation only enters the
// velocity of its surface at the contact point: friction).
template <int D>
struct RigidSurface {
  // height_field: a fixed bed of varying height (a raster's: BedSurface), evaluated as a plane tangent to it
  // under each particle.
  enum class Shape { plane, sphere, cylinder, height_field };
  Shape shape = Shape::plane;
  const BedSurface* height_field = nullptr;  // Shape::height_field
  Vec<D> point{};                       // m: plane: a point of it; sphere: the centre; cylinder: a point of the axis
  Vec<D> normal{};                      // unit: plane: into the domain; cylinder: the axis
  double radius = 0.0;                  // m (sphere, cylinder)
  Vec<D> velocity{};                    // m/s, of the reference point
  AngularVector<D> angular_velocity{};  // rad/s (held at 0 for planes and cylinders)
  double friction = 0.0;
  double mass = 0.0;  // kg; 0: infinite (the contact damping then uses the particle's mass alone)
};

// What a rigid surface's contacts give back: per touching particle, the force on the surface (N) and its
// moment about the surface's reference point (N m), as rows of kRigidTermWidth doubles in no fixed order
// (their sum is taken with the reproducible sum, which does not depend on order or ranks); the largest overlap
// over the particle radius.
template <int D>
inline constexpr std::size_t kRigidTermWidth = D == 2 ? 3 : 6;

template <int D>
struct RigidContactOut {
  std::vector<double> terms;
  double max_overlap_ratio = 0.0;
};

namespace contact_detail {
inline std::array<double, 1> angular_components(double w) { return {w}; }
inline std::array<double, 3> angular_components(const Vec3& w) { return {w[0], w[1], w[2]}; }
}  // namespace contact_detail

// Adds the surface's contact forces into work.force / work.torque (owned particles), counts the touching
// particles and their springs' energy into sums_out, and returns the per-particle terms. history: the contact
// springs per owned particle. A plane evaluates exactly as the constant-velocity walls always did.
// frame (non-null for a periodic body): a sphere or cylinder touches each particle's nearest image, so that a
// periodic body meets one copy of the indenter per cell.
template <int D>
RigidContactOut<D> add_rigid_contacts(const Particles<D>& p, const ContactLaw& law, double dt,
                                      const RigidSurface<D>& surface, std::vector<ContactState<D>>& history,
                                      ContactWork<D>& work, ContactSums& sums_out,
                                      const CellFrame<D>* frame = nullptr) {
  using Shape = typename RigidSurface<D>::Shape;
  constexpr std::size_t width = kRigidTermWidth<D>;
  history.resize(p.n_owned);
  RigidContactOut<D> out;
  // Per block of kReductionBlock particles (one thread each): its terms and largest overlap ratio.
  const std::size_t blocks = (p.n_owned + kReductionBlock - 1) / kReductionBlock;
  std::vector<std::vector<double>> block_terms(blocks);
  std::vector<double> block_worst(blocks, 0.0);
  const auto sums = deterministic_sum<2>(p.n_owned, [&](std::size_t a, std::array<double, 2>& acc) {
    Vec<D> n_hat{};        // from the surface (end i) to the particle (end j)
    double overlap = 0.0;  // m
    Vec<D> offset{};       // contact point - reference point - radius n (moment arm beyond the radius)
    const bool flat = surface.shape == Shape::plane || surface.shape == Shape::height_field;
    if (surface.shape == Shape::plane) {
      overlap = p.radius[a] - dot(p.position[a] - surface.point, surface.normal);
      n_hat = surface.normal;
    } else if (surface.shape == Shape::height_field) {
      double gap = 0.0;
      surface.height_field->gap_and_normal(p.position[a], gap, n_hat);
      overlap = p.radius[a] - gap;
    } else {
      Vec<D> d = p.position[a] - surface.point;
      if (frame) d = frame->nearest(d);
      if (surface.shape == Shape::cylinder) {
        offset = dot(d, surface.normal) * surface.normal;
        d = d - offset;
      }
      const double distance = norm(d);
      overlap = surface.radius + p.radius[a] - distance;
      if (overlap > 0.0 && distance > 0.0) n_hat = (1.0 / distance) * d;
      else overlap = 0.0;
    }
    if (overlap <= 0.0) {
      history[a] = ContactState<D>{};
      return;
    }
    const double arm = p.radius[a] - overlap;  // the contact point lies on the rigid surface
    const double r_i = flat ? 0.0 : surface.radius;
    Vec<D> v_surface = surface.velocity;
    if (!flat) v_surface += contact_detail::spin_velocity(surface.angular_velocity, r_i * n_hat);
    const Vec<D> v_rel = contact_point_velocity(p, a, (-arm) * n_hat) - v_surface;
    const double m_eff = surface.mass > 0.0 ? p.mass[a] * surface.mass / (p.mass[a] + surface.mass) : p.mass[a];
    // Hertz radius: a plane is a sphere of infinite radius; a sphere R gives R r / (R + r); a cylinder (the
    // curvatures 1/r + 1/R and 1/r) the equivalent radius sqrt(r R r / (R + r)) (Johnson, Contact Mechanics 4.2).
    double r_eff = p.radius[a];
    if (surface.shape == Shape::sphere) r_eff = p.radius[a] * surface.radius / (p.radius[a] + surface.radius);
    else if (surface.shape == Shape::cylinder)
      r_eff = std::sqrt(p.radius[a] * p.radius[a] * surface.radius / (p.radius[a] + surface.radius));
    const AngularVector<D> w_rel = flat ? p.angular_velocity[a] : p.angular_velocity[a] - surface.angular_velocity;
    const ContactResult<D> r = evaluate_contact<D>(law, law.wall_stiffness, surface.friction, n_hat, overlap, v_rel,
                                                   w_rel, r_i, arm, m_eff, r_eff, dt, history[a]);
    work.force[a] += r.force_j;
    work.torque[a] += r.torque_j;
    acc[0] += 1.0;
    acc[1] += r.elastic;
    const std::size_t block = a / kReductionBlock;
    block_worst[block] = std::max(block_worst[block], overlap / p.radius[a]);
    std::vector<double>& mine = block_terms[block];
    const Vec<D> on_surface = -1.0 * r.force_j;
    if (flat) offset = (p.position[a] - arm * n_hat) - surface.point;
    const auto moment = contact_detail::angular_components(r.torque_i + contact_detail::arm_torque(offset, on_surface));
    for (int c = 0; c < D; ++c) mine.push_back(on_surface[c]);
    for (double m : moment) mine.push_back(m);
  });
  static_assert(width == static_cast<std::size_t>(D) + (D == 2 ? 1 : 3));
  for (std::size_t b = 0; b < blocks; ++b) {
    out.terms.insert(out.terms.end(), block_terms[b].begin(), block_terms[b].end());
    out.max_overlap_ratio = std::max(out.max_overlap_ratio, block_worst[b]);
  }
  sums_out.touching += static_cast<std::size_t>(sums[0]);
  sums_out.elastic += sums[1];
  return out;
}

// The largest overlap over the smaller radius among the touching pairs of the list (the contact bound's
// assumption is checked against it).
template <int D>
double max_pair_overlap_ratio(const Particles<D>& p, const ContactList<D>& list,
                              const PeriodicContacts<D>* periodic = nullptr) {
  double worst = 0.0;
  const std::ptrdiff_t pairs = static_cast<std::ptrdiff_t>(list.size());
#pragma omp parallel for schedule(static) reduction(max : worst)
  for (std::ptrdiff_t q = 0; q < pairs; ++q) {
    const std::size_t s = static_cast<std::size_t>(q);
    if (!list.touching[s]) continue;
    const std::size_t a = list.i[s], b = list.j[s];
    const Vec<D> xb = periodic ? p.position[b] + image_shift<D>(*periodic->cell, list.cells[s]) : p.position[b];
    const double overlap = p.radius[a] + p.radius[b] - norm(xb - p.position[a]);
    worst = std::max(worst, overlap / std::min(p.radius[a], p.radius[b]));
  }
  return worst;
}

}  // namespace numfrac

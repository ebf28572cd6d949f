// Contact detection and contact forces.
// Detection: particles are binned into cubic cells of side >= the largest contact reach (counting sort, O(N));
// each particle's candidates are the particles of higher global id in its own and neighbouring cells closer
// than r_i + r_j + skin (a Verlet list, CSR by i); on a rank, pairs of two ghosts are left out. Bonded pairs stay in the list, marked with their bond, and count
// as contacts once that bond breaks. The list is rebuilt only when some particle has moved more than half the
// skin since the last build, so between rebuilds no pair can come into contact unseen.
// Forces: each candidate pair is evaluated once into a per-pair result; each particle sums its pairs in list
// order (a CSR of particle -> pairs, by partner global id), so results are bit-identical for any thread
// count and any partition across ranks, as for bonds.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "model/bonds.hpp"
#include "model/particles.hpp"
#include "physics/contact.hpp"
#include "kernels/gather.hpp"
#include "kernels/reduce.hpp"

namespace numfrac {

template <int D>
struct ContactList {
  std::vector<std::uint32_t> i, j;     // local indices, gid(i) < gid(j); by i, then by gid(j)
  std::vector<std::int64_t> bond;      // bond index while bonded, -1 for none
  std::vector<ContactState<D>> history;  // the contact's springs
  std::vector<std::uint8_t> touching;  // in contact at the last evaluation
  std::vector<std::int64_t> gid_i, gid_j;  // global ids of the ends (carrying springs over a rebuild)
  // particle -> pairs CSR (both ends), for the deterministic gather
  std::vector<std::size_t> offset;
  std::vector<std::uint32_t> pair;
  std::vector<std::uint8_t> is_end_j;
  std::vector<Vec<D>> position_at_build;
  double skin = 0.0;  // m
  std::int64_t builds = 0;
  // The pairs that can touch: unbonded, or bonded by a broken bond. An intact solid's candidates are nearly
  // all bonded neighbours, and visiting only these makes contacts cost what its cracks hold, not what the
  // body holds. With their own particle -> pairs CSR, a sub-list of the one above in the same order.
  std::vector<std::uint32_t> free;
  std::vector<std::size_t> free_offset;
  std::vector<std::uint32_t> free_pair;  // index into `free` (and ContactWork::result)
  std::vector<std::uint8_t> free_is_end_j;
  std::int64_t free_build = -1;          // the build `free` was taken at (-1: none)
  std::int64_t free_bond_version = -1;   // the bond_alive version it was taken at
  std::size_t size() const { return i.size(); }
};

// Index of the bond (live or broken) between local particles a and b, or -1 (a's bonds: a dozen at most).
template <int D>
std::int64_t find_bond(const BondAdjacency& adj, const Bonds<D>& bonds, std::size_t a, std::size_t b) {
  for (std::size_t s = adj.offset[a]; s < adj.offset[a + 1]; ++s) {
    const auto k = static_cast<std::size_t>(adj.bond[s]);
    if ((adj.is_end_j[s] ? bonds.i[k] : bonds.j[k]) == b) return static_cast<std::int64_t>(k);
  }
  return -1;
}

// n_owned: pairs need at least one end below it (the rank's own particles; all of them on one rank).
template <int D>
void build_contact_list(const Particles<D>& p, const BondAdjacency& adj, const Bonds<D>& bonds, double skin,
                        ContactList<D>& list, std::size_t n_owned) {
  const std::size_t n = p.size();
  const std::vector<std::int64_t>& gid = p.global_id;
  double max_radius = 0.0;
  Vec<D> lo, hi;
  for (int c = 0; c < D; ++c) lo[c] = hi[c] = n ? p.position[0][c] : 0.0;
  for (std::size_t a = 0; a < n; ++a) {
    max_radius = std::max(max_radius, p.radius[a]);
    for (int c = 0; c < D; ++c) {
      lo[c] = std::min(lo[c], p.position[a][c]);
      hi[c] = std::max(hi[c], p.position[a][c]);
    }
  }
  const double cell = 2.0 * max_radius + skin;
  std::array<std::int64_t, 3> dims{1, 1, 1};
  // Capped at 2^20 cells per axis (a body that has flown apart gets coarser cells, still correct).
  for (int c = 0; c < D; ++c)
    dims[c] = std::clamp<std::int64_t>(static_cast<std::int64_t>((hi[c] - lo[c]) / cell) + 1, 1, 1 << 20);
  std::int64_t total_cells = dims[0] * dims[1] * dims[2];
  while (total_cells > static_cast<std::int64_t>(4 * n + 64)) {  // memory O(N): merge cells if sparse
    for (int c = 0; c < D; ++c) dims[c] = std::max<std::int64_t>(1, (dims[c] + 1) / 2);
    total_cells = dims[0] * dims[1] * dims[2];
  }
  std::array<double, 3> size{1, 1, 1};
  for (int c = 0; c < D; ++c) size[c] = std::max(cell, (hi[c] - lo[c]) / double(dims[c]) * (1.0 + 1e-12));
  auto coord = [&](std::size_t a, int c) {
    return std::clamp<std::int64_t>(static_cast<std::int64_t>((p.position[a][c] - lo[c]) / size[c]), 0, dims[c] - 1);
  };
  auto cell_of = [&](std::size_t a) {
    std::int64_t id = 0;
    for (int c = D - 1; c >= 0; --c) id = id * dims[c] + coord(a, c);
    return id;
  };
  // Counting sort of particles by cell.
  std::vector<std::size_t> cell_start(static_cast<std::size_t>(total_cells) + 1, 0);
  std::vector<std::int64_t> cell_id(n);
  for (std::size_t a = 0; a < n; ++a) ++cell_start[static_cast<std::size_t>(cell_id[a] = cell_of(a)) + 1];
  for (std::size_t c = 0; c < static_cast<std::size_t>(total_cells); ++c) cell_start[c + 1] += cell_start[c];
  std::vector<std::uint32_t> sorted(n);
  {
    std::vector<std::size_t> fill(cell_start.begin(), cell_start.end() - 1);
    for (std::size_t a = 0; a < n; ++a) sorted[fill[static_cast<std::size_t>(cell_id[a])]++] = static_cast<std::uint32_t>(a);
  }
  auto visit = [&](std::size_t a, auto&& emit) {
    std::array<std::int64_t, 3> home{0, 0, 0};
    for (int c = 0; c < D; ++c) home[c] = coord(a, c);
    const std::int64_t reach_z = D == 3 ? 1 : 0;
    for (std::int64_t dz = -reach_z; dz <= reach_z; ++dz)
      for (std::int64_t dy = -1; dy <= 1; ++dy)
        for (std::int64_t dx = -1; dx <= 1; ++dx) {
          const std::array<std::int64_t, 3> q{home[0] + dx, home[1] + dy, home[2] + dz};
          bool inside = true;
          for (int c = 0; c < 3; ++c) inside = inside && q[c] >= 0 && q[c] < dims[c];
          if (!inside) continue;
          const auto id = static_cast<std::size_t>((q[2] * dims[1] + q[1]) * dims[0] + q[0]);
          for (std::size_t s = cell_start[id]; s < cell_start[id + 1]; ++s) {
            const std::size_t b = sorted[s];
            if (gid[b] <= gid[a] || (a >= n_owned && b >= n_owned)) continue;
            const Vec<D> d = p.position[b] - p.position[a];
            const double reach = p.radius[a] + p.radius[b] + skin;
            if (dot(d, d) < reach * reach) emit(b);
          }
        }
  };
  // Two passes (count, then fill in order of j) give the CSR without locks.
  std::vector<std::size_t> count(n + 1, 0);
#pragma omp parallel for schedule(dynamic, 256)
  for (std::size_t a = 0; a < n; ++a) visit(a, [&](std::size_t) { ++count[a + 1]; });
  for (std::size_t a = 0; a < n; ++a) count[a + 1] += count[a];
  ContactList<D> next;
  next.skin = skin;
  next.builds = list.builds + 1;
  const std::size_t pairs = count[n];
  next.i.resize(pairs);
  next.j.resize(pairs);
  next.bond.resize(pairs);
  next.history.assign(pairs, ContactState<D>{});
  next.touching.assign(pairs, 0);
#pragma omp parallel for schedule(dynamic, 256)
  for (std::size_t a = 0; a < n; ++a) {
    std::size_t at = count[a];
    visit(a, [&](std::size_t b) {
      next.i[at] = static_cast<std::uint32_t>(a);
      next.j[at] = static_cast<std::uint32_t>(b);
      ++at;
    });
    std::sort(next.j.begin() + static_cast<std::ptrdiff_t>(count[a]), next.j.begin() + static_cast<std::ptrdiff_t>(at),
              [&](std::uint32_t x, std::uint32_t y) { return gid[x] < gid[y]; });
    for (std::size_t s = count[a]; s < at; ++s) next.bond[s] = find_bond(adj, bonds, a, next.j[s]);
  }
  // Carry the tangential springs of lasting contacts over, matched by the pair's global ids (a rebuild of
  // the ghosts renumbers local indices).
  {
    auto keyed = [](const std::vector<std::int64_t>& gi, const std::vector<std::int64_t>& gj) {
      std::vector<std::size_t> idx(gi.size());
      for (std::size_t s = 0; s < idx.size(); ++s) idx[s] = s;
      std::sort(idx.begin(), idx.end(), [&](std::size_t x, std::size_t y) {
        return gi[x] != gi[y] ? gi[x] < gi[y] : gj[x] < gj[y];
      });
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
  // Particle -> pairs.
  next.offset.assign(n + 1, 0);
  for (std::size_t s = 0; s < pairs; ++s) {
    ++next.offset[next.i[s] + 1];
    ++next.offset[next.j[s] + 1];
  }
  for (std::size_t a = 0; a < n; ++a) next.offset[a + 1] += next.offset[a];
  next.pair.resize(2 * pairs);
  next.is_end_j.resize(2 * pairs);
  {
    std::vector<std::size_t> fill(next.offset.begin(), next.offset.end() - 1);
    for (std::size_t s = 0; s < pairs; ++s) {
      next.pair[fill[next.i[s]]] = static_cast<std::uint32_t>(s);
      next.is_end_j[fill[next.i[s]]++] = 0;
      next.pair[fill[next.j[s]]] = static_cast<std::uint32_t>(s);
      next.is_end_j[fill[next.j[s]]++] = 1;
    }
  }
  // Each particle's pairs by partner global id (on one rank this is already their order).
#pragma omp parallel for schedule(dynamic, 256)
  for (std::size_t a = 0; a < n; ++a) {
    const std::size_t begin = next.offset[a], end = next.offset[a + 1];
    auto partner = [&](std::size_t e) { return gid[next.is_end_j[e] ? next.i[next.pair[e]] : next.j[next.pair[e]]]; };
    bool sorted_already = true;
    for (std::size_t e = begin + 1; e < end && sorted_already; ++e) sorted_already = partner(e - 1) < partner(e);
    if (sorted_already) continue;
    std::vector<std::pair<std::int64_t, std::size_t>> order;
    for (std::size_t e = begin; e < end; ++e) order.emplace_back(partner(e), e);
    std::sort(order.begin(), order.end());
    std::vector<std::uint32_t> pair_sorted;
    std::vector<std::uint8_t> end_sorted;
    for (const auto& o : order) {
      pair_sorted.push_back(next.pair[o.second]);
      end_sorted.push_back(next.is_end_j[o.second]);
    }
    std::copy(pair_sorted.begin(), pair_sorted.end(), next.pair.begin() + static_cast<std::ptrdiff_t>(begin));
    std::copy(end_sorted.begin(), end_sorted.end(), next.is_end_j.begin() + static_cast<std::ptrdiff_t>(begin));
  }
  next.position_at_build = p.position;
  list = std::move(next);
}

// Whether one of the particles [0, n) has moved more than half the skin since the list was built.
template <int D>
bool contact_list_stale(const Particles<D>& p, const ContactList<D>& list, std::size_t n) {
  if (list.position_at_build.size() < n || list.builds == 0) return true;
  const double limit = 0.25 * list.skin * list.skin;
  const auto moved = deterministic_reduce<1>(
      n,
      [&](std::size_t a, std::array<double, 1>& acc) {
        const Vec<D> d = p.position[a] - list.position_at_build[a];
        acc[0] = std::max(acc[0], dot(d, d));
      },
      [](std::array<double, 1>& total, const std::array<double, 1>& block) { total[0] = std::max(total[0], block[0]); });
  return moved[0] > limit;
}

template <int D>
struct ContactWork {
  std::vector<ContactResult<D>> result;  // per pair that can touch (ContactList::free)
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

// Takes the pairs that can touch (list.free and its CSR) anew; bonded pairs that touched are parted. The
// results are per free pair (and zero until the next evaluation writes them): a bonded pair needs none.
template <int D>
void refresh_free_pairs(const std::vector<std::uint8_t>& bond_alive, ContactList<D>& list, ContactWork<D>& work) {
  const std::size_t pairs = list.size();
  constexpr std::uint32_t kNotFree = 0xFFFFFFFFu;
  std::vector<std::uint32_t> free_index(pairs, kNotFree);
  list.free.clear();
  for (std::size_t s = 0; s < pairs; ++s) {
    if (!(list.bond[s] >= 0 && bond_alive[static_cast<std::size_t>(list.bond[s])])) {
      free_index[s] = static_cast<std::uint32_t>(list.free.size());
      list.free.push_back(static_cast<std::uint32_t>(s));
    } else if (list.touching[s]) {
      list.history[s] = ContactState<D>{};
      list.touching[s] = 0;
    }
  }
  work.result.assign(list.free.size(), ContactResult<D>{});
  const std::size_t n = list.offset.empty() ? 0 : list.offset.size() - 1;
  list.free_offset.assign(n + 1, 0);
  list.free_pair.clear();
  list.free_is_end_j.clear();
  for (std::size_t a = 0; a < n; ++a) {
    for (std::size_t e = list.offset[a]; e < list.offset[a + 1]; ++e)
      if (free_index[list.pair[e]] != kNotFree) {
        list.free_pair.push_back(free_index[list.pair[e]]);
        list.free_is_end_j.push_back(list.is_end_j[e]);
      }
    list.free_offset[a + 1] = list.free_pair.size();
  }
}

// Evaluates every candidate pair that can touch (unbonded, or its bond broken). bond_alive_version changes
// whenever bond_alive does (a count of breaks): the free pairs are taken anew then and after each list
// build. The sums count the pairs whose end i is below n_owned (on a rank: each pair once over all ranks).
template <int D>
ContactSums evaluate_contacts(const Particles<D>& p, const std::vector<std::uint8_t>& bond_alive,
                              std::int64_t bond_alive_version, const ContactLaw& law, double dt, ContactList<D>& list,
                              ContactWork<D>& work, std::size_t n_owned) {
  // A pair that is not touching keeps a zero result and history, so only pairs that touch now or did at the
  // last evaluation are written.
  if (work.list_build != list.builds) {
    work.list_build = list.builds;
    list.free_build = -1;
  }
  if (list.free_build != list.builds || list.free_bond_version != bond_alive_version) {
    refresh_free_pairs(bond_alive, list, work);
    list.free_build = list.builds;
    list.free_bond_version = bond_alive_version;
  }
  const auto sums = deterministic_sum<2>(list.free.size(), [&](std::size_t q, std::array<double, 2>& acc) {
    const std::size_t s = list.free[q];
    auto part = [&] {
      if (list.touching[s]) {
        work.result[q] = ContactResult<D>{};
        list.history[s] = ContactState<D>{};
        list.touching[s] = 0;
      }
    };
    const std::size_t a = list.i[s], b = list.j[s];
    const Vec<D> d = p.position[b] - p.position[a];
    const double distance = norm(d);
    const double overlap = p.radius[a] + p.radius[b] - distance;
    if (overlap <= 0.0 || distance <= 0.0) return part();
    const Vec<D> n = (1.0 / distance) * d;
    const double r_a = p.radius[a] - 0.5 * overlap, r_b = p.radius[b] - 0.5 * overlap;  // arms to the contact point
    const Vec<D> v_rel = contact_point_velocity(p, b, (-r_b) * n) - contact_point_velocity(p, a, r_a * n);
    const double m_eff = p.mass[a] * p.mass[b] / (p.mass[a] + p.mass[b]);
    const double r_eff = p.radius[a] * p.radius[b] / (p.radius[a] + p.radius[b]);
    const AngularVector<D> w_rel = p.angular_velocity[b] - p.angular_velocity[a];
    work.result[q] = evaluate_contact<D>(law, law.stiffness, law.friction, n, overlap, v_rel, w_rel, r_a, r_b, m_eff,
                                         r_eff, dt, list.history[s]);
    list.touching[s] = 1;
    if (a < n_owned) {
      acc[0] += 1.0;
      acc[1] += work.result[q].elastic;
    }
  });
  return {static_cast<std::size_t>(sums[0]), sums[1]};
}

// Sums the pair results per particle into work.force / work.torque (overwriting them), over the pairs that
// can touch (the others hold zero results; skipping them changes no sum).
template <int D>
void gather_contact_forces(const ContactList<D>& list, std::size_t n_particles, ContactWork<D>& work) {
  work.force.resize(n_particles);
  work.torque.resize(n_particles);
  gather_pair_loads<D>(list.free_offset, list.free_pair, list.free_is_end_j, work.result, n_particles, work.force,
                       work.torque);
}

// A plane wall: particles live on the side its normal points to.
template <int D>
struct Wall {
  Vec<D> point{};     // m, at t = 0
  Vec<D> normal{};    // unit
  Vec<D> velocity{};  // m/s, constant
  double friction = 0.0;
  std::vector<ContactState<D>> history;  // per particle
};

// Adds the wall's forces into work.force / work.torque; returns the total force on the wall (N), summed in
// fixed blocks, and how many particles touch it with how much energy in their springs.
template <int D>
Vec<D> add_wall_contacts(const Particles<D>& p, const ContactLaw& law, double time, double dt, Wall<D>& wall,
                         ContactWork<D>& work, ContactSums& sums_out) {
  wall.history.resize(p.n_owned);
  const Vec<D> point = wall.point + time * wall.velocity;
  const auto sums = deterministic_sum<D + 2>(p.n_owned, [&](std::size_t a, std::array<double, D + 2>& acc) {
    const double overlap = p.radius[a] - dot(p.position[a] - point, wall.normal);
    if (overlap <= 0.0) {
      wall.history[a] = ContactState<D>{};
      return;
    }
    const Vec<D>& n = wall.normal;  // from the wall (end i) to the particle (end j)
    const double arm = p.radius[a] - overlap;
    const Vec<D> v_rel = contact_point_velocity(p, a, (-arm) * n) - wall.velocity;
    const ContactResult<D> r = evaluate_contact<D>(law, law.wall_stiffness, wall.friction, n, overlap, v_rel,
                                                   p.angular_velocity[a], 0.0, arm, p.mass[a], p.radius[a], dt,
                                                   wall.history[a]);
    work.force[a] += r.force_j;
    work.torque[a] += r.torque_j;
    for (int c = 0; c < D; ++c) acc[c] -= r.force_j[c];
    acc[D] += 1.0;
    acc[D + 1] += r.elastic;
  });
  Vec<D> on_wall;
  for (int c = 0; c < D; ++c) on_wall[c] = sums[c];
  sums_out.touching += static_cast<std::size_t>(sums[D]);
  sums_out.elastic += sums[D + 1];
  return on_wall;
}

}  // namespace numfrac

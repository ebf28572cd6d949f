// Bond store (structure of arrays) and the per-particle CSR adjacency built from it.
#pragma once

#include <algorithm>
#include <cstdint>
#include <numeric>
#include <vector>

#include "model/particles.hpp"

namespace numfrac {

// Reference frame of a bond at each end, in that particle's body frame, recorded at set-up.
template <int D>
struct BondFrame;

template <>
struct BondFrame<2> {
  // Bond angle at set-up minus the particle's orientation angle, for end i and end j.
  double arm_angle_i = 0.0, arm_angle_j = 0.0;
};

template <>
struct BondFrame<3> {
  // Unit vectors in each body frame: the arm pointing along the bond towards the partner, and a fixed
  // perpendicular used to measure relative twist (the two perpendiculars coincide in space at set-up).
  Vec3 arm_i, arm_j, perp_i, perp_j;
};

template <int D>
struct Bonds {
  std::vector<std::int32_t> i, j;           // local particle indices
  std::vector<std::int64_t> gid_i, gid_j;   // global ids of both ends
  std::vector<std::uint16_t> type;          // index into the bond-type table of law parameters
  std::vector<double> rest_length;          // m
  std::vector<BondFrame<D>> frame;
  std::vector<std::uint8_t> alive;
  std::vector<double> strength_factor;  // per-bond disorder of both strengths; empty = 1 for every bond

  std::size_t size() const { return i.size(); }

  void add(std::int32_t a, std::int32_t b, std::int64_t ga, std::int64_t gb, std::uint16_t bond_type,
           double length, const BondFrame<D>& f) {
    i.push_back(a);
    j.push_back(b);
    gid_i.push_back(ga);
    gid_j.push_back(gb);
    type.push_back(bond_type);
    rest_length.push_back(length);
    frame.push_back(f);
    alive.push_back(1);
  }

  static constexpr std::size_t bytes_per_bond() {
    return 2 * sizeof(std::int32_t) + 2 * sizeof(std::int64_t) + sizeof(std::uint16_t) + sizeof(double) +
           sizeof(BondFrame<D>) + sizeof(std::uint8_t);
  }
};

// particle -> its bonds, each particle's list sorted by partner global id so that per-particle sums run in
// a fixed order whatever the storage order of the bonds (determinism contract).
struct BondAdjacency {
  std::vector<std::size_t> offset;  // size n_particles + 1
  std::vector<std::int32_t> bond;   // bond index
  std::vector<std::uint8_t> is_end_j;  // 1 when the particle is end j of that bond

  template <int D>
  void build(const Particles<D>& p, const Bonds<D>& b) {
    const std::size_t n = p.size();
    offset.assign(n + 1, 0);
    for (std::size_t k = 0; k < b.size(); ++k) {
      ++offset[b.i[k] + 1];
      ++offset[b.j[k] + 1];
    }
    std::partial_sum(offset.begin(), offset.end(), offset.begin());
    bond.resize(offset[n]);
    is_end_j.resize(offset[n]);
    std::vector<std::size_t> fill(offset.begin(), offset.end() - 1);
    for (std::size_t k = 0; k < b.size(); ++k) {
      bond[fill[b.i[k]]] = static_cast<std::int32_t>(k);
      is_end_j[fill[b.i[k]]++] = 0;
      bond[fill[b.j[k]]] = static_cast<std::int32_t>(k);
      is_end_j[fill[b.j[k]]++] = 1;
    }
    std::vector<std::pair<std::int64_t, std::size_t>> order;
    for (std::size_t a = 0; a < n; ++a) {
      order.clear();
      for (std::size_t s = offset[a]; s < offset[a + 1]; ++s) {
        const std::int32_t k = bond[s];
        order.emplace_back(is_end_j[s] ? b.gid_i[k] : b.gid_j[k], s);
      }
      std::sort(order.begin(), order.end());
      std::vector<std::int32_t> sorted_bond(order.size());
      std::vector<std::uint8_t> sorted_end(order.size());
      for (std::size_t q = 0; q < order.size(); ++q) {
        sorted_bond[q] = bond[order[q].second];
        sorted_end[q] = is_end_j[order[q].second];
      }
      std::copy(sorted_bond.begin(), sorted_bond.end(), bond.begin() + offset[a]);
      std::copy(sorted_end.begin(), sorted_end.end(), is_end_j.begin() + offset[a]);
    }
  }
};

}  // namespace numfrac

#include "scene/periodic.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

namespace numfrac {

namespace {
const char* axis_name(int axis) { return axis == 0 ? "x" : axis == 1 ? "y" : "z"; }
}  // namespace

Vec3 lattice_cell_edges(LatticeType type, double d) {
  switch (type) {
    case LatticeType::triangular: return {{d, std::sqrt(3.0) * d, d}};
    case LatticeType::fcc: return {{std::sqrt(2.0) * d, std::sqrt(2.0) * d, std::sqrt(2.0) * d}};
    case LatticeType::simple_cubic: return {{d, d, d}};
  }
  return {{d, d, d}};
}

std::string periodic_length_problem(const Scene& scene, int axis) {
  if (scene.packing) return "";
  const double d = scene.lattice.spacing;
  const double cell = lattice_cell_edges(scene.lattice.type, d)[axis];
  const double length = scene.shape.max[axis] - scene.shape.min[axis];
  const double cells = std::round(length / cell);
  if (cells >= 1.0 && std::fabs(length - cells * cell) <= 1e-9 * d) return "";
  const double below = std::max(1.0, std::floor(length / cell)),
               above = std::max(below + 1.0, std::ceil(length / cell));
  std::ostringstream s;
  s.precision(10);
  s << "periodic axis " << axis_name(axis) << ": the box is " << length << " m long, not a whole number of lattice "
    << "cells (" << cell << " m along " << axis_name(axis) << " for this lattice and spacing); " << below * cell
    << " m (" << below << " cells) or " << above * cell << " m (" << above << " cells) would fit";
  return s.str();
}

namespace {

// A generated packing tiles a periodic axis with whole jammed tiles, each at least 10 largest radii long (the
// generator's smallest tile); an imported particle set is not known to tile the box.
void check_periodic_packing(const Scene& scene) {
  const PackingSpec& spec = *scene.packing;
  if (spec.imported || !spec.file.empty())
    throw InputError(scene.file +
                     ": key 'geometry.periodic': a particle set read from a file ('packing.file') is "
                     "not known to tile the periodic box; generate the packing (no packing.file) or use a [lattice]");
  double r_largest = 0.0;
  for (int k = 0; k < 4096; ++k) r_largest = std::max(r_largest, spec.radius.sample((k + 0.5) / 4096));
  const double tile = 10.0 * r_largest, reach = 2.0 * r_largest * scene.bonding.cutoff;
  for (int k = 0; k < scene.dimension; ++k) {
    if (!scene.periodic.axes[k]) continue;
    const double length = scene.shape.max[k] - scene.shape.min[k];
    if (length < tile || length <= 2.0 * reach) {
      std::ostringstream s;
      s.precision(10);
      s << scene.file << ": key 'geometry.shape': periodic axis " << axis_name(k) << ": the box is " << length
        << " m long; a random packing tiles a periodic edge with whole jammed tiles of at least 10 largest radii ("
        << tile << " m), so the packing does not tile this edge: make it at least " << std::max(tile, 2.0 * reach)
        << " m long";
      throw InputError(s.str());
    }
  }
}

}  // namespace

void check_periodic_scene(const Scene& scene) {
  if (!scene.periodic.any()) return;
  if (scene.packing) check_periodic_packing(scene);
  if (scene.bonding.loads == BondLoads::streamed)
    throw InputError(scene.file + ": key 'bonding.loads': periodic boundaries need loads = \"stored\"");
  const double reach = scene.bonding.cutoff * scene.lattice.spacing;
  for (int k = 0; k < scene.dimension; ++k) {
    if (!scene.periodic.axes[k]) continue;
    const double length = scene.shape.max[k] - scene.shape.min[k];
    if (length <= 2.0 * reach) {
      std::ostringstream s;
      s.precision(10);
      s << scene.file << ": key 'geometry.shape': periodic axis " << axis_name(k) << ": the box is " << length
        << " m long; a periodic edge must be longer than twice the bonds' reach (bonding.cutoff x lattice.spacing = "
        << reach << " m), so that no particle is bonded to two images of one partner";
      throw InputError(s.str());
    }
    // A pair touches across a face through one image only: the contact search's reach (two particle radii and
    // the skin) fits twice into the edge.
    const double contact_reach = scene.lattice.spacing * (1.0 + scene.contacts.skin);
    if (scene.contacts.enabled && length <= 2.0 * contact_reach) {
      std::ostringstream s;
      s.precision(10);
      s << scene.file << ": key 'geometry.shape': periodic axis " << axis_name(k) << ": the box is " << length
        << " m long; with [contacts] a periodic edge must be longer than twice the contact reach (lattice.spacing x "
           "(1 + contacts.skin) = "
        << contact_reach << " m), so that a pair touches across a face through one image only";
      throw InputError(s.str());
    }
  }
}

PeriodicCell periodic_cell_of(const Scene& scene) {
  PeriodicCell cell;
  for (int k = 0; k < scene.dimension; ++k) {
    cell.periodic[static_cast<std::size_t>(k)] = scene.periodic.axes[k];
    cell.length[k] = scene.shape.max[k] - scene.shape.min[k];  // every axis: the cell's volume is the box's
    cell.origin[k] = scene.shape.min[k];
  }
  cell.shear_rate = scene.periodic.shear_rate;
  if (scene.periodic.shear_until) cell.shear_until = *scene.periodic.shear_until;
  return cell;
}

Vec3 periodic_offset(const PeriodicCell& cell, const std::array<std::int8_t, 3>& cells) {
  Vec3 s{};
  for (int k = 0; k < 3; ++k) s[k] = static_cast<double>(cells[k]) * cell.length[k];
  return s;
}

std::vector<PeriodicPair> periodic_close_pairs(const std::vector<Vec3>& x, double range, const Scene& scene) {
  const PeriodicCell cell = periodic_cell_of(scene);
  Vec3 lo = x[0];
  for (const Vec3& p : x)
    for (int k = 0; k < 3; ++k) lo[k] = std::min(lo[k], p[k]);
  auto cell_of = [&](const Vec3& p) {
    std::array<long, 3> c;
    for (int k = 0; k < 3; ++k) c[k] = static_cast<long>(std::floor((p[k] - lo[k]) / range));
    return c;
  };
  std::map<std::array<long, 3>, std::vector<std::int32_t>> bins;
  for (std::size_t a = 0; a < x.size(); ++a) bins[cell_of(x[a])].push_back(static_cast<std::int32_t>(a));
  // Every combination of -1, 0, +1 cells along the periodic axes.
  std::vector<std::array<std::int8_t, 3>> offsets{{0, 0, 0}};
  for (int k = 0; k < 3; ++k) {
    if (!cell.periodic[static_cast<std::size_t>(k)]) continue;
    const std::size_t n = offsets.size();
    for (std::size_t q = 0; q < n; ++q)
      for (const std::int8_t m : {std::int8_t{-1}, std::int8_t{1}}) {
        auto o = offsets[q];
        o[static_cast<std::size_t>(k)] = m;
        offsets.push_back(o);
      }
  }
  const double range2 = range * range;
  std::vector<PeriodicPair> pairs;
  for (std::size_t a = 0; a < x.size(); ++a)
    for (const auto& cells : offsets) {
      // Partners b whose copy x_b + shift lies within range of x_a: x_b near x_a - shift.
      const Vec3 shift = periodic_offset(cell, cells);
      const Vec3 target = x[a] - shift;
      const auto c = cell_of(target);
      for (long dz = -1; dz <= 1; ++dz)
        for (long dy = -1; dy <= 1; ++dy)
          for (long dx = -1; dx <= 1; ++dx) {
            const auto it = bins.find({c[0] + dx, c[1] + dy, c[2] + dz});
            if (it == bins.end()) continue;
            for (const std::int32_t b : it->second) {
              if (b <= static_cast<std::int32_t>(a)) continue;
              const Vec3 r = x[static_cast<std::size_t>(b)] + shift - x[a];
              if (dot(r, r) < range2) pairs.push_back({static_cast<std::int32_t>(a), b, cells});
            }
          }
    }
  std::sort(pairs.begin(), pairs.end(),
            [](const PeriodicPair& p, const PeriodicPair& q) { return p.i != q.i ? p.i < q.i : p.j < q.j; });
  return pairs;
}

template <int D>
void attach_periodic_images(Body<D>& body, const PeriodicCell& cell,
                            const std::vector<std::array<std::int8_t, 3>>& bond_cells) {
  Particles<D>& p = body.particles;
  Bonds<D>& b = body.bonds;
  body.cell = cell;
  std::map<std::pair<std::int64_t, std::array<std::int8_t, 3>>, std::int32_t> slot_of;
  for (std::size_t k = 0; k < b.size(); ++k)
    if (bond_cells[k] != std::array<std::int8_t, 3>{}) slot_of.emplace(std::pair{b.gid_j(p, k), bond_cells[k]}, b.j[k]);
  const std::size_t first = p.size();
  p.n_ghost += slot_of.size();
  p.resize(p.size());
  std::size_t slot = first;
  for (auto& [key, origin] : slot_of) {
    Particles<D>::List::copy(p, slot, p, static_cast<std::size_t>(origin), kFieldTravels);
    const Vec3 shift3 = periodic_offset(cell, key.second);
    Vec<D> shift;
    for (int c = 0; c < D; ++c) shift[c] = shift3[c];
    p.position[slot] += shift;
    p.initial_position[slot] += shift;
    body.images.push_back({static_cast<std::int32_t>(slot), origin, key.second});
    // One factor per particle slot, images included, as distribute_body indexes it: the origin's.
    if (!body.particle_strength_factor.empty())
      body.particle_strength_factor.push_back(body.particle_strength_factor[static_cast<std::size_t>(origin)]);
    origin = static_cast<std::int32_t>(slot);  // the map now gives the slot
    ++slot;
  }
  for (std::size_t k = 0; k < b.size(); ++k)
    if (bond_cells[k] != std::array<std::int8_t, 3>{}) b.j[k] = slot_of.at({b.gid_j(p, k), bond_cells[k]});
}

template void attach_periodic_images<2>(Body<2>&, const PeriodicCell&, const std::vector<std::array<std::int8_t, 3>>&);
template void attach_periodic_images<3>(Body<3>&, const PeriodicCell&, const std::vector<std::array<std::int8_t, 3>>&);

}  // namespace numfrac

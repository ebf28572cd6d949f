#include "scene/builder.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <optional>
#include <sstream>
#include <unordered_map>

#include <Random123/philox.h>
#include <Random123/uniform.hpp>

#include "scene/packing.hpp"
#include "scene/periodic.hpp"
#include "scene/raster_geometry.hpp"
#include "scene/sizing.hpp"

namespace numfrac {
namespace {

// Calls site(x) for every lattice site (3 components, z = 0 in 2D) inside the shape and outside every
// subtracted shape, in a fixed order: the n-th call is global id n.
template <class F>
void for_each_lattice_site(const Scene& scene, F&& site) {
  const double d = scene.lattice.spacing;
  const double tol = 1e-9 * d;
  Vec3 lo, hi;
  scene.shape.bounding_box(lo, hi);
  std::vector<Vec3> basis;
  Vec3 cell{};
  switch (scene.lattice.type) {
    case LatticeType::triangular:
      // Rows d*sqrt(3)/2 apart, odd rows shifted by d/2: a rectangular cell of two sites.
      cell = {{d, 2.0 * d * std::sqrt(3.0) / 2.0, 0.0}};
      basis = {{{0.0, 0.0, 0.0}}, {{0.5 * d, d * std::sqrt(3.0) / 2.0, 0.0}}};
      break;
    case LatticeType::fcc: {
      const double a = d * std::sqrt(2.0);
      cell = {{a, a, a}};
      basis = {{{0, 0, 0}}, {{0.5 * a, 0.5 * a, 0}}, {{0.5 * a, 0, 0.5 * a}}, {{0, 0.5 * a, 0.5 * a}}};
      break;
    }
    case LatticeType::simple_cubic:
      cell = {{d, d, d}};
      basis = {{{0, 0, 0}}};
      break;
  }
  const int dims = scene.dimension;
  // lattice.follows_base: each site moved up by its column's base above the lowest base (lo's vertical), so
  // the layer at lo lies on the base everywhere. The shift varies with the bed's slope only, so neighbours
  // stay neighbours (bonds take their lengths from the shifted sites). Off the columns there is no site.
  const bool follows_base = scene.lattice.follows_base && scene.shape.columns;
  const auto shift_to_base = [&](Vec3& x) {
    const std::optional<IceColumn> column = scene.shape.columns->column(x[0], dims == 3 ? x[1] : 0.0);
    if (!column) return false;
    x[dims - 1] += column->base - lo[dims - 1];
    return true;
  };
  std::array<long, 3> count{1, 1, 1};
  for (int k = 0; k < dims; ++k) count[k] = static_cast<long>(std::floor((hi[k] - lo[k] + tol) / cell[k])) + 1;
  const double expected = double(count[0]) * double(count[1]) * double(count[2]) * double(basis.size());
  if (expected > 4.0e12)
    throw InputError(scene.file + ": key 'lattice.spacing': " + std::to_string(expected) +
                     " lattice sites in the shape's bounding box; more than numfrac's global ids allow for");
  for (long kz = 0; kz < count[2]; ++kz)
    for (long ky = 0; ky < count[1]; ++ky)
      for (long kx = 0; kx < count[0]; ++kx)
        for (const Vec3& b : basis) {
          Vec3 x{{lo[0] + kx * cell[0] + b[0], lo[1] + ky * cell[1] + b[1],
                  dims == 3 ? lo[2] + kz * cell[2] + b[2] : 0.0}};
          if (follows_base && !shift_to_base(x)) continue;
          bool inside = true;
          for (int k = 0; k < dims; ++k)
            if (x[k] > hi[k] + tol) inside = false;
          // A periodic axis's far face is the near face's copy (periodic.hpp).
          for (int k = 0; k < dims; ++k)
            if (scene.periodic.axes[k] && x[k] > hi[k] - tol) inside = false;
          if (!inside || !scene.shape.contains(x, tol)) continue;
          bool removed = false;
          for (const ShapeSpec& s : scene.subtract) removed = removed || s.contains(x, tol);
          if (!removed) site(x);
        }
}

template <int D>
Vec<D> to_dim(const Vec3& x) {
  Vec<D> v;
  for (int k = 0; k < D; ++k) v[k] = x[k];
  return v;
}

// All pairs closer than `range`, each once as (lower index, higher index), sorted; O(N) by binning.
std::vector<std::pair<std::int32_t, std::int32_t>> close_pairs(const std::vector<Vec3>& x, double range) {
  Vec3 lo = x[0];
  for (const Vec3& p : x)
    for (int k = 0; k < 3; ++k) lo[k] = std::min(lo[k], p[k]);
  auto cell_of = [&](const Vec3& p) {
    std::array<long, 3> c;
    for (int k = 0; k < 3; ++k) c[k] = static_cast<long>(std::floor((p[k] - lo[k]) / range));
    return c;
  };
  auto key = [](long cx, long cy, long cz) {
    return (static_cast<std::uint64_t>(cx) << 42) ^ (static_cast<std::uint64_t>(cy) << 21) ^
           static_cast<std::uint64_t>(cz);
  };
  std::unordered_map<std::uint64_t, std::vector<std::int32_t>> cells;
  cells.reserve(x.size());
  for (std::size_t a = 0; a < x.size(); ++a) {
    const auto c = cell_of(x[a]);
    cells[key(c[0], c[1], c[2])].push_back(static_cast<std::int32_t>(a));
  }
  std::vector<std::pair<std::int32_t, std::int32_t>> pairs;
  const double range2 = range * range;
  for (std::size_t a = 0; a < x.size(); ++a) {
    const auto c = cell_of(x[a]);
    for (long dz = -1; dz <= 1; ++dz)
      for (long dy = -1; dy <= 1; ++dy)
        for (long dx = -1; dx <= 1; ++dx) {
          if (c[0] + dx < 0 || c[1] + dy < 0 || c[2] + dz < 0) continue;
          const auto it = cells.find(key(c[0] + dx, c[1] + dy, c[2] + dz));
          if (it == cells.end()) continue;
          for (const std::int32_t b : it->second)
            if (b > static_cast<std::int32_t>(a) && dot(x[b] - x[a], x[b] - x[a]) < range2)
              pairs.emplace_back(static_cast<std::int32_t>(a), b);
        }
  }
  std::sort(pairs.begin(), pairs.end());
  return pairs;
}

// Uniform in [-1, 1) from the counter (global ids of both ends) and the key (seed): Philox, so a bond's value
// never depends on the order bonds are made in, nor on ranks or threads.
double bond_uniform(std::uint64_t seed, std::int64_t gid_a, std::int64_t gid_b) {
  r123::Philox2x64 philox;
  const r123::Philox2x64::ctr_type counter = {{static_cast<std::uint64_t>(gid_a), static_cast<std::uint64_t>(gid_b)}};
  const r123::Philox2x64::key_type key = {{seed}};
  return 2.0 * r123::u01<double>(philox(counter, key)[0]) - 1.0;
}

}  // namespace

SiteProperties lattice_site(const Scene& scene, const MaterialSpec& material) {
  const double d = scene.lattice.spacing;
  const double r = 0.5 * d;
  SiteProperties s{};
  s.radius = r;
  switch (scene.lattice.type) {
    case LatticeType::triangular:
      s.mass = material.density * (std::sqrt(3.0) / 2.0) * d * d * scene.lattice.thickness;
      s.inertia = 0.5 * s.mass * r * r;  // disc
      break;
    case LatticeType::fcc:
      s.mass = material.density * d * d * d / std::sqrt(2.0);
      s.inertia = 0.4 * s.mass * r * r;  // sphere
      break;
    case LatticeType::simple_cubic:
      s.mass = material.density * d * d * d;
      s.inertia = 0.4 * s.mass * r * r;
      break;
  }
  return s;
}

namespace {

// The body of the lattice sites `sites` (global ids `gids`, ascending): all of a scene's sites, or a rank's
// share of them (build_lattice_part). check_groups: every group must select a particle of these sites.
template <int D>
Body<D> build_lattice_body(const Scene& scene, const std::vector<Vec3>& sites, const std::vector<std::int64_t>& gids,
                           bool check_groups) {
  Body<D> body;
  body.length_scale = scene.lattice.spacing;
  if (sites.size() > static_cast<std::size_t>(INT32_MAX))
    throw InputError(scene.file + ": key 'lattice.spacing': too many particles for one rank (use more MPI ranks)");
  const MaterialSpec& material = scene.materials[scene.lattice.material];
  const SiteProperties site = lattice_site(scene, material);

  Particles<D>& p = body.particles;
  p.resize(sites.size());
  p.n_owned = sites.size();
  body.group_size.assign(scene.groups.size(), 0);
  const double tol = 1e-9 * scene.lattice.spacing;
  std::vector<std::uint32_t> in_groups;
  for (std::size_t a = 0; a < sites.size(); ++a) {
    p.position[a] = to_dim<D>(sites[a]);
    p.initial_position[a] = p.position[a];
    p.mass[a] = site.mass;
    p.inertia[a] = site.inertia;
    p.radius[a] = site.radius;
    p.material[a] = static_cast<std::uint16_t>(scene.lattice.material);
    p.global_id[a] = gids[a];
    in_groups.clear();
    for (std::size_t g = 0; g < scene.groups.size(); ++g)
      if (scene.groups[g].region.contains(sites[a], tol)) {
        in_groups.push_back(static_cast<std::uint32_t>(g));
        ++body.group_size[g];
      }
    p.group_set[a] = body.group_sets.index_of(in_groups);
  }
  sort_and_renumber(body.group_sets, p.group_set);
  if (check_groups) check_group_sizes(scene, body.group_size);

  // Bond types: 0 is [bonding]'s law, then each [bonding.types.NAME] in the scene's (alphabetical) order.
  const double thickness = D == 2 ? scene.lattice.thickness : 0.0;
  auto calibrate = [&](const BondLawSpec& law, const std::string& name, const std::string& key) {
    BondCalibration c = calibrate_bond(scene.lattice.type, law.law, law.section, law.section_size, law.beam_poisson,
                                       material.young, material.poisson, scene.lattice.spacing, thickness,
                                       scene.file + ": key 'materials." + material.name + ".poisson' (bond type '" +
                                           name + "', law " + law_name(law.law) + ")",
                                       scene.file + ": key '" + key + "'");
    c.type.name = name;
    // Stresses from loads. 2D: the strip of plate a bond carries, width = spacing, depth = thickness.
    // 3D: a beam's own section; shear beams and Lennard-Jones bonds: a circle of the particle radius.
    const double d = scene.lattice.spacing;
    if (D == 2) {
      const double t = scene.lattice.thickness;
      c.type.stress_section = {d * t, t * d * d * d / 12.0, 0.0, 0.5 * d};
    } else {
      const bool own_section = c.beam_young > 0.0;
      const BeamSection section = own_section ? BeamSection::of(law.section, c.section_size, d, law.beam_poisson)
                                              : BeamSection::of(SectionShape::circular, 1.0, d, 0.3);
      // Extreme fibre: the radius, or half the width of a square (bending about one axis at a time).
      const double fiber = (own_section ? c.section_size : 1.0) * 0.5 * d;
      c.type.stress_section = {section.area, section.inertia, section.torsion, fiber};
    }
    if (material.tensile_strength) c.type.strength = {*material.tensile_strength, *material.shear_strength};
    body.calibration.push_back(c);
    body.bond_types.push_back(c.type);
  };
  calibrate(scene.bonding.law, "default", "bonding.law");
  for (const BondTypeSpec& t : scene.bonding.types) calibrate(t.law, t.name, "bonding.types." + t.name + ".law");

  std::vector<std::vector<PeriodicPair>> pairs_of_type(body.bond_types.size());
  const double range = scene.bonding.cutoff * scene.lattice.spacing;
  std::vector<PeriodicPair> pairs;
  if (scene.periodic.any()) {
    pairs = periodic_close_pairs(sites, range, scene);
  } else {
    const std::vector<std::pair<std::int32_t, std::int32_t>> close = close_pairs(sites, range);
    pairs.reserve(close.size());
    for (const auto& [a, b] : close) pairs.push_back({a, b, {}});
  }
  // Periodic bonds reach end j's image (periodic.hpp): `cells` cell edges away.
  const PeriodicCell cell = periodic_cell_of(scene);
  auto image_offset = [&](const PeriodicPair& pair) { return periodic_offset(cell, pair.cells); };
  if (scene.bonding.types.empty()) {
    pairs_of_type[0] = std::move(pairs);  // one type: every pair is of it, in the same order, without a copy
  } else {
    for (const PeriodicPair& pair : pairs) {
      const bool crossing = pair.cells != std::array<std::int8_t, 3>{};
      const Vec3 midpoint = 0.5 * (sites[pair.i] + (crossing ? sites[pair.j] + image_offset(pair) : sites[pair.j]));
      std::size_t type = 0;
      for (std::size_t t = 0; t < scene.bonding.types.size() && type == 0; ++t)
        if (scene.bonding.types[t].region.contains(midpoint, tol)) type = t + 1;
      pairs_of_type[type].push_back(pair);
    }
  }
  pairs = {};
  // Stored grouped by type (the kernel runs one law per contiguous range), each group in (i, j) order.
  const double disorder = material.strength_disorder;
  std::vector<std::array<std::int8_t, 3>> bond_cells;
  // The bond arrays sized once: grown bond by bond they would end with up to twice the capacity they need,
  // and every doubling copies them (set-up's peak memory).
  std::size_t bond_count = 0;
  for (const std::vector<PeriodicPair>& of_type : pairs_of_type) bond_count += of_type.size();
  body.bonds.reserve(bond_count);
  if (disorder > 0.0) body.bonds.strength_factor.reserve(bond_count);
  if (scene.periodic.any()) bond_cells.reserve(bond_count);
  for (std::size_t type = 0; type < pairs_of_type.size(); ++type)
    for (const PeriodicPair& pair : pairs_of_type[type]) {
      const std::int32_t a = pair.i, b = pair.j;
      const bool crossing = pair.cells != std::array<std::int8_t, 3>{};
      const Vec<D> xb = crossing ? p.position[b] + to_dim<D>(image_offset(pair)) : p.position[b];
      const double length = norm(xb - p.position[a]);
      body.bonds.add(a, b, static_cast<std::uint16_t>(type), length,
                     make_bond_frame(p.position[a], xb, p.orientation[a], p.orientation[b]));
      if (scene.periodic.any()) bond_cells.push_back(pair.cells);
      if (disorder > 0.0)
        body.bonds.strength_factor.push_back(
            1.0 + disorder * bond_uniform(scene.fracture.seed, p.global_id[a], p.global_id[b]));
    }
  pairs_of_type = {};
  if (material.has_particle_factors()) {
    // Per-particle factors: a bond's stiffness scales with the series mean of its ends' Young's factors, its
    // strengths with the smaller of their strength factors. All of a beam's stiffnesses scale with E.
    std::vector<double> young(p.n_owned), strength(p.n_owned);
    for (std::size_t a = 0; a < p.n_owned; ++a) {
      const auto gid = static_cast<std::uint64_t>(p.global_id[a]);
      young[a] = material.young_factor.sample(packing_uniform(scene.fracture.seed, gid, 51));
      strength[a] = material.strength_factor.sample(packing_uniform(scene.fracture.seed, gid, 52));
    }
    body.bond_law.reserve(body.bonds.size());
    body.bond_section.reserve(body.bonds.size());
    body.bond_strength.reserve(body.bonds.size());
    for (std::size_t k = 0; k < body.bonds.size(); ++k) {
      const BondType& type = body.bond_types[body.bonds.type[k]];
      const auto a = body.bonds.i[k], b = body.bonds.j[k];
      const double h = 2.0 * young[a] * young[b] / (young[a] + young[b]);
      Beam beam = type.beam;  // Lennard-Jones types keep their k_n here (epsilon = k_n L0^2 / 72)
      beam.k_n *= h;
      beam.k_bend *= h;
      beam.k_bend_cross *= h;
      beam.k_twist *= h;
      body.bond_law.push_back(beam);
      body.bond_section.push_back(type.stress_section);
      BondStrength s = type.strength;
      s.tensile *= std::min(strength[a], strength[b]);
      s.shear *= std::min(strength[a], strength[b]);
      body.bond_strength.push_back(s);
    }
    if (!material.tensile_strength) body.bond_strength.clear();
    if (scene.fracture.criterion == FractureSpec::Criterion::particle && !material.strength_factor.is_constant())
      body.particle_strength_factor = strength;
  }
  if (disorder > 0.0 && scene.fracture.criterion == FractureSpec::Criterion::particle) {
    // Counter (gid, gid): never a bond's (its two ends differ), so particle and bond draws are independent.
    if (body.particle_strength_factor.empty()) body.particle_strength_factor.assign(p.n_owned, 1.0);
    for (std::size_t a = 0; a < p.n_owned; ++a)
      body.particle_strength_factor[a] *=
          1.0 + disorder * bond_uniform(scene.fracture.seed, p.global_id[a], p.global_id[a]);
  }
  if (scene.periodic.any()) attach_periodic_images(body, cell, bond_cells);
  return body;
}

}  // namespace

void check_group_sizes(const Scene& scene, const std::vector<std::size_t>& group_size) {
  for (std::size_t g = 0; g < scene.groups.size(); ++g)
    if (group_size[g] == 0)
      throw InputError(scene.file + ": key 'groups." + scene.groups[g].name +
                       ".region': the region selects no particle of the body");
}

template <int D>
Body<D> build_body(const Scene& scene) {
  check_periodic_scene(scene);
  check_scene_size(scene);
  if (!scene.bodies.empty()) return build_bodies<D>(scene);
  if (scene.packing) return build_packed_body<D>(scene);
  std::vector<Vec3> sites;
  for_each_lattice_site(scene, [&](const Vec3& x) { sites.push_back(x); });
  if (sites.empty())
    throw InputError(scene.file +
                     ": key 'geometry.shape': the shape holds no lattice site (is lattice.spacing larger "
                     "than the shape?)");
  std::vector<std::int64_t> gids(sites.size());
  for (std::size_t a = 0; a < gids.size(); ++a) gids[a] = static_cast<std::int64_t>(a);
  return build_lattice_body<D>(scene, sites, gids, true);
}

LatticeCensus lattice_census(const Scene& scene, double cell_side) {
  LatticeCensus c;
  c.cell_side = cell_side;
  Vec3 hi;
  scene.shape.bounding_box(c.lo, hi);
  for (int k = 0; k < 3; ++k) {
    c.lo[k] -= 1e-6 * cell_side;
    c.dims[k] = k < scene.dimension ? static_cast<std::int64_t>(std::floor((hi[k] - c.lo[k]) / cell_side)) + 1 : 1;
  }
  c.count.assign(static_cast<std::size_t>(c.dims[0] * c.dims[1] * c.dims[2]), 0);
  for_each_lattice_site(scene, [&](const Vec3& x) {
    ++c.count[static_cast<std::size_t>(c.cell_of(x))];
    ++c.sites;
  });
  return c;
}

std::int64_t LatticeCensus::cell_of(const Vec3& x) const {
  std::int64_t key = 0;
  for (int k = 2; k >= 0; --k) {
    const auto q =
        std::clamp<std::int64_t>(static_cast<std::int64_t>(std::floor((x[k] - lo[k]) / cell_side)), 0, dims[k] - 1);
    key = key * dims[k] + q;
  }
  return key;
}

template <int D>
Body<D> build_lattice_part(const Scene& scene, const LatticeCensus& census,
                           const std::function<bool(std::int64_t)>& keep_cell) {
  if (scene.packing) throw std::logic_error("build_lattice_part: a lattice scene only");
  std::vector<Vec3> sites;
  std::vector<std::int64_t> gids;
  std::int64_t gid = 0;
  for_each_lattice_site(scene, [&](const Vec3& x) {
    if (keep_cell(census.cell_of(x))) {
      sites.push_back(x);
      gids.push_back(gid);
    }
    ++gid;
  });
  return build_lattice_body<D>(scene, sites, gids, false);
}

template Body<2> build_body<2>(const Scene&);
template Body<3> build_body<3>(const Scene&);
template Body<2> build_lattice_part<2>(const Scene&, const LatticeCensus&, const std::function<bool(std::int64_t)>&);
template Body<3> build_lattice_part<3>(const Scene&, const LatticeCensus&, const std::function<bool(std::int64_t)>&);

}  // namespace numfrac

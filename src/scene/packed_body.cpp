// Builder for random packings and imported particle sets (docs/models/random-packing.md): particles from the
// generator or the file, bonds by the proximity rule |x_i - x_j| < cutoff (r_i + r_j) (or the file's bonds), and
// per-bond law parameters from the affine calibration of a disordered network.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <optional>
#include <sstream>

#include "scene/builder.hpp"
#include "scene/elastic_probe.hpp"
#include "scene/packing.hpp"
#include "scene/periodic.hpp"

namespace numfrac {
namespace {

template <int D>
double volume_of(double r, double thickness) {
  return D == 2 ? M_PI * r * r * thickness : 4.0 / 3.0 * M_PI * r * r * r;
}

std::string number(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

struct Candidate {
  ParticleSet set;
  double bulk_fraction = 0.0;  // generated: the periodic tile's fraction; imported: estimated below
  PackingReport report;
};

// Is x at least `margin` inside the shape and away from every subtracted shape (along the coordinate axes)?
// A periodic axis has no faces: every position is interior along it.
bool interior_point(const Scene& scene, const Vec3& x, double margin, const std::array<bool, 3>& periodic = {}) {
  for (int k = 0; k < scene.dimension; ++k)
    for (double sign : {-1.0, 1.0}) {
      if (periodic[static_cast<std::size_t>(k)]) continue;
      Vec3 y = x;
      y[k] += sign * margin;
      if (!scene.shape.contains(y)) return false;
      for (const ShapeSpec& s : scene.subtract)
        if (s.contains(y)) return false;
    }
  return true;
}

// A jammed periodic tile, repeated over the shape's bounding box and cut to the shape by particle centres.
Candidate generate(const Scene& scene) {
  const PackingSpec& spec = *scene.packing;
  const int dims = scene.dimension;
  const auto t0 = std::chrono::steady_clock::now();
  Vec3 lo, hi;
  scene.shape.bounding_box(lo, hi);
  Vec3 extent{};
  for (int k = 0; k < dims; ++k) extent[k] = hi[k] - lo[k];
  // Radii are drawn in index order until their volume fills the tile at the expected jammed fraction.
  const double expected = dims == 2 ? 0.84 : 0.64;
  double mean_volume = 0.0;
  const int probe = 4096;
  double r_largest = 0.0;
  for (int k = 0; k < probe; ++k) {
    const double r = spec.radius.sample((k + 0.5) / probe);
    r_largest = std::max(r_largest, r);
    mean_volume += (dims == 2 ? M_PI * r * r : 4.0 / 3.0 * M_PI * r * r * r) / probe;
  }
  double box_volume = 1.0;
  for (int k = 0; k < dims; ++k) box_volume *= extent[k];
  const double body_particles = expected * box_volume / mean_volume;
  // Tile edges: the bounding box when the body is small; else edges shrunk towards a cube of tile_particles,
  // never below 5 largest diameters (the periodic cell list needs 3 cells of the reach).
  Vec3 tile = extent;
  const double minimum_edge = 10.0 * r_largest;
  const bool grown = spec.generator == PackingSpec::Generator::grown;  // one box over the whole body: no tiles
  if (!grown && body_particles > static_cast<double>(spec.tile_particles)) {
    const double tile_volume = static_cast<double>(spec.tile_particles) * mean_volume / expected;
    double lo_edge = 0.0, hi_edge = 0.0;
    for (int k = 0; k < dims; ++k) hi_edge = std::max(hi_edge, extent[k]);
    for (int it = 0; it < 60; ++it) {  // edge c such that prod min(extent_k, c) = tile_volume
      const double c = 0.5 * (lo_edge + hi_edge);
      double v = 1.0;
      for (int k = 0; k < dims; ++k) v *= std::min(extent[k], c);
      (v < tile_volume ? lo_edge : hi_edge) = c;
    }
    for (int k = 0; k < dims; ++k) tile[k] = std::min(extent[k], hi_edge);
  }
  for (int k = 0; k < dims; ++k)
    tile[k] = std::max(tile[k] * 1.02, minimum_edge);  // jammed tiles come out a little small
  // A periodic axis holds a whole number of tiles (docs/models/periodic.md): the tile's edge is the box's edge
  // over that number (check_periodic_scene refused edges shorter than one tile), and the jammed tile is scaled
  // below to fit it exactly.
  std::array<long, 3> tiles_along{1, 1, 1};
  for (int k = 0; k < dims; ++k) {
    if (!scene.periodic.axes[k]) continue;
    const long most = std::max(1L, static_cast<long>(std::floor(extent[k] / minimum_edge)));
    tiles_along[k] = std::clamp(static_cast<long>(std::lround(extent[k] / tile[k])), 1L, most);
    tile[k] = extent[k] / static_cast<double>(tiles_along[k]);
  }
  double tile_volume = 1.0;
  for (int k = 0; k < dims; ++k) tile_volume *= tile[k];
  std::vector<double> radii;
  double filled = 0.0;
  for (std::uint64_t k = 0; filled < expected * tile_volume; ++k) {
    const double r = spec.radius.sample(packing_uniform(spec.seed, k, 1));
    radii.push_back(r);
    filled += dims == 2 ? M_PI * r * r : 4.0 / 3.0 * M_PI * r * r * r;
    if (radii.size() > 50'000'000)
      throw InputError(scene.file + ": key 'packing.tile_particles': the tile would hold more than 5e7 particles");
  }
  JammingOptions options;
  options.seed = spec.seed;
  options.overlap_tolerance = spec.overlap_tolerance;
  options.momentum = 0.8;
  const GrowthSchedule schedule;  // the model page's schedule: 60 steps of at most 16 sweeps, then at most 400
  PeriodicPacking tile_packing =
      grown ? grow_periodic(dims, radii, tile, options, schedule) : jam_periodic(dims, radii, tile, options);
  double radius_scale = 1.0;
  if (scene.periodic.any()) {
    // The jammed box is the requested tile shape times one factor: scaling positions and radii by its inverse
    // keeps the packing (fraction, contacts, overlaps relative to the radii) and fills each periodic edge with
    // its whole number of tiles (exactly along the periodic axes, whose positions scale by their own edge).
    int first = 0;
    while (!scene.periodic.axes[first]) ++first;
    const double scale = tile[first] / tile_packing.box[first];
    for (int k = 0; k < dims; ++k) {
      const double axis_scale = scene.periodic.axes[k] ? tile[k] / tile_packing.box[k] : scale;
      for (Vec3& x : tile_packing.position) x[k] = std::min(x[k] * axis_scale, tile[k] * (1.0 - 1e-15));
      tile_packing.box[k] = scene.periodic.axes[k] ? tile[k] : tile_packing.box[k] * scale;
    }
    for (double& r : tile_packing.radius) r *= scale;
    radius_scale = scale;
  }

  Candidate c;
  c.bulk_fraction = tile_packing.packing_fraction;
  c.set.dimension = dims;
  std::array<long, 3> images{1, 1, 1};
  for (int k = 0; k < dims; ++k)
    images[k] =
        scene.periodic.axes[k] ? tiles_along[k] : static_cast<long>(std::ceil(extent[k] / tile_packing.box[k] - 1e-12));
  const double tol = 1e-9 * r_largest;
  for (long iz = 0; iz < images[2]; ++iz)
    for (long iy = 0; iy < images[1]; ++iy)
      for (long ix = 0; ix < images[0]; ++ix)
        for (std::size_t a = 0; a < tile_packing.position.size(); ++a) {
          Vec3 x{};
          const long image[3] = {ix, iy, iz};
          for (int k = 0; k < dims; ++k) x[k] = lo[k] + tile_packing.position[a][k] + image[k] * tile_packing.box[k];
          for (int k = 0; k < dims; ++k)  // round-off at the far face of a periodic axis: its copy at the near one
            if (scene.periodic.axes[k] && x[k] >= hi[k]) x[k] -= extent[k];
          bool inside = scene.shape.contains(x, tol);
          for (const ShapeSpec& s : scene.subtract) inside = inside && !s.contains(x, tol);
          if (!inside) continue;
          c.set.position.push_back(x);
          c.set.radius.push_back(tile_packing.radius[a]);
        }
  c.report.generated = true;
  c.report.periodic_fraction = tile_packing.packing_fraction;
  c.report.max_overlap = tile_packing.max_overlap;
  c.report.tile_particles = tile_packing.position.size();
  c.report.periodic_radius_scale = radius_scale;
  c.report.tiles = static_cast<std::size_t>(images[0] * images[1] * images[2]);
  c.report.sweeps = tile_packing.sweeps;
  c.report.generation_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (c.set.size() == 0)
    throw InputError(scene.file +
                     ": key 'geometry.shape': the shape holds no particle centre of the packing (are the "
                     "radii larger than the shape?)");
  // Spatial order (cells of two largest diameters, x fastest): neighbours near in memory.
  std::vector<std::size_t> order(c.set.size());
  std::iota(order.begin(), order.end(), 0);
  const double cell = 4.0 * r_largest;
  auto key = [&](std::size_t a) {
    std::array<long, 3> q{0, 0, 0};
    for (int k = 0; k < dims; ++k) q[k] = static_cast<long>(std::floor((c.set.position[a][k] - lo[k]) / cell));
    return q[2] * 1'000'000'000'000L + q[1] * 1'000'000L + q[0];
  };
  std::vector<long> keys(c.set.size());
  for (std::size_t a = 0; a < keys.size(); ++a) keys[a] = key(a);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return keys[a] < keys[b]; });
  ParticleSet sorted;
  sorted.dimension = dims;
  for (std::size_t a : order) {
    sorted.position.push_back(c.set.position[a]);
    sorted.radius.push_back(c.set.radius[a]);
  }
  c.set = std::move(sorted);
  return c;
}

// The proximity rule |x_a - x_b| < cutoff (r_a + r_b) across the periodic faces: the pairs (a < b, sorted) into
// `pairs`, and the cells at which each pair's end b is read (docs/models/periodic.md).
std::vector<std::array<std::int8_t, 3>> periodic_proximity_pairs(
    const ParticleSet& set, const Scene& scene, std::vector<std::pair<std::int32_t, std::int32_t>>& pairs) {
  const double r_max = *std::max_element(set.radius.begin(), set.radius.end());
  const double cutoff = scene.bonding.cutoff;
  const PeriodicCell cell = periodic_cell_of(scene);
  std::vector<std::array<std::int8_t, 3>> cells;
  pairs.clear();
  for (const PeriodicPair& q : periodic_close_pairs(set.position, cutoff * 2.0 * r_max, scene)) {
    const Vec3 r = set.position[static_cast<std::size_t>(q.j)] + periodic_offset(cell, q.cells) -
                   set.position[static_cast<std::size_t>(q.i)];
    const double reach =
        cutoff * (set.radius[static_cast<std::size_t>(q.i)] + set.radius[static_cast<std::size_t>(q.j)]);
    if (dot(r, r) >= reach * reach) continue;
    pairs.emplace_back(q.i, q.j);
    cells.push_back(q.cells);
  }
  return cells;
}

// Union-find over the live particles and pairs: the largest connected cluster (ties: the lowest index).
std::vector<std::uint8_t> largest_cluster(std::size_t n, const std::vector<std::uint8_t>& alive,
                                          const std::vector<std::pair<std::int32_t, std::int32_t>>& pairs) {
  std::vector<std::int32_t> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](std::int32_t a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  };
  for (const auto& [a, b] : pairs)
    if (alive[a] && alive[b]) {
      const std::int32_t ra = find(a), rb = find(b);
      if (ra != rb) parent[std::max(ra, rb)] = std::min(ra, rb);
    }
  std::vector<std::size_t> size(n, 0);
  for (std::size_t a = 0; a < n; ++a)
    if (alive[a]) ++size[find(static_cast<std::int32_t>(a))];
  const std::size_t best = static_cast<std::size_t>(std::max_element(size.begin(), size.end()) - size.begin());
  std::vector<std::uint8_t> keep(n, 0);
  for (std::size_t a = 0; a < n; ++a)
    keep[a] = alive[a] && static_cast<std::size_t>(find(static_cast<std::int32_t>(a))) == best;
  return keep;
}

// Bond geometry of one pair for its law: k_n per unit bond modulus (A/l, m), the node-rotation ratio rho =
// I/(A l^2), the Timoshenko Phi, k_s/k_n, and the section that turns loads into stresses.
struct BondGeometry {
  double stretch_per_modulus = 0.0;
  double rho = 0.0, phi = 0.0, alpha = 0.0;
  double torsion_over_bending = 2.0;  // J / I of the section
  StressSection section;
};

template <int D>
BondGeometry bond_geometry(const BondLawSpec& law, double alpha_target, double length, double r_i, double r_j,
                           double thickness, const std::string& where) {
  BondGeometry g;
  const double r_bar = 2.0 * r_i * r_j / (r_i + r_j);  // harmonic mean: the smaller particle dominates
  // The bond's "strip": a circle of radius r_bar (3D) or a 2 r_bar wide strip of the plate (2D).
  const double area = D == 2 ? 2.0 * r_bar * thickness : M_PI * r_bar * r_bar;
  g.stretch_per_modulus = area / length;
  const bool own_section = law.law == BondLawKind::euler_bernoulli || law.law == BondLawKind::timoshenko;
  if (!own_section) {
    g.alpha = law.law == BondLawKind::lennard_jones ? 0.0 : alpha_target;
    g.rho = g.alpha / 12.0;
    if (D == 2) g.section = {area, thickness * std::pow(2.0 * r_bar, 3) / 12.0, 0.0, r_bar};
    else g.section = {area, M_PI * std::pow(r_bar, 4) / 4.0, M_PI * std::pow(r_bar, 4) / 2.0, r_bar};
    return g;
  }
  const bool timoshenko = law.law == BondLawKind::timoshenko;
  const BeamSection unit = BeamSection::of(law.section, 1.0, 1.0, law.beam_poisson);
  const double phi_per_rho = timoshenko ? 24.0 * (1.0 + law.beam_poisson) / unit.kappa : 0.0;
  if (law.section_size) {
    // circular: radius = size * r_bar; square: width = size * 2 r_bar.
    const double s = *law.section_size * (law.section == SectionShape::circular ? r_bar : 2.0 * r_bar);
    g.rho = (law.section == SectionShape::circular ? s * s / 4.0 : s * s / 12.0) / (length * length);
  } else {
    if (alpha_target <= 0.0)
      throw InputError(where +
                       ": this Poisson ratio needs bonds without shear stiffness, which a beam has only "
                       "with a zero section; use lennard_jones or shear_beam, or a lower Poisson ratio");
    const double denominator = 12.0 - phi_per_rho * alpha_target;
    if (denominator <= 0.0)
      throw InputError(where + ": the Poisson ratio needs k_s/k_n = " + number(alpha_target) +
                       ", more than a Timoshenko beam reaches; raise the Poisson ratio, use euler_bernoulli, or give "
                       "bonding.section_size");
    g.rho = alpha_target / denominator;
  }
  g.phi = phi_per_rho * g.rho;
  g.alpha = 12.0 * g.rho / (1.0 + g.phi);
  g.torsion_over_bending = unit.torsion / unit.inertia;
  // The beam's own section for stresses, at the size that gives rho at this length.
  if (law.section == SectionShape::circular) {
    const double rs = 2.0 * length * std::sqrt(g.rho);
    g.section = {M_PI * rs * rs, M_PI * std::pow(rs, 4) / 4.0, M_PI * std::pow(rs, 4) / 2.0, rs};
  } else {
    const double w = length * std::sqrt(12.0 * g.rho);
    g.section = {w * w, std::pow(w, 4) / 12.0, 0.140577 * std::pow(w, 4), 0.5 * w};
  }
  return g;
}

// The law's parameters from k_n and the geometry (the beam relations of physics/calibration.hpp with
// EI = k_n rho L^3).
Beam beam_from(const BondLawSpec& law, const BondGeometry& g, double k_n, double length, double poisson) {
  Beam b;
  b.k_n = k_n;
  const double L2 = length * length;
  if (law.law == BondLawKind::shear_beam) {
    b.k_bend = 0.5 * g.alpha * k_n * L2;
    b.k_twist = b.k_bend / (1.0 + poisson);
  } else if (law.law != BondLawKind::lennard_jones) {
    const double ei_over_l = k_n * g.rho * L2;
    b.k_bend = (4.0 + g.phi) * ei_over_l / (1.0 + g.phi);
    b.k_bend_cross = (2.0 - g.phi) * ei_over_l / (1.0 + g.phi);
    b.k_twist = ei_over_l * g.torsion_over_bending / (2.0 * (1.0 + law.beam_poisson));
  }
  return b;
}

// Affine weight of a bond: E = (1/V) sum l^2 k_n w(alpha); nu = (1 - alpha)/(3 + alpha) (2D), (1 - alpha)/(4 + alpha)
// (3D).
template <int D>
double affine_weight(double alpha) {
  return D == 2 ? (1.0 + alpha) / (3.0 + alpha) : (2.0 + 3.0 * alpha) / (3.0 * (4.0 + alpha));
}

template <int D>
double affine_alpha(double poisson, const std::string& where) {
  const double most = D == 2 ? 1.0 / 3.0 : 0.25;
  if (poisson > most)
    throw InputError(where + ": Poisson ratio " + number(poisson) + " is above " + (D == 2 ? "1/3" : "1/4") +
                     ", the most an (affine) random network of bonds can represent");
  return D == 2 ? (1.0 - 3.0 * poisson) / (1.0 + poisson) : (1.0 - 4.0 * poisson) / (1.0 + poisson);
}

}  // namespace

namespace {

// A rank's part of a distributed imported set (build_imported_part): its rows' ids and owners, the whole set's
// figures and the collectives; absent for a whole body.
struct PartOfSet {
  const std::vector<std::int64_t>& global_id;
  const std::vector<std::uint8_t>& owned;
  const ImportedSetFigures& whole;
  const PackingCollectives& all;
};

template <int D>
Body<D> build_affine_body(const Scene& scene, const ParticleSet* subset, const PartOfSet* part);

}  // namespace

template <int D>
Body<D> build_affine_body(const Scene& scene) {
  return build_affine_body<D>(scene, nullptr, nullptr);
}

namespace {

// A part's report: coordination over its owned particles summed over the ranks, the radii and overlaps of the
// whole set (the same numbers as the whole body's report).
template <int D>
void report_part(PackingReport& r, const Body<D>& body, const std::vector<std::uint8_t>& interior,
                 const PartOfSet& part) {
  const ImportedSetFigures& whole = part.whole;
  const Particles<D>& p = body.particles;
  std::vector<std::int64_t> degree(p.n_owned, 0);
  double worst = 0.0;
  for (std::size_t k = 0; k < body.bonds.size(); ++k) {
    const auto i = static_cast<std::size_t>(body.bonds.i[k]), j = static_cast<std::size_t>(body.bonds.j[k]);
    ++degree[i];
    ++degree[j];
    if (!part.owned[i]) continue;
    const double contact = p.radius[i] + p.radius[j];
    worst = std::max(worst, (contact - body.bonds.rest_length[k]) / contact);
  }
  std::int64_t most = 0;
  for (std::size_t q = 0; q < degree.size(); ++q)
    if (part.owned[q]) most = std::max(most, degree[q]);
  most = static_cast<std::int64_t>(part.all.max(static_cast<double>(most)));
  // Degree sums (integers: exact in any order), then the interior particles' histogram.
  std::vector<std::int64_t> counts(2 + static_cast<std::size_t>(most) + 1, 0);
  for (std::size_t q = 0; q < degree.size(); ++q) {
    if (!part.owned[q]) continue;
    counts[0] += degree[q];
    if (!interior[q]) continue;
    counts[1] += degree[q];
    ++counts[2 + static_cast<std::size_t>(degree[q])];
  }
  part.all.sum(counts);
  r.coordination_histogram.clear();
  for (std::size_t d = 2; d < counts.size(); ++d)
    if (counts[d] > 0) {
      r.coordination_histogram.resize(d - 1, 0);
      r.coordination_histogram[d - 2] = static_cast<std::size_t>(counts[d]);
    }
  const auto kept = static_cast<std::size_t>(whole.rows);
  r.particles = kept;
  r.mean_coordination = kept ? static_cast<double>(counts[0]) / static_cast<double>(kept) : 0.0;
  r.mean_coordination_interior =
      static_cast<double>(counts[1]) / static_cast<double>(whole.interior < 50 ? whole.rows : whole.interior);
  r.radius_min = whole.radius_min;
  r.radius_max = whole.radius_max;
  r.radius_mean = whole.radius_sum / static_cast<double>(kept);
  for (int k = 0; k < 5; ++k) r.radius_percentiles[k] = whole.radius_percentiles[k];
  r.max_overlap = part.all.max(worst);
}

template <int D>
Body<D> build_affine_body(const Scene& scene, const ParticleSet* subset, const PartOfSet* part) {
  const PackingSpec& spec = *scene.packing;
  const double thickness = D == 2 ? scene.lattice.thickness : 0.0;
  const bool imported = spec.imported || part;
  Candidate c;
  if (part) {
    c.set = *subset;
    c.bulk_fraction = part->whole.bulk_fraction;
    c.report.fraction_estimated_from_all = part->whole.fraction_estimated_from_all;
  } else if (spec.imported) {
    c.set = *spec.imported;
  } else {
    c = generate(scene);
  }
  // A particle's id in the whole body (a part's local index is not).
  auto gid_of = [&](std::size_t q) -> std::uint64_t {
    return part ? static_cast<std::uint64_t>(part->global_id[q]) : static_cast<std::uint64_t>(q);
  };
  ParticleSet& set = c.set;
  const std::size_t n0 = set.size();
  if (n0 > static_cast<std::size_t>(INT32_MAX))
    throw InputError(scene.file + ": key 'packing': too many particles for one rank");
  if (set.material.empty()) {
    set.material.assign(n0, 0);
    if (!imported && spec.materials.size() > 1) {
      for (std::size_t a = 0; a < n0; ++a) {
        const double u = packing_uniform(spec.seed, a, 50);
        double cumulative = 0.0;
        std::uint16_t m = static_cast<std::uint16_t>(spec.materials.size() - 1);
        for (std::size_t k = 0; k < spec.materials.size(); ++k) {
          cumulative += spec.material_fractions[k];
          if (u < cumulative) {
            m = static_cast<std::uint16_t>(k);
            break;
          }
        }
        set.material[a] = m;
      }
    }
  }

  // Pairs: the file's bonds, or the proximity rule (across the periodic faces too).
  std::vector<std::pair<std::int32_t, std::int32_t>> pairs;
  std::vector<std::array<std::int8_t, 3>> pair_cells;  // periodic: pair k's end b read pair_cells[k] cells away
  const std::string where_file = scene.file + ": key 'packing.file' (" + spec.file + ")";
  if (!set.bonds.empty()) {
    for (const auto& b : set.bonds)
      pairs.emplace_back(static_cast<std::int32_t>(std::min(b[0], b[1])),
                         static_cast<std::int32_t>(std::max(b[0], b[1])));
    std::sort(pairs.begin(), pairs.end());
  } else if (scene.periodic.any()) {
    pair_cells = periodic_proximity_pairs(set, scene, pairs);
  } else {
    pairs = proximity_pairs(set.position, set.radius, scene.bonding.cutoff);
  }
  if (part)  // a part keeps the pairs with an end it owns (the halo's own pairs may lack partners)
    pairs.erase(std::remove_if(pairs.begin(), pairs.end(),
                               [&](const auto& q) { return !part->owned[q.first] && !part->owned[q.second]; }),
                pairs.end());
  const PeriodicCell cell = periodic_cell_of(scene);
  // Where end b of pair k is read: its copy pair_cells[k] cell edges away (periodic axes; else b itself).
  auto partner_position = [&](std::size_t k) {
    const std::size_t b = static_cast<std::size_t>(pairs[k].second);
    return pair_cells.empty() ? set.position[b] : set.position[b] + periodic_offset(cell, pair_cells[k]);
  };
  double worst_overlap = 0.0;
  std::optional<std::string> too_close;  // a part's first such pair, agreed on below
  double too_close_key = 0.0;
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const auto [a, b] = pairs[k];
    const double d = norm(partner_position(k) - set.position[a]);
    const double contact = set.radius[a] + set.radius[b];
    if (d < 0.5 * contact) {
      const std::string message = (imported ? where_file : scene.file + ": key 'packing'") + ": particles " +
                                  std::to_string(gid_of(static_cast<std::size_t>(a))) + " and " +
                                  std::to_string(gid_of(static_cast<std::size_t>(b))) + " (0-based rows) are " +
                                  number(d) + " m apart, less than half their radii's sum " + number(contact) +
                                  " m: overlapping or duplicated particles";
      if (!part) throw InputError(message);
      if (!too_close) {
        too_close = message;
        too_close_key =
            static_cast<double>(gid_of(static_cast<std::size_t>(a))) * static_cast<double>(part->whole.rows) +
            static_cast<double>(gid_of(static_cast<std::size_t>(b)));
      }
    }
    worst_overlap = std::max(worst_overlap, (contact - d) / contact);
  }
  if (part) part->all.agree(too_close ? &*too_close : nullptr, too_close_key);
  if (imported) c.report.max_overlap = worst_overlap;

  // Which particles stay: loose packings are diluted (random removal, a fixed priority per particle), then
  // everything outside the largest bonded cluster goes (rattlers without bonds, cut-off islands).
  std::vector<std::uint8_t> alive(n0, 1);
  double volume_all = 0.0;
  for (std::size_t a = 0; a < n0; ++a) volume_all += volume_of<D>(set.radius[a], 1.0);
  auto kept_volume = [&](const std::vector<std::uint8_t>& keep) {
    double v = 0.0;
    for (std::size_t a = 0; a < n0; ++a)
      if (keep[a]) v += volume_of<D>(set.radius[a], 1.0);
    return v;
  };
  if (c.bulk_fraction == 0.0) {
    // Imported: the fraction in an inner box (the bounding box less two largest diameters each side).
    Vec3 lo = set.position[0], hi = set.position[0];
    double r_max = 0.0;
    for (std::size_t a = 0; a < n0; ++a) {
      r_max = std::max(r_max, set.radius[a]);
      for (int k = 0; k < D; ++k) {
        lo[k] = std::min(lo[k], set.position[a][k]);
        hi[k] = std::max(hi[k], set.position[a][k]);
      }
    }
    double inner = 1.0, solid = 0.0;
    bool usable = true;
    for (int k = 0; k < D; ++k) {
      lo[k] += 4.0 * r_max;
      hi[k] -= 4.0 * r_max;
      usable = usable && hi[k] > lo[k];
      inner *= hi[k] - lo[k];
    }
    if (usable)
      for (std::size_t a = 0; a < n0; ++a) {
        bool in = true;
        for (int k = 0; k < D; ++k) in = in && set.position[a][k] >= lo[k] && set.position[a][k] < hi[k];
        if (in) solid += volume_of<D>(set.radius[a], 1.0);
      }
    if (usable && solid > 0.0) {
      c.bulk_fraction = solid / inner;
    } else {
      // Too small for an inner box: the whole set over its bounding box grown by the mean radius (an
      // underestimate, as the surface's voids count).
      double box = 1.0, mean_r = 0.0;
      for (std::size_t a = 0; a < n0; ++a) mean_r += set.radius[a] / static_cast<double>(n0);
      for (int k = 0; k < D; ++k) box *= hi[k] - lo[k] + 8.0 * r_max + 2.0 * mean_r;
      c.bulk_fraction = volume_all / box;
      c.report.fraction_estimated_from_all = true;
    }
  }
  std::vector<std::uint8_t> keep = alive;
  if (!imported && spec.mode == PackingSpec::Mode::loose) {
    const double target = *spec.packing_fraction;
    if (target >= c.bulk_fraction)
      throw InputError(scene.file + ": key 'packing.packing_fraction': " + number(target) +
                       " is not below the jammed fraction " + number(c.bulk_fraction) +
                       " of these radii; use mode = \"dense\" or a lower fraction");
    double removed = 1.0 - target / c.bulk_fraction;
    std::size_t diluted = 0;
    for (int it = 0; it < 6; ++it) {
      std::vector<std::uint8_t> trial(n0);
      diluted = 0;
      for (std::size_t a = 0; a < n0; ++a) {
        trial[a] = packing_uniform(spec.seed, a, 60) >= removed;
        diluted += !trial[a];
      }
      keep = largest_cluster(n0, trial, pairs);
      const double fraction = c.bulk_fraction * kept_volume(keep) / volume_all;
      if (std::fabs(fraction - target) < 1e-3 * target) break;
      if (it < 5) removed = std::clamp(removed + (fraction - target) / c.bulk_fraction, 0.0, 0.95);
    }
    c.report.removed_diluted = diluted;  // of the removal actually applied
    if (kept_volume(keep) < 0.5 * volume_all * target / c.bulk_fraction)
      throw InputError(
          scene.file + ": key 'packing.packing_fraction': at " + number(target) +
          " the diluted packing falls apart (its largest bonded cluster holds under half the particles); raise "
          "the fraction or bonding.cutoff");
  } else if (spec.keep_largest_cluster) {
    keep = largest_cluster(n0, alive, pairs);
  }
  std::size_t kept = 0;
  for (std::uint8_t k : keep) kept += k;
  c.report.removed_unconnected = n0 - kept - c.report.removed_diluted;
  c.report.packing_fraction = c.bulk_fraction * kept_volume(keep) / volume_all;
  if (part) c.report.packing_fraction = part->whole.packing_fraction;  // the whole set's volumes

  // Renumber: kept particles in their order; global id = new index (imported: file rows stay in order).
  std::vector<std::int32_t> new_index(n0, -1);
  {
    std::int32_t next = 0;
    for (std::size_t a = 0; a < n0; ++a)
      if (keep[a]) new_index[a] = next++;
  }
  Body<D> body;
  body.length_scale = scene.lattice.spacing;
  Particles<D>& p = body.particles;
  p.resize(kept);
  p.n_owned = kept;
  body.group_size.assign(scene.groups.size(), 0);
  std::vector<double> young_factor(kept, 1.0), strength_factor(kept, 1.0);
  bool any_strength = false;
  std::vector<std::uint32_t> in_groups;
  for (std::size_t a = 0; a < n0; ++a) {
    if (!keep[a]) continue;
    const std::size_t q = static_cast<std::size_t>(new_index[a]);
    const int m = spec.materials[set.material[a]];
    const MaterialSpec& mat = scene.materials[m];
    const double r = set.radius[a];
    for (int k = 0; k < D; ++k) p.position[q][k] = set.position[a][k];
    p.initial_position[q] = p.position[q];
    p.radius[q] = r;
    p.mass[q] = mat.density * volume_of<D>(r, thickness);
    p.inertia[q] = (D == 2 ? 0.5 : 0.4) * p.mass[q] * r * r;
    p.material[q] = static_cast<std::uint16_t>(m);
    p.global_id[q] = static_cast<std::int64_t>(gid_of(q));
    in_groups.clear();
    for (std::size_t g = 0; g < scene.groups.size(); ++g)
      if (scene.groups[g].region.contains(set.position[a], 1e-9 * r)) {
        in_groups.push_back(static_cast<std::uint32_t>(g));
        ++body.group_size[g];
      }
    p.group_set[q] = body.group_sets.index_of(in_groups);
    // An imported file's initial motion, as v(-dt/2) (Boundaries::set_initial_velocities: groups win over it).
    if (!set.velocity.empty())
      for (int k = 0; k < D; ++k) p.velocity[q][k] = set.velocity[a][k];
    if (!set.angular_velocity.empty()) {
      if constexpr (D == 2) p.angular_velocity[q] = set.angular_velocity[a][2];
      else p.angular_velocity[q] = set.angular_velocity[a];
    }
    young_factor[q] = mat.young_factor.sample(packing_uniform(scene.fracture.seed, gid_of(q), 51));
    strength_factor[q] = mat.strength_factor.sample(packing_uniform(scene.fracture.seed, gid_of(q), 52));
    any_strength = any_strength || !mat.strength_factor.is_constant();
  }
  sort_and_renumber(body.group_sets, p.group_set);
  for (std::size_t g = 0; g < scene.groups.size() && !part; ++g)  // a part's groups: summed over the ranks
    if (body.group_size[g] == 0)
      throw InputError(scene.file + ": key 'groups." + scene.groups[g].name +
                       ".region': the region selects no particle of the body");

  // Bond types: as for lattices, 0 is [bonding]'s law, then each [bonding.types.NAME]; a bond's type is the first
  // whose region holds its midpoint.
  std::vector<const BondLawSpec*> laws{&scene.bonding.law};
  for (const BondTypeSpec& t : scene.bonding.types) laws.push_back(&t.law);
  for (std::size_t t = 0; t < laws.size(); ++t) {
    BondType type;
    type.name = t == 0 ? "default" : scene.bonding.types[t - 1].name;
    type.kind = laws[t]->law;
    body.bond_types.push_back(type);
  }
  struct PendingBond {
    std::int32_t a, b;
    std::uint16_t type;
    double length;
    BondGeometry geometry;
    double poisson;
    std::array<std::int8_t, 3> cells;  // periodic: end b's image this many cells away (all 0: b itself)
    Vec<D> b_position;                 // where end b is read
  };
  std::vector<std::vector<PendingBond>> of_type(laws.size());
  std::optional<std::string> unbuildable;
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const auto [a0, b0] = pairs[k];
    if (!keep[a0] || !keep[b0]) continue;
    const std::int32_t a = new_index[a0], b = new_index[b0];
    const Vec3 b_seen = partner_position(k);
    const Vec3 midpoint = 0.5 * (set.position[a0] + b_seen);
    std::uint16_t type = 0;
    for (std::size_t t = 0; t < scene.bonding.types.size() && type == 0; ++t)
      if (scene.bonding.types[t].region.contains(midpoint, 1e-9 * p.radius[a]))
        type = static_cast<std::uint16_t>(t + 1);
    const double nu = 0.5 * (scene.materials[p.material[a]].poisson + scene.materials[p.material[b]].poisson);
    const std::string where = scene.file + ": key 'materials." + scene.materials[p.material[a]].name + ".poisson'";
    Vec<D> xb;
    for (int c = 0; c < D; ++c) xb[c] = b_seen[c];
    const double length = norm(xb - p.position[a]);
    // Lennard-Jones bonds carry no shear: their nu is the network's (alpha = 0), not the material's.
    double alpha = 0.0;
    BondGeometry g;
    try {
      alpha = laws[type]->law == BondLawKind::lennard_jones ? 0.0 : affine_alpha<D>(nu, where);
      g = bond_geometry<D>(*laws[type], alpha, length, p.radius[a], p.radius[b], thickness, where);
    } catch (const InputError& e) {
      if (!part) throw;
      if (!unbuildable) unbuildable = e.what();  // agreed on after the loop: another rank may not meet it
      continue;
    }
    const std::array<std::int8_t, 3> cells = pair_cells.empty() ? std::array<std::int8_t, 3>{} : pair_cells[k];
    of_type[type].push_back({a, b, type, length, g, nu, cells, xb});
  }
  if (part) part->all.agree(unbuildable ? &*unbuildable : nullptr, 0.0);

  // Calibration: the bond modulus E_b of each material so that a body of it alone has E (affine): E = E_b S,
  // S = (1/V) sum_b l_b^2 (A_b / l_b) w(alpha_b), summed over the bulk: each interior particle with half of
  // each of its bonds, V = their volume / the bulk packing fraction.
  std::vector<std::uint8_t> interior(kept, 0);
  double r_max = 0.0, r_sum = 0.0;
  for (std::size_t q = 0; q < kept; ++q) {
    r_max = std::max(r_max, p.radius[q]);
    r_sum += p.radius[q];
  }
  const double margin = 4.0 * r_max;
  std::size_t n_interior = 0;
  for (std::size_t q = 0; q < kept; ++q) {
    Vec3 x{};
    for (int k = 0; k < D; ++k) x[k] = p.position[q][k];
    interior[q] = spec.imported ? 1 : interior_point(scene, x, margin, scene.periodic.axes);
    n_interior += interior[q];
  }
  if (spec.imported) {
    // No shape to measure from: the inner box of the set, as for the fraction.
    Vec3 lo{}, hi{};
    for (int k = 0; k < D; ++k) {
      lo[k] = hi[k] = p.position[0][k];
      for (std::size_t q = 0; q < kept; ++q) {
        lo[k] = std::min(lo[k], p.position[q][k]);
        hi[k] = std::max(hi[k], p.position[q][k]);
      }
    }
    n_interior = 0;
    for (std::size_t q = 0; q < kept; ++q) {
      bool in = true;
      for (int k = 0; k < D; ++k) in = in && p.position[q][k] > lo[k] + margin && p.position[q][k] < hi[k] - margin;
      interior[q] = in;
      n_interior += in;
    }
  }
  if (part) {
    // The whole set's inner box and interior count (imported_set_figures, the same rule over every row).
    const ImportedSetFigures& whole = part->whole;
    n_interior = static_cast<std::size_t>(whole.interior);
    for (std::size_t q = 0; q < kept; ++q) {
      bool in = true;
      for (int k = 0; k < D; ++k)
        in = in && p.position[q][k] > whole.lo[k] + whole.margin && p.position[q][k] < whole.hi[k] - whole.margin;
      interior[q] = in;
    }
    r_max = whole.radius_max;
    r_sum = whole.radius_sum;
  }
  if (n_interior < 50) {
    std::fill(interior.begin(), interior.end(), 1);  // too small for a bulk: the whole body
    n_interior = part ? static_cast<std::size_t>(part->whole.rows) : kept;
  }
  double bulk_volume = 0.0, bond_sum = 0.0;
  for (std::size_t q = 0; q < kept; ++q)
    if (interior[q]) bulk_volume += volume_of<D>(p.radius[q], D == 2 ? thickness : 1.0);
  if (part) bulk_volume = part->whole.bulk_volume;
  const double fraction = c.report.packing_fraction > 0.0 ? c.report.packing_fraction : 1.0;
  bulk_volume /= fraction;
  // A part counts each bond once, on the rank owning its end a (the lower id), in the whole body's bond order.
  auto counted = [&](const PendingBond& pb) { return !part || part->owned[static_cast<std::size_t>(pb.a)]; };
  std::vector<std::array<std::int64_t, 3>> bond_keys;
  std::vector<double> bond_terms;
  for (const auto& list : of_type)
    for (const PendingBond& pb : list) {
      const double share = 0.5 * (interior[pb.a] + interior[pb.b]);
      const double term =
          share * pb.length * pb.length * pb.geometry.stretch_per_modulus * affine_weight<D>(pb.geometry.alpha);
      if (!part) {
        bond_sum += term;
      } else if (counted(pb)) {
        bond_keys.push_back({pb.type, static_cast<std::int64_t>(gid_of(static_cast<std::size_t>(pb.a))),
                             static_cast<std::int64_t>(gid_of(static_cast<std::size_t>(pb.b)))});
        bond_terms.push_back(term);
      }
    }
  if (part) bond_sum = part->all.bond_sums(bond_keys, bond_terms, 1, laws.size(), true)[0];
  if (!(bond_sum > 0.0))
    throw InputError(scene.file +
                     ": key 'bonding.cutoff': the packing makes no bonds among its bulk particles; raise the cutoff");
  const double S = bond_sum / bulk_volume;
  std::vector<double> modulus(scene.materials.size(), 0.0);
  for (std::size_t m = 0; m < scene.materials.size(); ++m) modulus[m] = scene.materials[m].young / S;

  // Bonds, grouped by type; each with its own law parameters, stress section and strength.
  const bool breakable_any = std::any_of(scene.materials.begin(), scene.materials.end(),
                                         [](const MaterialSpec& m) { return m.tensile_strength.has_value(); });
  double affine_young = 0.0;
  std::vector<double> young_terms;  // a part's, in bond_keys' order
  std::vector<std::array<std::int8_t, 3>> bond_cells;
  for (const auto& list : of_type)
    for (const PendingBond& pb : list) {
      const double e_a = modulus[p.material[pb.a]] * young_factor[pb.a],
                   e_b = modulus[p.material[pb.b]] * young_factor[pb.b];
      const double bond_modulus = 2.0 * e_a * e_b / (e_a + e_b);  // two half-bonds in series
      const double k_n = bond_modulus * pb.geometry.stretch_per_modulus;
      body.bonds.add(pb.a, pb.b, pb.type, pb.length,
                     make_bond_frame(p.position[pb.a], pb.b_position, p.orientation[pb.a], p.orientation[pb.b]));
      bond_cells.push_back(pb.cells);
      body.bond_law.push_back(beam_from(*laws[pb.type], pb.geometry, k_n, pb.length, pb.poisson));
      body.bond_section.push_back(pb.geometry.section);
      BondStrength strength;
      for (const std::int32_t end : {pb.a, pb.b}) {
        const MaterialSpec& m = scene.materials[p.material[end]];
        if (!m.tensile_strength) continue;
        strength.tensile = std::min(strength.tensile, *m.tensile_strength * strength_factor[end]);
        strength.shear = std::min(strength.shear, *m.shear_strength * strength_factor[end]);
      }
      const double disorder = std::max(scene.materials[p.material[pb.a]].strength_disorder,
                                       scene.materials[p.material[pb.b]].strength_disorder);
      if (disorder > 0.0) {
        const double u = 2.0 * packing_uniform(scene.fracture.seed ^ 0x626f6e64ULL,
                                               gid_of(static_cast<std::size_t>(pb.a)) << 32 |
                                                   static_cast<std::uint32_t>(gid_of(static_cast<std::size_t>(pb.b))),
                                               53) -
                         1.0;
        strength.tensile *= 1.0 + disorder * u;
        strength.shear *= 1.0 + disorder * u;
      }
      body.bond_strength.push_back(strength);
      const double share = 0.5 * (interior[pb.a] + interior[pb.b]);
      const double young_term = share * pb.length * pb.length * k_n * affine_weight<D>(pb.geometry.alpha);
      if (!part) affine_young += young_term;
      else if (counted(pb)) young_terms.push_back(young_term);
    }
  if (part) affine_young = part->all.bond_sums(bond_keys, young_terms, 1, laws.size(), true)[0];
  if (!breakable_any) body.bond_strength.clear();
  // A rheology's A(T) from the file's temperatures: each bond at the mean of its ends' (in bond order).
  const bool temperature_from_particles =
      std::any_of(scene.materials.begin(), scene.materials.end(),
                  [](const MaterialSpec& m) { return m.rheology && m.rheology->temperature_from_particles; });
  if (temperature_from_particles && !set.temperature.empty()) {
    std::vector<double> temperature(kept, 0.0);
    for (std::size_t a = 0; a < n0; ++a)
      if (keep[a]) temperature[static_cast<std::size_t>(new_index[a])] = set.temperature[a];
    for (const auto& list : of_type)
      for (const PendingBond& pb : list) body.bond_temperature.push_back(0.5 * (temperature[pb.a] + temperature[pb.b]));
  }
  if (scene.fracture.criterion == FractureSpec::Criterion::particle && any_strength)
    body.particle_strength_factor = strength_factor;

  // Calibration records per type (for reports): the mean law of the type's bonds.
  // A part: each counted bond's count, k_n, k_bend, k_bend_cross, k_twist and alpha term, summed per type over
  // the ranks in bond order.
  std::vector<double> type_sums;
  if (part) {
    std::vector<double> terms;
    for (std::size_t k = 0; k < body.bonds.size(); ++k) {
      if (!part->owned[static_cast<std::size_t>(body.bonds.i[k])]) continue;
      const Beam& law = body.bond_law[k];
      const double l = body.bonds.rest_length[k];
      terms.insert(terms.end(), {1.0, law.k_n, law.k_bend, law.k_bend_cross, law.k_twist,
                                 law.k_n > 0.0 ? 2.0 * (law.k_bend + law.k_bend_cross) / (law.k_n * l * l) : 0.0});
    }
    type_sums = part->all.bond_sums(bond_keys, terms, 6, laws.size(), false);
  }
  for (std::size_t t = 0; t < laws.size(); ++t) {
    BondCalibration cal;
    cal.type = body.bond_types[t];
    std::size_t count = 0;
    double alpha = 0.0;
    if (part) {
      const double* sums = &type_sums[6 * t];
      count = static_cast<std::size_t>(sums[0]);
      cal.type.beam.k_n = sums[1];
      cal.type.beam.k_bend = sums[2];
      cal.type.beam.k_bend_cross = sums[3];
      cal.type.beam.k_twist = sums[4];
      alpha = sums[5];
    }
    for (std::size_t k = 0; k < body.bonds.size() && !part; ++k) {
      if (body.bonds.type[k] != t) continue;
      ++count;
      cal.type.beam.k_n += body.bond_law[k].k_n;
      cal.type.beam.k_bend += body.bond_law[k].k_bend;
      cal.type.beam.k_bend_cross += body.bond_law[k].k_bend_cross;
      cal.type.beam.k_twist += body.bond_law[k].k_twist;
      alpha += body.bond_law[k].k_n > 0.0
                   ? 2.0 * (body.bond_law[k].k_bend + body.bond_law[k].k_bend_cross) /
                         (body.bond_law[k].k_n * body.bonds.rest_length[k] * body.bonds.rest_length[k])
                   : 0.0;
    }
    if (count) {
      const double inv = 1.0 / static_cast<double>(count);
      cal.type.beam.k_n *= inv;
      cal.type.beam.k_bend *= inv;
      cal.type.beam.k_bend_cross *= inv;
      cal.type.beam.k_twist *= inv;
      cal.alpha = alpha * inv;
    }
    cal.predicted_young = 0.0;
    body.calibration.push_back(cal);
    body.bond_types[t].beam = cal.type.beam;  // the mean, for anything that reads a type's law
  }

  // Report.
  PackingReport& r = c.report;
  if (part) {
    report_part(r, body, interior, *part);
    r.interior_particles = n_interior;
    r.bond_sum = S;
    r.bond_modulus = modulus;
    r.affine_young = affine_young / bulk_volume;
    body.packing = r;
    return body;
  }
  r.particles = kept;
  r.interior_particles = n_interior;
  r.bond_sum = S;
  r.bond_modulus = modulus;
  r.affine_young = affine_young / bulk_volume;
  std::vector<std::size_t> degree(kept, 0);
  for (std::size_t k = 0; k < body.bonds.size(); ++k) {
    ++degree[body.bonds.i[k]];
    ++degree[body.bonds.j[k]];
  }
  double z_sum = 0.0, z_interior = 0.0;
  for (std::size_t q = 0; q < kept; ++q) {
    z_sum += static_cast<double>(degree[q]);
    if (!interior[q]) continue;
    z_interior += static_cast<double>(degree[q]);
    if (r.coordination_histogram.size() <= degree[q]) r.coordination_histogram.resize(degree[q] + 1, 0);
    ++r.coordination_histogram[degree[q]];
  }
  r.mean_coordination = kept ? z_sum / static_cast<double>(kept) : 0.0;
  r.mean_coordination_interior = z_interior / static_cast<double>(n_interior);
  std::vector<double> radii(p.radius.begin(), p.radius.begin() + static_cast<std::ptrdiff_t>(kept));
  std::sort(radii.begin(), radii.end());
  r.radius_min = radii.front();
  r.radius_max = radii.back();
  r.radius_mean = r_sum / static_cast<double>(kept);
  const double quantiles[5] = {0.1, 0.25, 0.5, 0.75, 0.9};
  for (int k = 0; k < 5; ++k)
    r.radius_percentiles[k] =
        radii[std::min(kept - 1, static_cast<std::size_t>(quantiles[k] * static_cast<double>(kept)))];
  if (!r.generated) {
    double worst = 0.0;
    for (std::size_t k = 0; k < body.bonds.size(); ++k) {
      const double contact = p.radius[body.bonds.i[k]] + p.radius[body.bonds.j[k]];
      worst = std::max(worst, (contact - body.bonds.rest_length[k]) / contact);
    }
    r.max_overlap = worst;
  }
  body.packing = r;
  // Bonds across the periodic faces reach image slots (after the report, which counts bonds by their ends).
  if (scene.periodic.any()) attach_periodic_images(body, cell, bond_cells);
  return body;
}

}  // namespace

namespace {

template <int D>
void scale_laws(Body<D>& body, double rotation, double stiffness) {
  for (Beam& b : body.bond_law) {
    b.k_n *= stiffness;
    b.k_bend *= rotation * stiffness;
    b.k_bend_cross *= rotation * stiffness;
    b.k_twist *= rotation * stiffness;
  }
}

}  // namespace

// calibration = "measured": a sample block of the same packing (radii, mode, fraction, materials, factors,
// bonding; another seed) is built with the affine bonds and pulled statically (probe_elasticity). A factor on
// the bonds' rotational stiffnesses is found by the secant method so that the sample's nu is the first
// material's, then a factor on all stiffnesses so that its E is that material's E. Both factors are applied
// to every bond of the body.
template <int D>
Body<D> build_packed_body(const Scene& scene) {
  if (scene.packing->calibration != PackingSpec::Calibration::measured) return build_affine_body<D>(scene);
  const double d = scene.lattice.spacing;  // mean diameter
  const double length = (D == 2 ? 48.0 : 24.0) * d, height = (D == 2 ? 24.0 : 12.0) * d;
  Scene sample = scene;
  sample.packing->calibration = PackingSpec::Calibration::affine;
  sample.packing->seed = scene.packing->seed + 7919;
  sample.shape = ShapeSpec{};
  sample.shape.kind = ShapeSpec::Kind::box;
  sample.shape.min = Vec3{};
  sample.shape.max = Vec3{{length, height, D == 3 ? height : 0.0}};
  sample.subtract.clear();
  sample.periodic = {};  // the sample is a free block
  sample.groups.clear();
  sample.bonding.types.clear();
  Body<D> probe_body = build_affine_body<D>(sample);
  const MaterialSpec& target = scene.materials[scene.lattice.material];
  const double section = D == 2 ? height * scene.lattice.thickness : height * height;
  const double force = 1e-6 * target.young * section;
  int probes = 0;
  long iterations = 0;
  auto measure = [&](double rotation) {
    Body<D> scaled = probe_body;
    scale_laws(scaled, rotation, 1.0);
    ++probes;
    const ElasticProbe e = probe_elasticity(scaled, force, section, 1.5 * d, 2.0 * d);
    iterations += e.iterations;
    return e;
  };
  ElasticProbe first = measure(1.0);
  if (!(first.young > 0.0))
    throw InputError(scene.file +
                     ": key 'packing.calibration': the sample block of the packing did not give a positive "
                     "Young's modulus (too few bonds?); use \"affine\"");
  // Secant on the rotation factor for nu; its start from the affine slope dnu/dalpha.
  double rotation = 1.0, previous_rotation = 0.0;
  ElasticProbe now = first, previous{};
  // Central (Lennard-Jones) bonds have no rotational stiffness to tune: only E is corrected.
  const bool tunable = std::any_of(probe_body.bond_types.begin(), probe_body.bond_types.end(),
                                   [](const BondType& t) { return t.is_beam(); });
  for (int it = 0; tunable && it < 6 && std::fabs(now.poisson - target.poisson) > 1e-3; ++it) {
    double next;
    if (it == 0) {
      next = rotation * (1.0 + 5.0 * (now.poisson - target.poisson));
    } else {
      const double slope = (now.poisson - previous.poisson) / (rotation - previous_rotation);
      next = slope != 0.0 ? rotation - (now.poisson - target.poisson) / slope : rotation;
    }
    next = std::clamp(next, 0.25 * rotation, 4.0 * rotation);
    previous = now;
    previous_rotation = rotation;
    rotation = next;
    now = measure(rotation);
  }
  if (tunable && std::fabs(now.poisson - target.poisson) > 0.01)
    throw InputError(scene.file + ": key 'materials." + target.name +
                     ".poisson': the packing's bonds cannot reach nu = " + number(target.poisson) +
                     " (the sample gives " + number(now.poisson) + "); use calibration = \"affine\"");
  const double stiffness = target.young / now.young;
  Body<D> body = build_affine_body<D>(scene);
  scale_laws(body, rotation, stiffness);
  for (std::size_t t = 0; t < body.calibration.size(); ++t) {
    Beam& mean = body.bond_types[t].beam;
    mean.k_n *= stiffness;
    mean.k_bend *= rotation * stiffness;
    mean.k_bend_cross *= rotation * stiffness;
    mean.k_twist *= rotation * stiffness;
    body.calibration[t].type.beam = mean;
    body.calibration[t].alpha *= rotation;
  }
  PackingReport& r = *body.packing;
  r.measured = true;
  r.sample_particles = probe_body.particles.n_owned;
  r.sample_young_affine = first.young;
  r.sample_poisson_affine = first.poisson;
  r.sample_young = now.young * stiffness;
  r.sample_poisson = now.poisson;
  r.rotation_factor = rotation;
  r.stiffness_factor = stiffness;
  r.sample_probes = probes;
  r.sample_iterations = iterations;
  for (double& e : r.bond_modulus) e *= stiffness;
  r.affine_young *= stiffness;
  return body;
}

template <int D>
ImportedSetFigures imported_set_figures(const Scene& scene, const ParticleSet& block, const PackingCollectives& all) {
  // build_affine_body's loops over every row, each a fold over the rank-ordered blocks: the same bits.
  ImportedSetFigures f;
  std::vector<std::int64_t> rows{static_cast<std::int64_t>(block.size())};
  all.sum(rows);
  f.rows = rows[0];
  const double huge = std::numeric_limits<double>::infinity();
  double r_max = 0.0, r_min = huge;
  Vec3 lo{huge, huge, huge}, hi{-huge, -huge, -huge};
  for (std::size_t a = 0; a < block.size(); ++a) {
    r_max = std::max(r_max, block.radius[a]);
    r_min = std::min(r_min, block.radius[a]);
    for (int k = 0; k < D; ++k) {
      lo[k] = std::min(lo[k], block.position[a][k]);
      hi[k] = std::max(hi[k], block.position[a][k]);
    }
  }
  r_max = all.max(r_max);
  r_min = -all.max(-r_min);
  for (int k = 0; k < D; ++k) {
    lo[k] = -all.max(-lo[k]);
    hi[k] = all.max(hi[k]);
  }
  f.lo = lo;
  f.hi = hi;
  f.radius_max = r_max;
  f.radius_min = r_min;
  f.margin = 4.0 * r_max;
  // The fraction's inner box (build_affine_body: the bounding box less two largest diameters each side).
  Vec3 inner_lo = lo, inner_hi = hi;
  double inner = 1.0;
  bool usable = true;
  for (int k = 0; k < D; ++k) {
    inner_lo[k] += 4.0 * r_max;
    inner_hi[k] -= 4.0 * r_max;
    usable = usable && inner_hi[k] > inner_lo[k];
    inner *= inner_hi[k] - inner_lo[k];
  }
  const double thickness = D == 2 ? scene.lattice.thickness : 0.0;
  const auto n0 = static_cast<double>(f.rows);
  std::int64_t interior_here = 0;
  for (std::size_t a = 0; a < block.size(); ++a) {
    bool in = true;
    for (int k = 0; k < D; ++k)
      in = in && block.position[a][k] > lo[k] + f.margin && block.position[a][k] < hi[k] - f.margin;
    interior_here += in;
  }
  std::vector<std::int64_t> interior{interior_here};
  all.sum(interior);
  f.interior = interior[0];
  const bool all_interior = f.interior < 50;
  // Carried: volume_all, solid, mean radius, the interior (or every) particle's volume, radius sum.
  const std::vector<double> sums = all.chain({0.0, 0.0, 0.0, 0.0, 0.0}, [&](std::vector<double>& acc) {
    for (std::size_t a = 0; a < block.size(); ++a) {
      const double r = block.radius[a];
      acc[0] += volume_of<D>(r, 1.0);
      if (usable) {
        bool in = true;
        for (int k = 0; k < D; ++k)
          in = in && block.position[a][k] >= inner_lo[k] && block.position[a][k] < inner_hi[k];
        if (in) acc[1] += volume_of<D>(r, 1.0);
      }
      acc[2] += r / n0;
      bool interior_a = all_interior;
      for (int k = 0; k < D && !all_interior; ++k) {
        if (k == 0) interior_a = true;
        interior_a = interior_a && block.position[a][k] > lo[k] + f.margin && block.position[a][k] < hi[k] - f.margin;
      }
      if (interior_a) acc[3] += volume_of<D>(r, D == 2 ? thickness : 1.0);
      acc[4] += r;
    }
  });
  const double volume_all = sums[0], solid = sums[1];
  if (usable && solid > 0.0) {
    f.bulk_fraction = solid / inner;
  } else {
    double box = 1.0;
    for (int k = 0; k < D; ++k) box *= inner_hi[k] - inner_lo[k] + 8.0 * r_max + 2.0 * sums[2];
    f.bulk_fraction = volume_all / box;
    f.fraction_estimated_from_all = true;
  }
  f.packing_fraction = f.bulk_fraction * volume_all / volume_all;  // every row is kept: kept_volume = volume_all
  f.bulk_volume = sums[3];
  f.radius_sum = sums[4];
  // Percentiles: the radius of rank floor(q N) in sorted order, by bisection on the (positive) radii's bits.
  const double quantiles[5] = {0.1, 0.25, 0.5, 0.75, 0.9};
  const auto kept = static_cast<std::size_t>(f.rows);
  std::array<std::uint64_t, 5> low{}, high{};
  std::array<std::int64_t, 5> target{};
  std::uint64_t top = 0;
  std::memcpy(&top, &r_max, sizeof top);
  for (int k = 0; k < 5; ++k) {
    target[k] = static_cast<std::int64_t>(
        std::min(kept - 1, static_cast<std::size_t>(quantiles[k] * static_cast<double>(kept))));
    high[k] = top;
  }
  for (int it = 0; it < 64; ++it) {
    std::vector<std::int64_t> at_most(5, 0);
    std::array<double, 5> mid{};
    for (int k = 0; k < 5; ++k) {
      const std::uint64_t m = low[k] + (high[k] - low[k]) / 2;
      std::memcpy(&mid[k], &m, sizeof m);
    }
    for (const double r : block.radius)
      for (int k = 0; k < 5; ++k) at_most[k] += r <= mid[k];
    all.sum(at_most);
    for (int k = 0; k < 5; ++k) {
      const std::uint64_t m = low[k] + (high[k] - low[k]) / 2;
      if (low[k] >= high[k]) continue;
      if (at_most[k] > target[k]) high[k] = m;
      else low[k] = m + 1;
    }
  }
  for (int k = 0; k < 5; ++k) std::memcpy(&f.radius_percentiles[k], &low[k], sizeof low[k]);
  return f;
}

template <int D>
Body<D> build_imported_part(const Scene& scene, const ParticleSet& subset, const std::vector<std::int64_t>& global_id,
                            const std::vector<std::uint8_t>& owned, const ImportedSetFigures& whole,
                            const PackingCollectives& all) {
  const PartOfSet part{global_id, owned, whole, all};
  return build_affine_body<D>(scene, &subset, &part);
}

template ImportedSetFigures imported_set_figures<2>(const Scene&, const ParticleSet&, const PackingCollectives&);
template ImportedSetFigures imported_set_figures<3>(const Scene&, const ParticleSet&, const PackingCollectives&);
template Body<2> build_imported_part<2>(const Scene&, const ParticleSet&, const std::vector<std::int64_t>&,
                                        const std::vector<std::uint8_t>&, const ImportedSetFigures&,
                                        const PackingCollectives&);
template Body<3> build_imported_part<3>(const Scene&, const ParticleSet&, const std::vector<std::int64_t>&,
                                        const std::vector<std::uint8_t>&, const ImportedSetFigures&,
                                        const PackingCollectives&);
template Body<2> build_packed_body<2>(const Scene&);
template Body<3> build_packed_body<3>(const Scene&);

}  // namespace numfrac

#include "scene/sizing.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "model/bonds.hpp"
#include "model/errors.hpp"
#include "model/particles.hpp"

namespace numfrac {
namespace {

// The fraction of the bounding box inside the shape and outside every subtracted one, sampled at the centres
// of a grid of 32^D cells (at least one cell's worth: thin shapes still hold sites).
double shape_volume(int dimension, const ShapeSpec& shape, const std::vector<ShapeSpec>& subtract) {
  Vec3 lo, hi;
  shape.bounding_box(lo, hi);
  double box = 1.0;
  for (int k = 0; k < dimension; ++k) box *= std::max(hi[k] - lo[k], 0.0);
  constexpr int kSamples = 32;
  const int nz = dimension == 3 ? kSamples : 1;
  long inside = 0, total = 0;
  for (int iz = 0; iz < nz; ++iz)
    for (int iy = 0; iy < kSamples; ++iy)
      for (int ix = 0; ix < kSamples; ++ix) {
        const int index[3] = {ix, iy, iz};
        Vec3 x{};
        for (int k = 0; k < dimension; ++k) x[k] = lo[k] + (index[k] + 0.5) / kSamples * (hi[k] - lo[k]);
        bool in = shape.contains(x);
        for (const ShapeSpec& s : subtract) in = in && !s.contains(x);
        inside += in;
        ++total;
      }
  return box * std::max(static_cast<double>(inside), 1.0) / static_cast<double>(total);
}

struct BodyEstimate {
  double particles = 0.0;
  int coordination = 0;
  std::string key;
};

BodyEstimate estimate_body(int dimension, const LatticeSpec& lattice, const std::optional<PackingSpec>& packing,
                           const ShapeSpec& shape, const std::vector<ShapeSpec>& subtract, const std::string& prefix) {
  BodyEstimate e;
  if (packing && (packing->imported || packing->deferred)) {
    e.particles = static_cast<double>(packing->imported ? packing->imported->size() : packing->deferred->rows);
    e.coordination = dimension == 2 ? 6 : 12;
    e.key = prefix + "packing.file";
    return e;
  }
  const double volume = shape_volume(dimension, shape, subtract);
  if (packing) {
    // The mean particle volume (area in 2D) from the radius distribution's quantiles.
    constexpr int kQuantiles = 1024;
    double mean = 0.0;
    for (int q = 0; q < kQuantiles; ++q) {
      const double r = packing->radius.sample((q + 0.5) / kQuantiles);
      mean += dimension == 2 ? M_PI * r * r : 4.0 / 3.0 * M_PI * r * r * r;
    }
    mean /= kQuantiles;
    const double fraction = packing->packing_fraction.value_or(dimension == 2 ? 0.91 : 0.74);
    e.particles = fraction * volume / mean;
    e.coordination = dimension == 2 ? 6 : 12;
    e.key = prefix + "packing.radius";
    return e;
  }
  static const double site_volume_factor[] = {std::sqrt(3.0) / 2.0, 1.0 / std::sqrt(2.0), 1.0};
  static const int coordination[] = {6, 12, 6};
  const int type = static_cast<int>(lattice.type);
  e.particles = volume / (site_volume_factor[type] * std::pow(lattice.spacing, dimension));
  e.coordination = coordination[type];
  e.key = prefix + "lattice.spacing";
  return e;
}

std::string bytes_text(double bytes) {
  static const char* units[] = {"bytes", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"};
  int u = 0;
  while (u < 6 && bytes >= 1024.0) {
    bytes /= 1024.0;
    ++u;
  }
  std::ostringstream o;
  o.precision(3);
  if (bytes >= 1e6) o << bytes * std::pow(1024.0, u) << " bytes";
  else o << bytes << " " << units[u];
  return o.str();
}

}  // namespace

SizeEstimate estimate_scene_size(const Scene& scene) {
  const int D = scene.dimension;
  std::vector<BodyEstimate> bodies;
  if (scene.bodies.empty()) {
    bodies.push_back(estimate_body(D, scene.lattice, scene.packing, scene.shape, scene.subtract, ""));
  } else {
    for (const BodySpec& b : scene.bodies)
      bodies.push_back(estimate_body(D, b.lattice, b.packing, b.shape, b.subtract, "bodies." + b.name + "."));
  }
  const double particle_bytes =
      static_cast<double>(D == 2 ? Particles<2>::bytes_per_particle() : Particles<3>::bytes_per_particle());
  // A bond: its fields, and its two entries in the particle -> bond adjacency (an index each).
  const double bond_bytes = static_cast<double>(D == 2 ? Bonds<2>::bytes_per_bond() : Bonds<3>::bytes_per_bond()) +
                            2.0 * sizeof(std::int64_t);
  SizeEstimate s;
  double largest = -1.0;
  for (const BodyEstimate& b : bodies) {
    const double per_particle = particle_bytes + 0.5 * b.coordination * bond_bytes;
    s.particles += b.particles;
    s.bytes += b.particles * per_particle;
    if (b.particles > largest) {
      largest = b.particles;
      s.key = b.key;
      s.bytes_per_particle = per_particle;
    }
  }
  return s;
}

double physical_memory_bytes() {
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGE_SIZE);
  return pages > 0 && page > 0 ? static_cast<double>(pages) * static_cast<double>(page) : 0.0;
}

void check_scene_size(const Scene& scene, int ranks, double memory_bytes) {
  if (!(memory_bytes > 0.0)) return;
  const SizeEstimate s = estimate_scene_size(scene);
  const double per_rank = s.bytes / std::max(ranks, 1);
  if (per_rank <= memory_bytes && std::isfinite(per_rank)) return;
  std::ostringstream o;
  o.precision(3);
  o << scene.file << ": key '" << s.key << "': the scene would hold about " << s.particles << " particles, about "
    << bytes_text(s.bytes) << " of memory (" << std::lround(s.bytes_per_particle)
    << " bytes per particle with its bonds)";
  if (ranks > 1) o << ", " << bytes_text(per_rank) << " on each of " << ranks << " ranks";
  o << "; this machine has " << bytes_text(memory_bytes)
    << (scene.bodies.empty() && !scene.packing ? ": raise the spacing, shrink the shape or use more MPI ranks"
                                               : ": raise the radii or shrink the shape");
  throw InputError(o.str());
}

}  // namespace numfrac

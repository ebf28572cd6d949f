// Several bodies in one scene ([bodies.NAME]): each body is built alone, as the single body of a scene of its
// own, and the bodies are then joined in the scene's (alphabetical) order. Bonds never join two bodies; the
// bodies touch through contacts only.
#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>
#include <unordered_map>

#include "scene/builder.hpp"

namespace numfrac {
namespace {

// Most overlap / (r_i + r_j) between particles of two bodies at the start: more is a body placed inside
// another, which the contact law would throw apart at the first step.
constexpr double kBodyOverlapTolerance = 0.01;

// The scene of body b alone, in the single-body form. Groups are left out (they are selected on the joined
// body); the disorder draws of every body but the first take a key of their own, so that two bodies of the
// same size do not repeat each other's pattern.
Scene scene_of_body(const Scene& scene, std::size_t b) {
  Scene s = scene;
  const BodySpec& body = scene.bodies[b];
  s.bodies.clear();
  s.group_body.clear();
  s.groups.clear();
  s.lattice = body.lattice;
  s.packing = body.packing;
  s.shape = body.shape;
  s.subtract = body.subtract;
  s.bonding.cutoff = body.cutoff;
  s.fracture.seed = scene.fracture.seed + 0x9E3779B97F4A7C15ull * b;
  return s;
}

// An error of a body's build names the single-body keys ('lattice.spacing', 'geometry.shape'): these become
// the body's keys; other keys (materials, bonding) get the body's name appended.
std::string for_body(std::string message, const std::string& name) {
  const std::string prefix = "key 'bodies." + name + ".";
  bool renamed = false;
  for (const auto& [from, to] : std::array<std::pair<std::string, std::string>, 3>{
           {{"key 'lattice", prefix + "lattice"}, {"key 'packing", prefix + "packing"}, {"key 'geometry.", prefix}}}) {
    const std::size_t at = message.find(from);
    if (at == std::string::npos) continue;
    message.replace(at, from.size(), to);
    renamed = true;
  }
  return renamed ? message : message + " (body '" + name + "')";
}

// Throws InputError when particles of two different bodies overlap by more than kBodyOverlapTolerance.
template <int D>
void check_body_overlaps(const Scene& scene, const Particles<D>& p, const std::vector<std::uint16_t>& body_of) {
  const std::size_t n = p.n_owned;
  double r_max = 0.0;
  Vec3 lo{};
  for (int k = 0; k < D; ++k) lo[k] = p.position[0][k];
  for (std::size_t a = 0; a < n; ++a) {
    r_max = std::max(r_max, p.radius[a]);
    for (int k = 0; k < D; ++k) lo[k] = std::min(lo[k], p.position[a][k]);
  }
  const double side = 2.0 * r_max;
  auto cell_of = [&](std::size_t a) {
    std::array<std::int64_t, 3> c{0, 0, 0};
    for (int k = 0; k < D; ++k) c[k] = static_cast<std::int64_t>(std::floor((p.position[a][k] - lo[k]) / side));
    return c;
  };
  auto key = [](std::int64_t x, std::int64_t y, std::int64_t z) {
    return (static_cast<std::uint64_t>(x) << 42) ^ (static_cast<std::uint64_t>(y) << 21) ^
           static_cast<std::uint64_t>(z);
  };
  std::unordered_map<std::uint64_t, std::vector<std::size_t>> cells;
  for (std::size_t a = 0; a < n; ++a) {
    const auto c = cell_of(a);
    cells[key(c[0], c[1], c[2])].push_back(a);
  }
  const std::int64_t reach_z = D == 3 ? 1 : 0;
  for (std::size_t a = 0; a < n; ++a) {
    const auto c = cell_of(a);
    for (std::int64_t dz = -reach_z; dz <= reach_z; ++dz)
      for (std::int64_t dy = -1; dy <= 1; ++dy)
        for (std::int64_t dx = -1; dx <= 1; ++dx) {
          if (c[0] + dx < 0 || c[1] + dy < 0 || c[2] + dz < 0) continue;
          const auto it = cells.find(key(c[0] + dx, c[1] + dy, c[2] + dz));
          if (it == cells.end()) continue;
          for (const std::size_t b : it->second) {
            if (b <= a || body_of[b] == body_of[a]) continue;
            const double contact = p.radius[a] + p.radius[b];
            const double overlap = contact - norm(p.position[b] - p.position[a]);
            if (overlap <= kBodyOverlapTolerance * contact) continue;
            const BodySpec& first = scene.bodies[body_of[a]];
            const BodySpec& second = scene.bodies[body_of[b]];
            std::ostringstream msg;
            msg << scene.file << ": key 'bodies." << second.name << "': overlaps body '" << first.name
                << "' at the start: particles " << p.global_id[a] << " and " << p.global_id[b] << " overlap by "
                << overlap / contact << " of their radii's sum (at most " << kBodyOverlapTolerance
                << " is accepted); move the bodies apart (offset or shape)";
            throw InputError(msg.str());
          }
        }
  }
}

// v = v0 + omega x (x - x0) and every particle's angular velocity omega, for the particles [first, end).
template <int D>
void set_rigid_motion(const BodySpec& spec, Particles<D>& p, std::size_t first, std::size_t end) {
  if (norm(spec.velocity) == 0.0 && norm(spec.angular_velocity) == 0.0) return;
  Vec3 center{};
  if (spec.center) {
    center = *spec.center;
  } else {
    double mass = 0.0;
    for (std::size_t a = first; a < end; ++a) {
      mass += p.mass[a];
      for (int k = 0; k < D; ++k) center[k] += p.mass[a] * p.position[a][k];
    }
    center = (1.0 / mass) * center;
  }
  const Vec3& w = spec.angular_velocity;
  for (std::size_t a = first; a < end; ++a) {
    Vec3 r{};
    for (int k = 0; k < D; ++k) r[k] = p.position[a][k] - center[k];
    const Vec3 spin{{w[1] * r[2] - w[2] * r[1], w[2] * r[0] - w[0] * r[2], w[0] * r[1] - w[1] * r[0]}};
    for (int k = 0; k < D; ++k) p.velocity[a][k] = spec.velocity[k] + spin[k];
    if constexpr (D == 2) p.angular_velocity[a] = w[2];
    else p.angular_velocity[a] = w;
  }
}

}  // namespace

template <int D>
Body<D> build_bodies(const Scene& scene) {
  std::vector<Body<D>> parts;
  for (std::size_t b = 0; b < scene.bodies.size(); ++b) {
    try {
      parts.push_back(build_body<D>(scene_of_body(scene, b)));
    } catch (const InputError& e) {
      throw InputError(for_body(e.what(), scene.bodies[b].name));
    }
  }
  Body<D> body;
  std::size_t particles = 0;
  bool per_bond_strength_factor = false, per_bond_law = false, particle_factor = false;
  body.length_scale = parts[0].length_scale;
  for (const Body<D>& part : parts) {
    particles += part.particles.n_owned;
    per_bond_strength_factor = per_bond_strength_factor || !part.bonds.strength_factor.empty();
    per_bond_law = per_bond_law || !part.bond_law.empty();
    particle_factor = particle_factor || !part.particle_strength_factor.empty();
    body.length_scale = std::min(body.length_scale, part.length_scale);
  }
  if (particles > static_cast<std::size_t>(INT32_MAX))
    throw InputError(scene.file + ": key 'bodies': too many particles for one rank");
  Particles<D>& p = body.particles;
  p.resize(particles);
  p.n_owned = particles;
  std::vector<std::uint16_t> body_of(particles);
  std::vector<double> group_tolerance(particles);
  // Global ids: body after body, each body's in its own order (the order of its single-body build).
  std::size_t first = 0;
  for (std::size_t b = 0; b < parts.size(); ++b) {
    Body<D>& part = parts[b];
    const Particles<D>& q = part.particles;
    const std::size_t first_type = body.bond_types.size();
    BodyReport report;
    report.name = scene.bodies[b].name;
    report.first_particle = first;
    report.particles = q.n_owned;
    report.first_bond = body.bonds.size();
    report.bonds = part.bonds.size();
    report.first_type = first_type;
    report.types = part.bond_types.size();
    report.materials = scene.bodies[b].packing ? scene.bodies[b].packing->materials
                                               : std::vector<int>{scene.bodies[b].lattice.material};
    report.packing = part.packing;
    for (std::size_t a = 0; a < q.n_owned; ++a) {
      Particles<D>::List::copy(p, first + a, q, a, 0u);
      p.global_id[first + a] = static_cast<std::int64_t>(first) + q.global_id[a];
      body_of[first + a] = static_cast<std::uint16_t>(b);
      // The groups' tolerance of the single-body builds: 1e-9 of the spacing (lattices), of the radius (packings).
      group_tolerance[first + a] = 1e-9 * (scene.bodies[b].packing ? q.radius[a] : scene.bodies[b].lattice.spacing);
      report.mass += q.mass[a];
    }
    for (std::size_t t = 0; t < part.bond_types.size(); ++t) {
      BondType type = part.bond_types[t];
      type.name = report.name + "/" + type.name;
      BondCalibration calibration = part.calibration[t];
      calibration.type.name = type.name;
      body.bond_types.push_back(type);
      body.calibration.push_back(calibration);
    }
    for (std::size_t k = 0; k < part.bonds.size(); ++k) {
      body.bonds.add(static_cast<std::int32_t>(first) + part.bonds.i[k],
                     static_cast<std::int32_t>(first) + part.bonds.j[k],
                     static_cast<std::uint16_t>(first_type + part.bonds.type[k]), part.bonds.rest_length[k],
                     part.bonds.frame_of(k));
      body.bonds.alive.back() = part.bonds.alive[k];
      if (per_bond_strength_factor)
        body.bonds.strength_factor.push_back(part.bonds.strength_factor.empty() ? 1.0 : part.bonds.strength_factor[k]);
      if (per_bond_law) {
        // A body without per-bond laws gets its types' (what Body::with_law_of reads when the arrays are empty).
        const BondType& type = part.bond_types[part.bonds.type[k]];
        body.bond_law.push_back(part.bond_law.empty() ? type.beam : part.bond_law[k]);
        body.bond_section.push_back(part.section_of(k));
        body.bond_strength.push_back(part.strength_of(k));
      }
    }
    if (particle_factor)
      for (std::size_t a = 0; a < q.n_owned; ++a)
        body.particle_strength_factor.push_back(
            part.particle_strength_factor.empty() ? 1.0 : part.particle_strength_factor[a]);
    set_rigid_motion<D>(scene.bodies[b], p, first, first + q.n_owned);
    first += q.n_owned;
    body.bodies.push_back(std::move(report));
    part = Body<D>{};
  }
  check_body_overlaps<D>(scene, p, body_of);

  // Groups select space regions over all bodies (or one body's particles with groups.NAME.body).
  body.group_size.assign(scene.groups.size(), 0);
  body.group_sets = GroupSets{};
  std::vector<std::uint32_t> in_groups;
  for (std::size_t a = 0; a < particles; ++a) {
    Vec3 x{};
    for (int k = 0; k < D; ++k) x[k] = p.position[a][k];
    in_groups.clear();
    for (std::size_t g = 0; g < scene.groups.size(); ++g) {
      const int only = scene.group_body.empty() ? -1 : scene.group_body[g];
      if ((only < 0 || only == body_of[a]) && scene.groups[g].region.contains(x, group_tolerance[a])) {
        in_groups.push_back(static_cast<std::uint32_t>(g));
        ++body.group_size[g];
      }
    }
    p.group_set[a] = body.group_sets.index_of(in_groups);
  }
  sort_and_renumber(body.group_sets, p.group_set);
  for (std::size_t g = 0; g < scene.groups.size(); ++g)
    if (body.group_size[g] == 0 && !scene.group_body.empty() && scene.group_body[g] >= 0)
      throw InputError(scene.file + ": key 'groups." + scene.groups[g].name +
                       ".region': the region selects no particle of body '" +
                       scene.bodies[static_cast<std::size_t>(scene.group_body[g])].name + "'");
  check_group_sizes(scene, body.group_size);
  return body;
}

template Body<2> build_bodies<2>(const Scene&);
template Body<3> build_bodies<3>(const Scene&);

}  // namespace numfrac

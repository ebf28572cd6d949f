#include "run/parts/fretting.hpp"

#include <algorithm>
#include <array>
#include <cstdio>
#include <map>
#include <numeric>
#include <string>
#include <unordered_map>

#include "model/errors.hpp"

namespace numfrac {

template <int D>
std::vector<IndenterContact<D>> indenter_contacts(const Simulation<D>& sim, std::size_t b) {
  using Shape = typename RigidSurface<D>::Shape;
  std::vector<IndenterContact<D>> out;
  if (!sim.contacts_enabled()) return out;
  const Particles<D>& p = sim.particles();
  const ContactLaw& law = sim.contact_law();
  const RigidSurface<D>& surface = sim.rigid().surfaces()[b];
  const std::vector<ContactState<D>>& history = sim.contacts().rigid_history(b);
  for (std::size_t a = 0; a < p.n_owned && a < history.size(); ++a) {
    // The overlap and the Hertz radius as add_rigid_contacts (kernels/contacts.hpp) takes them.
    Vec<D> d = p.position[a] - surface.point;
    Vec<D> n{};
    double overlap = 0.0;
    if (surface.shape == Shape::plane) {
      overlap = p.radius[a] - dot(d, surface.normal);
      n = surface.normal;
    } else {
      if (surface.shape == Shape::cylinder) d = d - dot(d, surface.normal) * surface.normal;
      const double distance = norm(d);
      overlap = surface.radius + p.radius[a] - distance;
      if (distance > 0.0) n = (1.0 / distance) * d;
    }
    if (overlap <= 0.0) continue;
    double r_eff = p.radius[a];
    if (surface.shape == Shape::sphere) r_eff = p.radius[a] * surface.radius / (p.radius[a] + surface.radius);
    else if (surface.shape == Shape::cylinder)
      r_eff = std::sqrt(p.radius[a] * p.radius[a] * surface.radius / (p.radius[a] + surface.radius));
    double f_n = 0.0, k_tangent = 0.0;
    if (law.model == ContactModel::linear) {
      f_n = law.wall_stiffness * overlap;
      k_tangent = law.wall_stiffness;
    } else {
      const double k_h = (4.0 / 3.0) * law.wall_stiffness * std::sqrt(r_eff);
      f_n = k_h * overlap * std::sqrt(overlap);
      k_tangent = 1.5 * k_h * std::sqrt(overlap);
    }
    IndenterContact<D> c;
    c.global_id = static_cast<std::int64_t>(p.global_id[a]);
    c.offset = p.position[a] - surface.point;
    c.normal = n;
    c.normal_force = f_n;
    c.tangential_force = (-law.tangential_ratio * k_tangent) * history[a].tangential;
    c.friction_cap = surface.friction * f_n;
    c.sliding = norm(c.tangential_force) >= (1.0 - kSlidingTolerance) * c.friction_cap;
    out.push_back(c);
  }
  return out;
}

LineContactFigures line_contact_figures(const std::vector<IndenterContact<2>>& contacts, double spacing,
                                        double thickness) {
  LineContactFigures f;
  f.touching = contacts.size();
  double sum_f = 0.0, sum_fx2 = 0.0, sum_m = 0.0, sum_mx2 = 0.0;
  double stuck_min = 0.0, stuck_max = 0.0;
  const double area = spacing * thickness;
  for (const IndenterContact<2>& c : contacts) {
    const double x = c.offset[0];
    const double load = -c.normal_force * c.normal[1];
    f.load += load;
    f.tangential += c.tangential_force[0];
    sum_f += c.normal_force;
    sum_fx2 += c.normal_force * x * x;
    f.peak_sample = std::max(f.peak_sample, c.normal_force / area);
    const double margin = std::max(0.0, c.friction_cap - norm(c.tangential_force));
    sum_m += margin;
    sum_mx2 += margin * x * x;
    if (!c.sliding) {
      stuck_min = f.stuck == 0 ? x : std::min(stuck_min, x);
      stuck_max = f.stuck == 0 ? x : std::max(stuck_max, x);
      ++f.stuck;
    }
  }
  if (sum_f > 0.0) f.half_width = 2.0 * std::sqrt(sum_fx2 / sum_f);
  if (sum_m > 0.0) f.stick_half_width = 2.0 * std::sqrt(sum_mx2 / sum_m);
  if (f.stuck > 0) f.stuck_extent = 0.5 * (stuck_max - stuck_min) + 0.5 * spacing;
  // p^2 = A - B x^2 by least squares over the contacts: p0 = sqrt(A).
  double s1 = 0.0, sx = 0.0, sxx = 0.0, sy = 0.0, sxy = 0.0;
  for (const IndenterContact<2>& c : contacts) {
    const double u = c.offset[0] * c.offset[0], p = c.normal_force / area;
    s1 += 1.0, sx += u, sxx += u * u, sy += p * p, sxy += u * p * p;
  }
  const double det = s1 * sxx - sx * sx;
  if (contacts.size() >= 3 && det > 0.0) {
    const double intercept = (sy * sxx - sx * sxy) / det;
    f.peak_pressure_fit = intercept > 0.0 ? std::sqrt(intercept) : 0.0;
  }
  return f;
}

namespace {

// Union-find with path halving; the root of a set is its smallest member, so labels do not depend on the order
// of the unions.
struct DisjointSets {
  std::vector<std::size_t> parent;
  explicit DisjointSets(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), std::size_t{0}); }
  std::size_t find(std::size_t a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  }
  void join(std::size_t a, std::size_t b) {
    a = find(a), b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

// The eigenvectors of a symmetric n x n matrix (n <= 3) by Jacobi rotations: columns of v, eigenvalues on a's
// diagonal.
void jacobi_eigen(int n, double a[3][3], double v[3][3]) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) v[r][c] = r == c ? 1.0 : 0.0;
  for (int sweep = 0; sweep < 50; ++sweep) {
    double off = 0.0, diagonal = 0.0;
    for (int r = 0; r < n; ++r) {
      diagonal += a[r][r] * a[r][r];
      for (int c = r + 1; c < n; ++c) off += a[r][c] * a[r][c];
    }
    if (off <= 1e-30 * diagonal || off == 0.0) return;
    for (int p = 0; p < n; ++p)
      for (int q = p + 1; q < n; ++q) {
        if (a[p][q] == 0.0) continue;
        const double theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
        const double t = (theta >= 0.0 ? 1.0 : -1.0) / (std::fabs(theta) + std::sqrt(theta * theta + 1.0));
        const double c = 1.0 / std::sqrt(t * t + 1.0), s = t * c;
        for (int k = 0; k < n; ++k) {
          const double akp = a[k][p], akq = a[k][q];
          a[k][p] = c * akp - s * akq, a[k][q] = s * akp + c * akq;
        }
        for (int k = 0; k < n; ++k) {
          const double apk = a[p][k], aqk = a[q][k];
          a[p][k] = c * apk - s * aqk, a[q][k] = s * apk + c * aqk;
        }
        for (int k = 0; k < n; ++k) {
          const double vkp = v[k][p], vkq = v[k][q];
          v[k][p] = c * vkp - s * vkq, v[k][q] = s * vkp + c * vkq;
        }
      }
  }
}

constexpr double kDegrees = 180.0 / 3.14159265358979323846;

// A crack's fit: the angle (degrees) between the normal of its midpoints' line (2D) or plane (3D) and the vertical.
double angle_to_surface(int dimension, const PrincipalAxes& axes) {
  return std::acos(std::min(1.0, std::fabs(axes.minor[dimension - 1]))) * kDegrees;
}

}  // namespace

PrincipalAxes principal_axes(int dimension, const std::vector<Vec3>& points) {
  PrincipalAxes out;
  if (points.empty()) return out;
  Vec3 mean{};
  for (const Vec3& x : points) mean = mean + x;
  mean = (1.0 / static_cast<double>(points.size())) * mean;
  double a[3][3] = {}, v[3][3];
  for (const Vec3& x : points)
    for (int r = 0; r < dimension; ++r)
      for (int c = 0; c < dimension; ++c) a[r][c] += (x[r] - mean[r]) * (x[c] - mean[c]);
  jacobi_eigen(dimension, a, v);
  int big = 0, small = 0;
  for (int k = 1; k < dimension; ++k) {
    if (a[k][k] > a[big][big]) big = k;
    if (a[k][k] < a[small][small]) small = k;
  }
  if (big == small) small = (big + 1) % dimension;  // all variances equal (one point): any two axes
  for (int r = 0; r < dimension; ++r) out.major[r] = v[r][big], out.minor[r] = v[r][small];
  double lo = 0.0, hi = 0.0;
  for (std::size_t k = 0; k < points.size(); ++k) {
    const double s = dot(points[k] - mean, out.major);
    lo = k == 0 ? s : std::min(lo, s), hi = k == 0 ? s : std::max(hi, s);
  }
  out.extent = hi - lo;
  return out;
}

FrettingDamage measure_damage(int dimension, std::vector<DamageSite> sites, std::vector<DamageBond> bonds,
                              double surface, double near_surface, std::int64_t platelet_bonds) {
  FrettingDamage out;
  const int up = dimension - 1;
  std::sort(sites.begin(), sites.end(),
            [](const DamageSite& x, const DamageSite& y) { return x.global_id < y.global_id; });
  std::unordered_map<std::int64_t, std::size_t> index;
  for (std::size_t k = 0; k < sites.size(); ++k) index.emplace(sites[k].global_id, k);
  // The bonds between sites, as index pairs in a fixed order.
  struct Link {
    std::size_t a, b;
    bool alive;
  };
  std::vector<Link> links;
  for (const DamageBond& bond : bonds) {
    const auto ia = index.find(bond.a), ib = index.find(bond.b);
    if (ia == index.end() || ib == index.end()) continue;
    links.push_back({std::min(ia->second, ib->second), std::max(ia->second, ib->second), bond.alive});
  }
  std::sort(links.begin(), links.end(),
            [](const Link& x, const Link& y) { return x.a != y.a ? x.a < y.a : x.b < y.b; });
  const std::size_t n = sites.size();

  // Cracks: broken bonds whose midpoints lie within a bond length (the longest, 1 % over) of each other, as the
  // bonds round one lattice cell do (on a square or octahedral cell, opposite edges share no particle).
  std::vector<std::size_t> broken;
  std::vector<char> damaged(n, 0);
  double reach = 0.0;
  for (std::size_t k = 0; k < links.size(); ++k) {
    reach = std::max(reach, norm(sites[links[k].a].position - sites[links[k].b].position));
    if (!links[k].alive) broken.push_back(k), damaged[links[k].a] = damaged[links[k].b] = 1;
  }
  reach *= 1.01;
  std::vector<Vec3> midpoint(broken.size());
  for (std::size_t m = 0; m < broken.size(); ++m)
    midpoint[m] = 0.5 * (sites[links[broken[m]].a].position + sites[links[broken[m]].b].position);
  DisjointSets crack_sets(broken.size());
  {
    // Cells of side `reach`: a midpoint's partners are in its cell or the next ones.
    auto cell_of = [&](const Vec3& x, int d) { return static_cast<std::int64_t>(std::floor(x[d] / reach)); };
    std::map<std::array<std::int64_t, 3>, std::vector<std::size_t>> cells;
    for (std::size_t m = 0; m < broken.size(); ++m)
      cells[{cell_of(midpoint[m], 0), cell_of(midpoint[m], 1), cell_of(midpoint[m], 2)}].push_back(m);
    for (std::size_t m = 0; m < broken.size(); ++m) {
      const std::array<std::int64_t, 3> c{cell_of(midpoint[m], 0), cell_of(midpoint[m], 1), cell_of(midpoint[m], 2)};
      for (std::int64_t dx = -1; dx <= 1; ++dx)
        for (std::int64_t dy = -1; dy <= 1; ++dy)
          for (std::int64_t dz = -1; dz <= 1; ++dz) {
            const auto it = cells.find({c[0] + dx, c[1] + dy, c[2] + dz});
            if (it == cells.end()) continue;
            for (const std::size_t other : it->second)
              if (other > m && norm(midpoint[other] - midpoint[m]) <= reach) crack_sets.join(m, other);
          }
    }
  }
  std::vector<std::vector<Vec3>> members(broken.size());
  for (std::size_t m = 0; m < broken.size(); ++m) members[crack_sets.find(m)].push_back(midpoint[m]);
  for (std::vector<Vec3>& mids : members) {
    if (mids.size() < kMinCrackBonds) continue;
    CrackFigures crack;
    crack.bonds = mids.size();
    double lowest = mids[0][up];
    for (const Vec3& x : mids) lowest = std::min(lowest, x[up]);
    crack.depth = surface - lowest;
    const PrincipalAxes axes = principal_axes(dimension, mids);
    crack.length = axes.extent;
    crack.angle = angle_to_surface(dimension, axes);
    // The bend: the fits of the shallower and the deeper half (by the median midpoint's depth).
    std::vector<Vec3> by_depth = mids;
    std::stable_sort(by_depth.begin(), by_depth.end(), [up](const Vec3& x, const Vec3& y) { return x[up] > y[up]; });
    const std::size_t half = by_depth.size() / 2;
    const std::vector<Vec3> shallow(by_depth.begin(), by_depth.begin() + static_cast<std::ptrdiff_t>(half));
    const std::vector<Vec3> deep(by_depth.begin() + static_cast<std::ptrdiff_t>(half), by_depth.end());
    if (shallow.size() >= 2 && deep.size() >= 2) {
      const PrincipalAxes s = principal_axes(dimension, shallow), d = principal_axes(dimension, deep);
      // 2D: the angle between the halves' lines; 3D: between their planes (normals).
      const double c = dimension == 2 ? dot(s.major, d.major) : dot(s.minor, d.minor);
      crack.bend = std::acos(std::min(1.0, std::fabs(c))) * kDegrees;
    }
    out.cracks.push_back(crack);
  }
  std::stable_sort(out.cracks.begin(), out.cracks.end(),
                   [](const CrackFigures& x, const CrackFigures& y) { return x.length > y.length; });

  // The flat: components of the live bonds that are not ligaments, anchored ones (or the largest).
  DisjointSets solid(n), whole(n);
  for (const Link& l : links) {
    if (!l.alive) continue;
    whole.join(l.a, l.b);
    if (!(damaged[l.a] && damaged[l.b])) solid.join(l.a, l.b);
  }
  auto flat_of = [&](DisjointSets& sets) {
    std::vector<char> flat(n, 0);
    bool any_anchor = false;
    for (std::size_t k = 0; k < n; ++k)
      if (sites[k].anchored) flat[sets.find(k)] = 1, any_anchor = true;
    if (!any_anchor && n > 0) {
      std::vector<std::size_t> size(n, 0);
      for (std::size_t k = 0; k < n; ++k) ++size[sets.find(k)];
      const std::size_t largest =
          static_cast<std::size_t>(std::max_element(size.begin(), size.end()) - size.begin());  // first: smallest id
      flat[largest] = 1;
    }
    return flat;
  };
  const std::vector<char> whole_flat = flat_of(whole);
  for (std::size_t k = 0; k < n; ++k)
    if (!whole_flat[whole.find(k)]) {
      out.wear_volume += sites[k].volume;
      out.detached_particles.push_back(sites[k].global_id);
    }
  const std::vector<char> solid_flat = flat_of(solid);
  std::vector<char> in_flat(n, 0);
  for (std::size_t k = 0; k < n; ++k) in_flat[k] = solid_flat[solid.find(k)];
  // Pieces: the components off the flat, joined through the ligaments between them.
  DisjointSets pieces = solid;
  for (const Link& l : links)
    if (l.alive && !in_flat[l.a] && !in_flat[l.b]) pieces.join(l.a, l.b);
  std::vector<std::int64_t> holding(n, 0);
  for (const Link& l : links)
    if (l.alive && in_flat[l.a] != in_flat[l.b]) ++holding[pieces.find(in_flat[l.a] ? l.b : l.a)];
  std::vector<std::size_t> size(n, 0);
  std::vector<double> top(n, -1e300), volume(n, 0.0);
  for (std::size_t k = 0; k < n; ++k) {
    if (in_flat[k]) continue;
    const std::size_t r = pieces.find(k);
    ++size[r], volume[r] += sites[k].volume, top[r] = std::max(top[r], sites[k].position[up]);
  }
  std::vector<char> platelet(n, 0);
  for (std::size_t r = 0; r < n; ++r)
    if (size[r] >= kMinPlateletParticles && holding[r] < platelet_bonds && top[r] >= surface - near_surface) {
      platelet[r] = 1;
      ++out.platelets;
      out.platelet_volume += volume[r];
    }
  for (std::size_t k = 0; k < n; ++k)
    if (!in_flat[k] && platelet[pieces.find(k)]) out.platelet_particles.push_back(sites[k].global_id);
  return out;
}

namespace {
// A number as %.6g (the messages' times and frequencies).
std::string shortest(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.6g", v);
  return text;
}

}  // namespace

template <int D>
Fretting<D>::Fretting(const Scene& scene, const Simulation<D>& sim, std::int64_t steps, double dt) {
  if (!scene.fretting) return;
  enabled_ = true;
  spec_ = *scene.fretting;
  const RigidBoundaries<D>& rigid = sim.rigid();
  for (std::size_t b = 0; b < rigid.size(); ++b)
    if (rigid.is_indenter(b) && rigid.name(b) == spec_.indenter) pad_ = b;
  x0_ = rigid.surfaces()[pad_].point[0];
  const double end = spec_.start + static_cast<double>(spec_.cycles) / spec_.frequency;
  // observe() samples each step at its start time: the last sample is at (steps - 1) dt, and a cycle ends at the
  // first sample at or after its end time (to round-off).
  const double last_sample = static_cast<double>(steps - 1) * dt;
  if (end - 1e-9 / spec_.frequency > last_sample)
    throw InputError(scene.file + ": key 'fretting.cycles': " + std::to_string(spec_.cycles) + " cycles at " +
                     shortest(spec_.frequency) + " Hz from start = " + shortest(spec_.start) + " s end at t = " +
                     shortest(end) + " s, after the run's end (its last step starts at t = " + shortest(last_sample) +
                     " s, " + std::to_string(steps) + " steps); give fewer cycles or a longer run");
  const Particles<D>& p = sim.particles();
  double top = -1e300;
  double largest_radius = 0.0;
  for (std::size_t a = 0; a < p.n_owned; ++a)
    top = std::max(top, p.initial_position[a][D - 1]), largest_radius = std::max(largest_radius, p.radius[a]);
  surface_ = top;
  near_surface_ = 2.0 * largest_radius;
  for (const MaterialSpec& m : scene.materials) density_.push_back(m.density);
}

template <int D>
std::vector<std::string> Fretting<D>::cycle_columns() {
  return {"cycle",
          "time",
          "normal_load",
          "tangential_force_amplitude",
          "displacement_amplitude",
          "slip_amplitude",
          "dissipated_energy",
          "broken_bonds",
          "broken_in_cycle",
          "crack_depth",
          "cracks",
          "crack_length",
          "crack_angle",
          "crack_bend",
          "platelets",
          "platelet_volume",
          "wear_volume"};
}

template <int D>
std::vector<std::string> Fretting<D>::damage_columns() {
  return {"cycle", "kind", "x", "y", "z"};
}

template <int D>
FrettingDamage Fretting<D>::damage(const Simulation<D>& sim, const FrettingReductions& ranks, bool recorded,
                                   std::int64_t cycle_number) {
  const Particles<D>& p = sim.particles();
  const Bonds<D>& bonds = sim.bonds();
  const std::size_t local = p.position.size();
  std::vector<char> in_region(local, 1);
  if (spec_.damage_region)
    for (std::size_t a = 0; a < local; ++a) {
      Vec3 x{};
      for (int d = 0; d < D; ++d) x[d] = p.initial_position[a][d];
      in_region[a] = spec_.damage_region->contains(x) ? 1 : 0;
    }
  std::vector<char> anchored(local, 0);
  std::vector<double> bond_values;  // a, b, alive: each bond on the rank that owns its end of smaller id
  for (std::size_t k = 0; k < bonds.size(); ++k) {
    const auto i = static_cast<std::size_t>(bonds.i[k]), j = static_cast<std::size_t>(bonds.j[k]);
    if (in_region[i] != in_region[j]) {
      if (bonds.alive[k]) anchored[in_region[i] ? i : j] = 1;
      continue;
    }
    if (!in_region[i]) continue;
    const std::size_t low = p.global_id[i] < p.global_id[j] ? i : j;
    if (low >= p.n_owned) continue;
    bond_values.insert(bond_values.end(), {double(p.global_id[i]), double(p.global_id[j]), bonds.alive[k] ? 1.0 : 0.0});
  }
  std::vector<double> site_values;  // gid, x, y, z, volume, anchored
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    if (!in_region[a]) continue;
    const double density = p.material[a] < density_.size() ? density_[p.material[a]] : 0.0;
    Vec3 x{};
    for (int d = 0; d < D; ++d) x[d] = p.initial_position[a][d];
    site_values.insert(site_values.end(), {double(p.global_id[a]), x[0], x[1], x[2],
                                           density > 0.0 ? p.mass[a] / density : 0.0, anchored[a] ? 1.0 : 0.0});
  }
  const std::vector<double> all_sites = ranks.gather_to_root(site_values);
  const std::vector<double> all_bonds = ranks.gather_to_root(bond_values);
  std::vector<DamageSite> sites(all_sites.size() / 6);
  for (std::size_t k = 0; k < sites.size(); ++k) {
    const double* v = &all_sites[6 * k];
    sites[k].global_id = static_cast<std::int64_t>(v[0]);
    sites[k].position = Vec3{v[1], v[2], v[3]};
    sites[k].volume = v[4];
    sites[k].anchored = v[5] != 0.0;
  }
  std::vector<DamageBond> links(all_bonds.size() / 3);
  for (std::size_t k = 0; k < links.size(); ++k)
    links[k] = {static_cast<std::int64_t>(all_bonds[3 * k]), static_cast<std::int64_t>(all_bonds[3 * k + 1]),
                all_bonds[3 * k + 2] != 0.0};
  if (recorded && !sites.empty()) {
    std::unordered_map<std::int64_t, Vec3> where;
    for (const DamageSite& site : sites) where.emplace(site.global_id, site.position);
    std::vector<DamageBond> broken;
    for (const DamageBond& b : links)
      if (!b.alive) broken.push_back(b);
    std::sort(broken.begin(), broken.end(),
              [](const DamageBond& x, const DamageBond& y) { return x.a != y.a ? x.a < y.a : x.b < y.b; });
    for (const DamageBond& b : broken) {
      const Vec3 mid = 0.5 * (where[b.a] + where[b.b]);
      damage_rows_.push_back({double(cycle_number), 1.0, mid[0], mid[1], mid[2]});
    }
  }
  FrettingDamage figures =
      measure_damage(D, std::move(sites), std::move(links), surface_, near_surface_, spec_.platelet_bonds);
  if (recorded) {
    std::unordered_map<std::int64_t, Vec3> where;
    for (std::size_t k = 0; k + 5 < all_sites.size(); k += 6)
      where.emplace(static_cast<std::int64_t>(all_sites[k]),
                    Vec3{all_sites[k + 1], all_sites[k + 2], all_sites[k + 3]});
    for (const std::int64_t gid : figures.platelet_particles) {
      const Vec3 x = where[gid];
      damage_rows_.push_back({double(cycle_number), 2.0, x[0], x[1], x[2]});
    }
    for (const std::int64_t gid : figures.detached_particles) {
      const Vec3 x = where[gid];
      damage_rows_.push_back({double(cycle_number), 3.0, x[0], x[1], x[2]});
    }
  }
  return figures;
}

template <int D>
std::vector<std::string> Fretting<D>::loop_columns() {
  return {"cycle", "step", "time", "displacement", "tangential_force", "normal_load"};
}

template <int D>
void Fretting<D>::observe(const Simulation<D>& sim, const std::function<double(double)>& max_over_ranks) {
  observe(sim, FrettingReductions{max_over_ranks, [](const std::vector<double>& v) { return v; }});
}

template <int D>
void Fretting<D>::observe(const Simulation<D>& sim, const FrettingReductions& ranks) {
  if (!enabled_ || cycle_ >= spec_.cycles) return;
  const std::function<double(double)>& max_over_ranks = ranks.max_over_ranks;
  const std::int64_t step = sim.step_index() - 1;  // the step whose start state the forces are of
  const double t = static_cast<double>(step) * sim.dt();
  const RigidBoundaries<D>& rigid = sim.rigid();
  const double x = rigid.positions()[pad_][0] - x0_;
  const double q = -rigid.forces()[pad_][0];
  const double load = rigid.forces()[pad_][D - 1];
  const double period = 1.0 / spec_.frequency;
  if (t < spec_.start) {
    // The press: the last sample before the cycling opens the first cycle's first trapezoid.
    last_x_ = x, last_q_ = q, have_last_ = true;
    return;
  }
  if (have_last_) {
    work_ += 0.5 * (q + last_q_) * (x - last_x_);
    if (last_q_ < 0.0 && q >= 0.0) rising_zero_ = last_x_ + (x - last_x_) * (-last_q_ / (q - last_q_)), rose_ = true;
    if (last_q_ > 0.0 && q <= 0.0) falling_zero_ = last_x_ + (x - last_x_) * (last_q_ / (last_q_ - q)), fell_ = true;
  }
  if (samples_ == 0) q_min_ = q_max_ = q, x_min_ = x_max_ = x;
  q_min_ = std::min(q_min_, q), q_max_ = std::max(q_max_, q);
  x_min_ = std::min(x_min_, x), x_max_ = std::max(x_max_, x);
  load_sum_ += load;
  ++samples_;
  last_x_ = x, last_q_ = q, have_last_ = true;
  const std::int64_t cycle_number = cycle_ + 1;
  if (std::find(spec_.record_cycles.begin(), spec_.record_cycles.end(), cycle_number) != spec_.record_cycles.end() &&
      step % spec_.loop_every == 0)
    loop_rows_.push_back({double(cycle_number), double(step), t, x, q, load});
  // The cycle ends at the first sample at or after its end time (to round-off of the step times).
  const double cycle_end = spec_.start + static_cast<double>(cycle_number) * period;
  if (t < cycle_end - 1e-9 * period) return;
  if (!surface_known_)
    surface_ = max_over_ranks(surface_), near_surface_ = max_over_ranks(near_surface_), surface_known_ = true;
  const double broken = static_cast<double>(sim.total_bonds() - sim.live_bonds());
  double deepest = 0.0;
  const Bonds<D>& bonds = sim.bonds();
  const Particles<D>& p = sim.particles();
  for (std::size_t k = 0; k < bonds.size(); ++k) {
    if (bonds.alive[k]) continue;
    const double mid = 0.5 * (p.initial_position[static_cast<std::size_t>(bonds.i[k])][D - 1] +
                              p.initial_position[static_cast<std::size_t>(bonds.j[k])][D - 1]);
    deepest = std::max(deepest, surface_ - mid);
  }
  deepest = max_over_ranks(deepest);
  const double slip = rose_ && fell_ ? 0.5 * std::fabs(falling_zero_ - rising_zero_) : 0.0;
  const bool recorded =
      std::find(spec_.record_cycles.begin(), spec_.record_cycles.end(), cycle_number) != spec_.record_cycles.end();
  const FrettingDamage found = damage(sim, ranks, recorded, cycle_number);
  const CrackFigures longest = found.cracks.empty() ? CrackFigures{} : found.cracks.front();
  cycle_rows_.push_back({double(cycle_number), t, load_sum_ / double(samples_), 0.5 * (q_max_ - q_min_),
                         0.5 * (x_max_ - x_min_), slip, work_, broken, broken - broken_before_, deepest,
                         double(found.cracks.size()), longest.length, longest.angle, longest.bend,
                         double(found.platelets), found.platelet_volume, found.wear_volume});
  broken_before_ = broken;
  ++cycle_;
  // The next cycle starts at this sample.
  work_ = 0.0, load_sum_ = 0.0, samples_ = 0, rose_ = fell_ = false;
  q_min_ = q_max_ = q, x_min_ = x_max_ = x;
}

template class Fretting<2>;
template class Fretting<3>;

template std::vector<IndenterContact<2>> indenter_contacts(const Simulation<2>&, std::size_t);
template std::vector<IndenterContact<3>> indenter_contacts(const Simulation<3>&, std::size_t);

}  // namespace numfrac

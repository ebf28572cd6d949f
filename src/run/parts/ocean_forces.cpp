#include "run/parts/ocean_forces.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "run/parts/external_forces.hpp"
#include "run/parts/gravity_ramp.hpp"
#include "scene/raster_geometry.hpp"

namespace numfrac {

namespace {

// The nearest-neighbour directions of the lattice (unit, in the body frame of the builder's lattice).
template <int D>
std::vector<Vec<D>> lattice_directions(LatticeType type) {
  std::vector<Vec<D>> out;
  if constexpr (D == 2) {
    for (int k = 0; k < 6; ++k) {
      const double angle = k * std::numbers::pi / 3.0;
      out.push_back(Vec<2>{{std::cos(angle), std::sin(angle)}});
    }
  } else if (type == LatticeType::simple_cubic) {
    for (int axis = 0; axis < 3; ++axis)
      for (const double sign : {1.0, -1.0}) {
        Vec<3> d{};
        d[axis] = sign;
        out.push_back(d);
      }
  } else {
    const double s = 1.0 / std::sqrt(2.0);
    for (int a = 0; a < 3; ++a)
      for (int b = a + 1; b < 3; ++b)
        for (const double sa : {s, -s})
          for (const double sb : {s, -s}) {
            Vec<3> d{};
            d[a] = sa;
            d[b] = sb;
            out.push_back(d);
          }
  }
  return out;
}

inline Vec<2> to_space(double theta, const Vec<2>& v) {
  const double c = std::cos(theta), s = std::sin(theta);
  return Vec<2>{{c * v[0] - s * v[1], s * v[0] + c * v[1]}};
}
inline Vec<2> to_body(double theta, const Vec<2>& v) { return to_space(-theta, v); }
inline Vec<3> to_space(const Quat& q, const Vec<3>& v) { return rotate(q, v); }
inline Vec<3> to_body(const Quat& q, const Vec<3>& v) { return rotate_inverse(q, v); }

// The inverse of a D x D matrix (row-major) and its determinant (the inverse is left unset where det = 0).
template <int D>
double invert(const std::array<double, D * D>& t, std::array<double, D * D>& inverse) {
  if constexpr (D == 2) {
    const double det = t[0] * t[3] - t[1] * t[2];
    if (det != 0.0) inverse = {t[3] / det, -t[1] / det, -t[2] / det, t[0] / det};
    return det;
  } else {
    const double c00 = t[4] * t[8] - t[5] * t[7], c01 = t[5] * t[6] - t[3] * t[8], c02 = t[3] * t[7] - t[4] * t[6];
    const double det = t[0] * c00 + t[1] * c01 + t[2] * c02;
    if (det != 0.0)
      inverse = {c00 / det, (t[2] * t[7] - t[1] * t[8]) / det, (t[1] * t[5] - t[2] * t[4]) / det,
                 c01 / det, (t[0] * t[8] - t[2] * t[6]) / det, (t[2] * t[3] - t[0] * t[5]) / det,
                 c02 / det, (t[1] * t[6] - t[0] * t[7]) / det, (t[0] * t[4] - t[1] * t[3]) / det};
    return det;
  }
}

template <int D>
Vec<D> apply(const std::array<double, D * D>& m, const Vec<D>& v) {
  Vec<D> out{};
  for (int row = 0; row < D; ++row)
    for (int col = 0; col < D; ++col) out[row] += m[row * D + col] * v[col];
  return out;
}

// 3D positions for ShapeSpec::contains (z = 0 in 2D).
template <int D>
Vec3 as_vec3(const Vec<D>& x) {
  Vec3 out{};
  for (int k = 0; k < D; ++k) out[k] = x[k];
  return out;
}

template <int D>
SeaLevel sea_level_of(const OceanSpec& o) {
  return SeaLevel{o.sea_level, o.tide_amplitude, o.tide_period, o.tide_phase};
}

// Hydrostatic pressure on every wet patch of the surface: -p a n on the patch's particle.
template <int D>
class WaterPressureField final : public ForceField<D> {
 public:
  WaterPressureField(const Scene& scene, const BodySurface<D>& surface, const BedSurface* bed)
      : surface_(surface), bed_(bed), sea_(sea_level_of<D>(scene.ocean)), region_(scene.ocean.region) {
    law_.density = scene.ocean.density;
    law_.gravity = norm(scene.gravity);
  }
  const char* name() const override { return "water_pressure"; }
  void add(const Particles<D>& p, double t, std::vector<Vec<D>>& force) const override {
    const double z_w = sea_.at(t);
    const double h = surface_.spacing();
#pragma omp parallel for schedule(static)
    for (std::size_t a = 0; a < p.n_owned; ++a) {
      const bool packing = surface_.packing(a);
      // No patch centre lies more than h above the particle (a packing particle's force also takes its partners'
      // pressure).
      if (!packing && p.position[a][D - 1] - h > z_w) continue;
      const bool on_bed = bed_ && bed_->gap(p.position[a]) <= p.radius[a];
      const Vec<D> bed_normal = on_bed ? bed_->normal_at(p.position[a]) : Vec<D>{};
      if (packing) {
        // As for a patch: none on a particle whose patch faces the bed it touches, or outside the water's region.
        bool dry = region_ && !region_->contains(as_vec3(p.position[a]));
        if (on_bed)
          surface_.for_each_patch(a, [&](const Vec<D>& n, const Vec<D>&, double) { dry |= dot(n, bed_normal) < 0.0; });
        if (!dry)
          force[a] += surface_.packing_force(
              a, [&](std::size_t k) { return law_.on_patch(z_w, p.position[k][D - 1], p.radius[k]); },
              law_.downward_gradient(z_w, p.position[a][D - 1], p.radius[a]));
        continue;
      }
      Vec<D> f{};
      surface_.for_each_patch(a, [&](const Vec<D>& n, const Vec<D>& centre, double area) {
        // Grounded: no water between the bed and the patches of a particle on it that face the bed.
        if (on_bed && dot(n, bed_normal) < 0.0) return;
        if (region_ && !region_->contains(as_vec3(centre))) return;
        f -= (law_.on_patch(z_w, centre[D - 1], surface_.half_extent(a, n, area)) * area) * n;
      });
      force[a] += f;
    }
  }

 private:
  const BodySurface<D>& surface_;
  const BedSurface* bed_;
  SeaLevel sea_;
  HydrostaticPressure law_;
  std::optional<ShapeSpec> region_;
};

// Drag on every particle: water drag on its submerged share (of its height 2r below z_w, in the water's region),
// air drag on the rest.
template <int D>
class DragField final : public ForceField<D> {
 public:
  DragField(const Scene& scene) : sea_(sea_level_of<D>(scene.ocean)), region_(scene.ocean.region) {
    water_ = DragLaw{scene.ocean.density, scene.ocean.drag_coefficient, scene.ocean.drag_linear};
    air_ = DragLaw{scene.ocean.air_density, scene.ocean.air_drag_coefficient, 0.0};
    thickness_ = D == 2 ? scene.lattice.thickness : 0.0;
  }
  const char* name() const override { return "drag"; }
  void add(const Particles<D>& p, double t, std::vector<Vec<D>>& force) const override {
    const double z_w = sea_.at(t);
#pragma omp parallel for schedule(static)
    for (std::size_t a = 0; a < p.n_owned; ++a) {
      const double r = p.radius[a];
      const double area = D == 2 ? 2.0 * r * thickness_ : std::numbers::pi * r * r;
      double wet = std::clamp((z_w - (p.position[a][D - 1] - r)) / (2.0 * r), 0.0, 1.0);
      if (region_ && !region_->contains(as_vec3(p.position[a]))) wet = 0.0;
      const Vec<D>& v = p.velocity[a];
      Vec<D> f{};
      if (wet > 0.0) f += water_.force(wet * area, v);
      if (wet < 1.0 && air_.coefficient > 0.0) f += air_.force((1.0 - wet) * area, v);
      force[a] += f;
    }
  }

 private:
  SeaLevel sea_;
  std::optional<ShapeSpec> region_;
  DragLaw water_, air_;
  double thickness_ = 0.0;
};

// Viscous (linear or Weertman) basal friction on the particles that touch the bed (gap <= radius: where the bed's
// wall contact pushes them), on their patches that face the bed: -tau_b(|u|) a_b u/|u|, u the velocity along
// the bed, a_b = sum over those patches of a max(0, -n.n_bed).
// With a coefficient field (beta or C from a map raster), the law's coefficient is the field under the particle's
// current position (the bed's property: ice sliding on carries no friction with it); none where the field has
// no data or off the map.
inline void set_coefficient(LinearSliding& law, double value) { law.beta = value; }
inline void set_coefficient(WeertmanSliding& law, double value) { law.c = value; }

template <int D, class Law>
class BasalFrictionField final : public ForceField<D> {
 public:
  BasalFrictionField(const BodySurface<D>& surface, const BedSurface& bed, Law law,
                     const RasterColumns* columns = nullptr, std::size_t field = 0)
      : surface_(surface), bed_(bed), law_(law), columns_(columns), field_(field) {}
  const char* name() const override { return "basal_friction"; }
  void add(const Particles<D>& p, double, std::vector<Vec<D>>& force) const override {
#pragma omp parallel for schedule(static)
    for (std::size_t a = 0; a < p.n_owned; ++a) {
      if (bed_.gap(p.position[a]) > p.radius[a]) continue;
      const Vec<D> bed_normal = bed_.normal_at(p.position[a]);
      double basal_area = 0.0;
      surface_.for_each_patch(a, [&](const Vec<D>& n, const Vec<D>&, double area) {
        basal_area += area * std::max(0.0, -dot(n, bed_normal));
      });
      const Vec<D>& v = p.velocity[a];
      const Vec<D> u = v - dot(v, bed_normal) * bed_normal;
      const double speed = norm(u);
      if (!(speed > 0.0 && basal_area > 0.0)) continue;
      Law law = law_;
      if (columns_) set_coefficient(law, columns_->field_at(field_, as_vec3(p.position[a])).value_or(0.0));
      force[a] -= (law.stress(speed) * basal_area / speed) * u;
    }
  }
  // The integrator applies it implicitly: F = -c (I - n n^T) v(t + dt/2), c = (tau_b / u) a_b at the sliding
  // speed of v(t - dt/2) (the Weertman law's slope lagged by a step), stable at any beta.
  bool implicit_drag() const override { return true; }
  void drag(const Particles<D>& p, std::vector<double>& c, std::vector<Vec<D>>& n) const override {
    c.assign(p.n_owned, 0.0);
    n.assign(p.n_owned, Vec<D>{});
#pragma omp parallel for schedule(static)
    for (std::size_t a = 0; a < p.n_owned; ++a) {
      double gap = 0.0;
      Vec<D> bed_normal{};
      bed_.gap_and_normal(p.position[a], gap, bed_normal);
      if (gap > p.radius[a]) continue;
      double basal_area = 0.0;
      surface_.for_each_patch(a, [&](const Vec<D>& patch_normal, const Vec<D>&, double area) {
        basal_area += area * std::max(0.0, -dot(patch_normal, bed_normal));
      });
      if (!(basal_area > 0.0)) continue;
      Law law = law_;
      if (columns_) set_coefficient(law, columns_->field_at(field_, as_vec3(p.position[a])).value_or(0.0));
      const Vec<D>& v = p.velocity[a];
      c[a] = law.stress_over_speed(norm(v - dot(v, bed_normal) * bed_normal)) * basal_area;
      n[a] = bed_normal;
    }
  }

 private:
  const BodySurface<D>& surface_;
  const BedSurface& bed_;
  Law law_;
  const RasterColumns* columns_;  // null: the law's constant coefficient
  std::size_t field_ = 0;
};

// The fields keep the surface and the bed they read: the holder owns both.
template <int D>
struct OceanShared {
  std::unique_ptr<BodySurface<D>> surface;
  std::shared_ptr<const BedSurface> bed;
  std::shared_ptr<const RasterColumns> columns;  // the map fields a law reads (null: none)
};

// A field that also owns what it shares with the others (the last field made holds them).
template <int D>
class Owning final : public ForceField<D> {
 public:
  Owning(std::unique_ptr<ForceField<D>> field, std::shared_ptr<OceanShared<D>> shared)
      : field_(std::move(field)), shared_(std::move(shared)) {}
  const char* name() const override { return field_->name(); }
  void add(const Particles<D>& p, double t, std::vector<Vec<D>>& force) const override { field_->add(p, t, force); }
  bool implicit_drag() const override { return field_->implicit_drag(); }
  void drag(const Particles<D>& p, std::vector<double>& c, std::vector<Vec<D>>& n) const override {
    field_->drag(p, c, n);
  }

 private:
  std::unique_ptr<ForceField<D>> field_;
  std::shared_ptr<OceanShared<D>> shared_;
};

}  // namespace

template <int D>
BodySurface<D>::BodySurface(const Scene& scene, const Body<D>& body, const BondPass<D>& bonds, const Halo<D>* halo)
    : body_(body), bonds_(bonds) {
  thickness_ = D == 2 ? scene.lattice.thickness : 1.0;
  const std::size_t materials = scene.materials.size();
  packing_.assign(materials, 0);
  auto mark_packing = [&](const PackingSpec& packing, int first) {
    packing_[static_cast<std::size_t>(first)] = 1;
    for (const int m : packing.materials) packing_[static_cast<std::size_t>(m)] = 1;
  };
  if (scene.packing) mark_packing(*scene.packing, scene.lattice.material);
  for (const BodySpec& b : scene.bodies)
    if (b.packing) mark_packing(*b.packing, b.lattice.material);
  for (std::size_t m = 0; m < materials; ++m) {
    // The material's lattice: the scene's, or that of the body made of it (a material no body uses keeps the
    // scene's; it has no particles).
    const LatticeSpec* lattice = &scene.lattice;
    for (const BodySpec& b : scene.bodies)
      if (!b.packing && b.lattice.material == static_cast<int>(m)) lattice = &b.lattice;
    directions_.push_back(packing_[m] ? std::vector<Vec<D>>{} : lattice_directions<D>(lattice->type));
    spacing_of_.push_back(packing_[m] ? 0.0 : lattice->spacing);
    spacing_ = std::max(spacing_, spacing_of_.back());
    const double z = static_cast<double>(directions_.back().size());
    area_per_volume_.push_back(packing_[m] ? 0.0 : 2.0 * D / (z * lattice->spacing));
    inverse_density_.push_back(1.0 / scene.materials[m].density);
  }
  fabric_.assign(materials, {});
  if (std::find(packing_.begin(), packing_.end(), 1) == packing_.end()) return;
  // The packings' volumes and fabric tensors T = sum r r^T over their bonds (each bond on the rank that owns its
  // end i), at the built state, summed so that the bits do not depend on the ranks.
  const Particles<D>& p = body.particles;
  constexpr std::size_t kTerms = 1 + D * D;
  std::vector<std::vector<double>> terms(materials * kTerms);
  double largest_radius = 0.0;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    const std::size_t m = p.material[a];
    if (!packing_[m]) continue;
    terms[m * kTerms].push_back(p.mass[a] * inverse_density_[m]);
    largest_radius = std::max(largest_radius, p.radius[a]);
  }
  const Bonds<D>& b = body.bonds;
  for (std::size_t k = 0; k < b.size(); ++k) {
    const auto i = static_cast<std::size_t>(b.i[k]), j = static_cast<std::size_t>(b.j[k]);
    const std::size_t m = p.material[i];
    if (i >= p.n_owned || !packing_[m]) continue;
    const Vec<D> r = p.initial_position[j] - p.initial_position[i];
    for (int row = 0; row < D; ++row)
      for (int col = 0; col < D; ++col) terms[m * kTerms + 1 + row * D + col].push_back(r[row] * r[col]);
  }
  std::vector<double> sums;
  if (halo) halo->reproducible_sums(terms, sums);
  else reproducible_sums(terms, nullptr, sums);
  for (std::size_t m = 0; m < materials; ++m) {
    if (!packing_[m]) continue;
    // A packing patch spans its particle's height 2r; patches of particles more than this above z_w are dry.
    spacing_of_[m] = 2.0 * largest_radius;
    spacing_ = std::max(spacing_, spacing_of_[m]);
    const double volume = sums[m * kTerms];
    std::array<double, D * D> t{};
    for (std::size_t c = 0; c < D * D; ++c) t[c] = sums[m * kTerms + 1 + c];
    std::array<double, D * D> g{};
    if (!(invert<D>(t, g) > 0.0)) continue;  // a material without bonds: no patches
    for (double& v : g) v *= volume;
    fabric_[m] = g;
  }
}

template <int D>
template <class Pressure>
Vec<D> BodySurface<D>::packing_force(std::size_t a, Pressure&& pressure, double gradient) const {
  const Particles<D>& p = body_.particles;
  const Bonds<D>& b = body_.bonds;
  const BondAdjacency& adj = bonds_.adjacency();
  const std::uint16_t material = p.material[a];
  const double p_a = pressure(a);
  // In partner order (the same bits on any ranks). The two ends of a bond compute the same G_ab and p_a + p_b,
  // and r_ba = -r_ab exactly, so a bond's two pair forces cancel to the bit.
  Vec<D> pair{};
  for (std::size_t e = adj.offset[a]; e < adj.offset[a + 1]; ++e) {
    const auto k = static_cast<std::size_t>(adj.bond[e]);
    if (!b.alive[k]) continue;
    const std::size_t other = static_cast<std::size_t>(adj.is_end_j[e] ? b.i[k] : b.j[k]);
    const double p_b = pressure(other);
    if (p_a == 0.0 && p_b == 0.0) continue;
    const std::uint16_t other_material = p.material[other];
    const Vec<D> r = p.position[other] - p.position[a];
    if (other_material == material) {
      pair += (0.5 * (p_a + p_b)) * apply<D>(fabric_[material], r);
    } else {
      std::array<double, D * D> g{};
      for (std::size_t c = 0; c < D * D; ++c) g[c] = 0.5 * (fabric_[material][c] + fabric_[other_material][c]);
      pair += (0.5 * (p_a + p_b)) * apply<D>(g, r);
    }
  }
  pair[D - 1] += p.mass[a] * inverse_density_[material] * gradient;
  return pair;
}

template <int D>
double BodySurface<D>::patch_width(double area) const {
  return D == 2 ? area / thickness_ : std::sqrt(area);
}

template <int D>
double BodySurface<D>::half_extent(std::size_t a, const Vec<D>& n, double area) const {
  const Particles<D>& p = body_.particles;
  if (packing_[p.material[a]]) return p.radius[a];
  const double vertical = std::sqrt(std::max(0.0, 1.0 - n[D - 1] * n[D - 1]));
  return 0.5 * patch_width(area) * vertical;
}

template <int D>
template <class F>
void BodySurface<D>::for_each_patch(std::size_t a, F&& f) const {
  const Particles<D>& p = body_.particles;
  const Bonds<D>& b = body_.bonds;
  const BondAdjacency& adj = bonds_.adjacency();
  const std::uint16_t material = p.material[a];
  const std::vector<Vec<D>>& directions = directions_[material];
  const std::size_t first = adj.offset[a], end = adj.offset[a + 1];
  if (packing_[material]) {
    // One patch: A = -G sum_b (x_b - x_a) over the live bonds, in partner order (the same bits on any ranks).
    Vec<D> bond_sum{};
    for (std::size_t e = first; e < end; ++e) {
      const auto k = static_cast<std::size_t>(adj.bond[e]);
      if (!b.alive[k]) continue;
      const std::size_t other = static_cast<std::size_t>(adj.is_end_j[e] ? b.i[k] : b.j[k]);
      bond_sum += p.position[other] - p.position[a];
    }
    const std::array<double, D* D>& g = fabric_[material];
    Vec<D> area_vector{};
    for (int row = 0; row < D; ++row)
      for (int col = 0; col < D; ++col) area_vector[row] -= g[row * D + col] * bond_sum[col];
    const double area = norm(area_vector);
    if (area > 0.0) f((1.0 / area) * area_vector, p.position[a], area);
    return;
  }
  std::size_t live = 0;
  for (std::size_t e = first; e < end; ++e) live += b.alive[static_cast<std::size_t>(adj.bond[e])] ? 1 : 0;
  if (live >= directions.size()) return;
  // Which lattice directions have a live bond: each bond's direction in the particle's frame, matched to the
  // nearest lattice direction (neighbours are 60 or 90 degrees apart, a bond turns far less).
  std::uint32_t present = 0;
  for (std::size_t e = first; e < end; ++e) {
    const auto k = static_cast<std::size_t>(adj.bond[e]);
    if (!b.alive[k]) continue;
    const std::size_t self = static_cast<std::size_t>(adj.is_end_j[e] ? b.j[k] : b.i[k]);
    const std::size_t other = static_cast<std::size_t>(adj.is_end_j[e] ? b.i[k] : b.j[k]);
    const Vec<D> r = to_body(p.orientation[a], p.position[other] - p.position[self]);
    std::size_t best = 0;
    double best_dot = -2.0;
    for (std::size_t m = 0; m < directions.size(); ++m) {
      const double c = dot(r, directions[m]);
      if (c > best_dot) {
        best_dot = c;
        best = m;
      }
    }
    present |= std::uint32_t(1) << best;
  }
  const double area = area_per_volume_[material] * p.mass[a] * inverse_density_[material];
  const double h = spacing_of_[material];
  for (std::size_t m = 0; m < directions.size(); ++m) {
    if (present & (std::uint32_t(1) << m)) continue;
    const Vec<D> n = to_space(p.orientation[a], directions[m]);
    f(n, p.position[a] + (0.5 * h) * n, area);
  }
}

template <int D>
std::vector<std::unique_ptr<ForceField<D>>> make_ocean_fields(const Scene& scene, const Body<D>& body,
                                                              const BondPass<D>& bonds, const Halo<D>* halo) {
  std::vector<std::unique_ptr<ForceField<D>>> made;
  const bool pressure = scene.ocean.enabled && scene.ocean.pressure;
  const bool viscous_bed = scene.bed.enabled && scene.bed.law != BedSpec::Law::coulomb;
  if (!pressure && !(scene.ocean.enabled && scene.ocean.drag()) && !viscous_bed) return made;
  auto shared = std::make_shared<OceanShared<D>>();
  if (pressure || viscous_bed) shared->surface = std::make_unique<BodySurface<D>>(scene, body, bonds, halo);
  if (scene.bed.enabled)
    shared->bed = scene.bed.raster ? scene.bed.raster
                                   : std::make_shared<PlaneBed>(scene.bed.point, scene.bed.normal, scene.dimension);
  auto keep = [&](std::unique_ptr<ForceField<D>> field) {
    made.push_back(std::make_unique<Owning<D>>(std::move(field), shared));
  };
  if (pressure) keep(std::make_unique<WaterPressureField<D>>(scene, *shared->surface, shared->bed.get()));
  if (scene.ocean.enabled && scene.ocean.drag()) keep(std::make_unique<DragField<D>>(scene));
  shared->columns = scene.bed.coefficient_field ? scene.shape.columns : nullptr;
  const std::size_t field = scene.bed.coefficient_field.value_or(0);
  if (scene.bed.law == BedSpec::Law::linear && viscous_bed)
    keep(std::make_unique<BasalFrictionField<D, LinearSliding>>(
        *shared->surface, *shared->bed, LinearSliding{scene.bed.beta}, shared->columns.get(), field));
  else if (viscous_bed)
    keep(std::make_unique<BasalFrictionField<D, WeertmanSliding>>(
        *shared->surface, *shared->bed,
        WeertmanSliding{scene.bed.weertman_c, scene.bed.weertman_m, scene.bed.velocity_floor}, shared->columns.get(),
        field));
  return made;
}

template <int D>
ExternalForces<D>::ExternalForces(const Scene& scene, const Body<D>& body, const BondPass<D>& bonds,
                                  const Halo<D>* halo) {
  for (auto& field : make_ocean_fields<D>(scene, body, bonds, halo)) {
    // [gravity_ramp]: the sea's pressure, proportional to g, rises with it (run/parts/gravity_ramp.hpp).
    if (scene.gravity_ramp.enabled && std::string(field->name()) == "water_pressure")
      field = std::make_unique<RampedField<D>>(std::move(field), scene.gravity_ramp.time);
    add(std::move(field));
  }
  if (scene.gravity_ramp.enabled) {
    Vec<D> gravity{};
    for (int k = 0; k < D; ++k) gravity[k] = scene.gravity[k];
    add(std::make_unique<GravityRampField<D>>(gravity, scene.gravity_ramp.time));
  }
}

template class BodySurface<2>;
template class BodySurface<3>;
template class ExternalForces<2>;
template class ExternalForces<3>;
template std::vector<std::unique_ptr<ForceField<2>>> make_ocean_fields(const Scene&, const Body<2>&, const BondPass<2>&,
                                                                       const Halo<2>*);
template std::vector<std::unique_ptr<ForceField<3>>> make_ocean_fields(const Scene&, const Body<3>&, const BondPass<3>&,
                                                                       const Halo<3>*);

}  // namespace numfrac

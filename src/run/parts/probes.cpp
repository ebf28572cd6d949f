#include "run/parts/probes.hpp"

#include <cmath>
#include <limits>

#include "kernels/particle_stress.hpp"

namespace numfrac {
namespace {

const char* const kAxes[] = {"x", "y", "z"};

Vec3 as_vec3(const Vec2& v) { return Vec3{{v[0], v[1], 0.0}}; }
Vec3 as_vec3(const Vec3& v) { return v; }

}  // namespace

template <int D>
Probes<D>::Probes(const Scene& scene, const Body<D>& body) : probes_(scene.probes) {
  every_.reserve(probes_.size());
  for (const ProbeSpec& probe : probes_) every_.push_back(probe.every);
  for (const MaterialSpec& m : scene.materials) density_of_material_.push_back(m.density);
  volume_factor_ = body.packing && body.packing->packing_fraction > 0.0 ? 1.0 / body.packing->packing_fraction : 1.0;
  tolerance_ = 1e-9 * scene.lattice.spacing;
}

template <int D>
void Probes<D>::set_default_every(std::int64_t every) {
  for (std::size_t q = 0; q < probes_.size(); ++q)
    if (probes_[q].every <= 0) every_[q] = std::max<std::int64_t>(every, 1);
}

template <int D>
bool Probes<D>::due_any(std::int64_t step) const {
  for (const std::int64_t every : every_)
    if (every > 0 && step % every == 0) return true;
  return false;
}

// Per probe: particles, displacement (D), velocity (D), rotation (1 or 3), stress (D x D), plane force (D, with
// a plane).
template <int D>
std::size_t Probes<D>::values_per_probe(const ProbeSpec& probe) const {
  return 1 + 2 * D + (D == 2 ? 1 : 3) + D * D + (probe.has_plane ? D : 0);
}

template <int D>
std::vector<std::string> Probes<D>::columns() const {
  std::vector<std::string> names = {"step", "time"};
  for (const ProbeSpec& probe : probes_) {
    const std::string p = probe.name + ".";
    names.push_back(p + "particles");
    for (int c = 0; c < D; ++c) names.push_back(p + "displacement_" + kAxes[c]);
    for (int c = 0; c < D; ++c) names.push_back(p + "velocity_" + kAxes[c]);
    if constexpr (D == 2) names.push_back(p + "rotation");
    else
      for (int c = 0; c < 3; ++c) names.push_back(p + "rotation_" + kAxes[c]);
    for (int r = 0; r < D; ++r)
      for (int c = 0; c < D; ++c) names.push_back(p + "stress_" + kAxes[r] + kAxes[c]);
    if (probe.has_plane)
      for (int c = 0; c < D; ++c) names.push_back(p + "plane_force_" + kAxes[c]);
  }
  return names;
}

template <int D>
std::vector<std::vector<double>> Probes<D>::take_rows() {
  std::vector<std::vector<double>> rows;
  rows.swap(rows_);
  return rows;
}

template <int D>
void Probes<D>::measure(const Body<D>& body, const BondPass<D>& pass, const Halo<D>& halo, std::int64_t step,
                        double time) {
  const Particles<D>& p = body.particles;
  const Bonds<D>& b = body.bonds;
  // The bonds' loads at this state: the pass's, or a stored pass of its own where the pass keeps none.
  BondWork<D> own;
  const BondWork<D>* work = &pass.work();
  if (!pass.keeps_loads(body)) {
    evaluate_bonds(p, b, body.laws(), pass.type_ranges(), own, pass.options());
    work = &own;
  }
  std::vector<StressTensor<D>> stress;
  particle_stress(p, b, pass.adjacency(), *work, density_of_material_, stress, volume_factor_);

  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> row = {static_cast<double>(step), time};
  std::vector<std::uint8_t> inside(p.size());
  std::vector<std::vector<double>> terms;
  for (std::size_t q = 0; q < probes_.size(); ++q) {
    const ProbeSpec& probe = probes_[q];
    if (!(step == last_step_ || (every_[q] > 0 && step % every_[q] == 0))) {
      row.insert(row.end(), values_per_probe(probe), nan);
      continue;
    }
    // Membership by the initial position (the region names material points), for owned particles and ghosts.
    for (std::size_t a = 0; a < p.size(); ++a)
      inside[a] = probe.region.contains(as_vec3(p.initial_position[a]), tolerance_) ? 1 : 0;
    constexpr std::size_t kRotation = D == 2 ? 1 : 3;
    const std::size_t quantities = 2 * D + kRotation + D * D;
    terms.assign(quantities + D, {});
    std::int64_t count = 0;
    for (std::size_t a = 0; a < p.n_owned; ++a) {
      if (!inside[a]) continue;
      ++count;
      std::size_t t = 0;
      for (int c = 0; c < D; ++c) terms[t++].push_back(p.position[a][c] - p.initial_position[a][c]);
      for (int c = 0; c < D; ++c) terms[t++].push_back(p.velocity[a][c]);
      if constexpr (D == 2) {
        terms[t++].push_back(p.orientation[a]);
      } else {
        const Vec3 phi = rotation_vector(p.orientation[a]);
        for (int c = 0; c < 3; ++c) terms[t++].push_back(phi[c]);
      }
      for (int c = 0; c < D * D; ++c) terms[t++].push_back(stress[a][static_cast<std::size_t>(c)]);
    }
    // Bonds across the plane with an end in the region, each counted by the rank owning its end i: the force on
    // the end on the negative side (the side the normal points away from), so tension along the normal is
    // positive, as the traction sigma n is.
    if (probe.has_plane) {
      Vec<D> point{}, normal{};
      for (int c = 0; c < D; ++c) {
        point[c] = probe.plane_point[c];
        normal[c] = probe.plane_normal[c];
      }
      for (std::size_t k = 0; k < b.size(); ++k) {
        const auto i = static_cast<std::size_t>(b.i[k]), j = static_cast<std::size_t>(b.j[k]);
        if (i >= p.n_owned || !b.alive[k] || !(inside[i] || inside[j])) continue;
        const bool i_negative = dot(p.position[i] - point, normal) < 0.0;
        const bool j_negative = dot(p.position[j] - point, normal) < 0.0;
        if (i_negative == j_negative) continue;
        const Vec<D>& force_j = work->load[k].force_j;
        for (int c = 0; c < D; ++c) terms[quantities + c].push_back(j_negative ? force_j[c] : -force_j[c]);
      }
    }
    const std::int64_t total = halo.sum(count);
    row.push_back(static_cast<double>(total));
    const double mean = total > 0 ? 1.0 / static_cast<double>(total) : nan;
    // One batch of sums (two collectives) for the probe's quantities; the plane's (empty without one) with them.
    std::vector<double> sums;
    halo.reproducible_sums(terms, sums);
    for (std::size_t t = 0; t < quantities; ++t) row.push_back(sums[t] * mean);
    if (probe.has_plane)
      for (int c = 0; c < D; ++c) row.push_back(sums[quantities + static_cast<std::size_t>(c)]);
  }
  rows_.push_back(std::move(row));
}

template class Probes<2>;
template class Probes<3>;

}  // namespace numfrac

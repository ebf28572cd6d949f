#include "run/parts/freezing.hpp"

#include <Random123/philox.h>
#include <Random123/uniform.hpp>

#include <algorithm>
#include <cmath>
#include <string>
#include <tuple>
#include <type_traits>

#include "model/errors.hpp"
#include "physics/beam.hpp"

namespace numfrac {
namespace {

// Uniform in (0, 1], from the pair's two ids (lower first) and the step only: any thread draws the same number.
double freezing_draw(std::uint64_t seed, std::int64_t gid_lo, std::int64_t gid_hi, std::int64_t step) {
  constexpr std::uint64_t kFreezingStream = 0x667265657a696e67ULL;  // "freezing": apart from melting's draws
  r123::Philox4x64 philox;
  const r123::Philox4x64::ctr_type counter = {{static_cast<std::uint64_t>(gid_lo), static_cast<std::uint64_t>(gid_hi),
                                               static_cast<std::uint64_t>(step), kFreezingStream}};
  const r123::Philox4x64::key_type key = {{seed, 0}};
  return r123::u01<double>(philox(counter, key)[0]);
}

// The lowest-index bond (live or broken) of local particle a, or -1.
std::int64_t first_bond_of(const BondAdjacency& adjacency, std::size_t a) {
  std::int64_t first = -1;
  if (a + 1 >= adjacency.offset.size()) return first;
  for (std::size_t s = adjacency.offset[a]; s < adjacency.offset[a + 1]; ++s)
    if (first < 0 || adjacency.bond[s] < first) first = adjacency.bond[s];
  return first;
}

}  // namespace

template <int D>
Freezing<D>::Freezing(const Scene& scene, const Body<D>& body, const Halo<D>& halo) : set_up_bonds_(body.bonds.size()) {
  std::string first_freezing_material;
  for (const MaterialSpec& m : scene.materials) {
    Law law;
    if (m.freezing) {
      if (first_freezing_material.empty()) first_freezing_material = m.name;
      law.on = true;
      law.rate = m.freezing->rate;
      law.distance = m.freezing->distance;
      law.seed = m.freezing->seed;
      enabled_ = true;
    }
    law_of_material_.push_back(law);
  }
  if (enabled_ && halo.distributed())
    throw InputError(scene.file + ": key 'materials." + first_freezing_material +
                     ".freezing': freezing at a distance runs on one rank (run numfrac without "
                     "mpirun, or with one rank)");
}

template <int D>
double Freezing<D>::probability(std::size_t material, double dt) const {
  const Law& law = law_of_material_[material];
  return law.on ? -std::expm1(-law.rate * dt) : 0.0;
}

template <int D>
void Freezing<D>::find_freezing_pairs(const Body<D>& body, const BondAdjacency& adjacency, const ContactList<D>& list,
                                      std::int64_t step, double dt) {
  const Particles<D>& p = body.particles;
  const Bonds<D>& b = body.bonds;
  picked_.clear();
  const bool per_bond_arrays = !b.strength_factor.empty() || !body.bond_law.empty() || !body.bond_section.empty() ||
                               !body.bond_strength.empty() || !body.bond_temperature.empty();
  // Per material, this step's freezing probability (one expm1 per material, not per pair).
  std::vector<double> chance(law_of_material_.size());
  for (std::size_t m = 0; m < chance.size(); ++m) chance[m] = probability(m, dt);
  // Per pair of the list: 1 a candidate (within the distance, no live bond), 2 a candidate that freezes.
  std::vector<std::uint8_t> state(list.size(), 0);
#pragma omp parallel for schedule(static)
  for (std::size_t s = 0; s < list.size(); ++s) {
    const std::size_t a = list.i[s], c = list.j[s];  // gid(a) < gid(c)
    if (list.bond[s] >= 0 && b.alive[static_cast<std::size_t>(list.bond[s])]) continue;
    const Law& law = law_of_material_[p.material[a]];
    if (!law.on) continue;
    const double reach = law.distance * (p.radius[a] + p.radius[c]);
    const Vec<D> d = p.position[c] - p.position[a];
    if (!(dot(d, d) < reach * reach)) continue;
    state[s] = 1;
    if (freezing_draw(law.seed, p.global_id[a], p.global_id[c], step) <= chance[p.material[a]]) state[s] = 2;
  }
  candidates_ = 0;
  for (std::size_t s = 0; s < list.size(); ++s) {
    if (state[s] == 0) continue;
    ++candidates_;
    if (state[s] != 2) continue;
    const std::size_t a = list.i[s], c = list.j[s];
    std::int64_t like = first_bond_of(adjacency, a);
    if (like < 0) like = first_bond_of(adjacency, c);
    // Without a bond to copy, a body with per-bond laws has none to give the new bond.
    if (like < 0 && per_bond_arrays) continue;
    picked_.push_back({p.global_id[a], p.global_id[c], static_cast<std::int32_t>(a), static_cast<std::int32_t>(c), like,
                       norm(p.position[c] - p.position[a]),
                       make_bond_frame(p.position[a], p.position[c], p.orientation[a], p.orientation[c])});
  }
  // The new bonds' order (and so their indices) by global-id pair, whatever the list's order.
  std::sort(picked_.begin(), picked_.end(),
            [](const Picked& x, const Picked& y) { return std::tie(x.gid_i, x.gid_j) < std::tie(y.gid_i, y.gid_j); });
}

template <int D>
std::size_t Freezing<D>::create_picked(Body<D>& body) {
  Bonds<D>& b = body.bonds;
  for (const Picked& m : picked_) {
    const std::size_t k = b.size();
    // Every declared per-bond field grows by one: the copied bond's value (a new field joins by its declaration).
    auto grow = [&](auto& values, unsigned use) {
      using T = typename std::decay_t<decltype(values)>::value_type;
      if ((use & kFieldOptional) && values.size() != k) return;  // an optional field the body does not have
      const T value = m.like >= 0 ? values[static_cast<std::size_t>(m.like)] : T{};
      values.push_back(value);
    };
    Bonds<D>::List::for_each([&](const auto& field) { grow(b.*field.member, field.use); });
    std::apply([&](const auto&... field) { (grow(body.*field.member, field.use), ...); }, Body<D>::bond_fields());
    b.i[k] = m.i;
    b.j[k] = m.j;
    b.rest_length[k] = m.rest_length;
    b.frame_index[k] = b.share(m.frame);
    b.alive[k] = 1;
  }
  const std::size_t made = picked_.size();
  picked_.clear();
  if (b.frames.size() > 2 * b.size() + 4096) b.compact_frames();
  return made;
}

template class Freezing<2>;
template class Freezing<3>;

}  // namespace numfrac

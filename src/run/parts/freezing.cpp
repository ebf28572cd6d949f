#include "run/parts/freezing.hpp"

#include <Random123/philox.h>
#include <Random123/uniform.hpp>

#include <algorithm>
#include <cmath>
#include <string>
#include <tuple>
#include <type_traits>

#include "model/errors.hpp"
#include "partition/migration.hpp"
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
Freezing<D>::Freezing(const Scene& scene, const Body<D>& body, const Halo<D>& halo)
    : distributed_(halo.distributed()), set_up_bonds_(body.bonds.size()) {
  for (const MaterialSpec& m : scene.materials) {
    Law law;
    if (m.freezing) {
      law.on = true;
      law.rate = m.freezing->rate;
      law.distance = m.freezing->distance;
      law.seed = m.freezing->seed;
      enabled_ = true;
    }
    law_of_material_.push_back(law);
  }
  const bool per_bond_arrays = !body.bonds.strength_factor.empty() || !body.bond_law.empty() ||
                               !body.bond_section.empty() || !body.bond_strength.empty() ||
                               !body.bond_temperature.empty();
  per_bond_arrays_ = enabled_ && halo.any(per_bond_arrays);  // collective only where a material freezes
  if (const Domain<D>* domain = halo.domain()) set_up_bonds_ = static_cast<std::size_t>(domain->global_bonds);
}

template <int D>
std::size_t Freezing<D>::first_created(const Body<D>& body, const Halo<D>& halo) const {
  std::size_t first = 0;
  while (first < body.bonds.size() && halo.global_bond(first) < static_cast<std::int64_t>(set_up_bonds_)) ++first;
  return first;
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
    std::int64_t like = -1;
    if (!distributed_) {
      like = first_bond_of(adjacency, a);
      if (like < 0) like = first_bond_of(adjacency, c);
      // Without a bond to copy, a body with per-bond laws has none to give the new bond.
      if (like < 0 && per_bond_arrays_) continue;
    }
    picked_.push_back({p.global_id[a], p.global_id[c], static_cast<std::int32_t>(a), static_cast<std::int32_t>(c), like,
                       norm(p.position[c] - p.position[a]),
                       make_bond_frame(p.position[a], p.position[c], p.orientation[a], p.orientation[c])});
  }
  // The new bonds' order (and so their indices) by global-id pair, whatever the list's order.
  std::sort(picked_.begin(), picked_.end(),
            [](const Picked& x, const Picked& y) { return std::tie(x.gid_i, x.gid_j) < std::tie(y.gid_i, y.gid_j); });
}

template <int D>
std::size_t Freezing<D>::create_picked(Body<D>& body, const BondAdjacency& adjacency, Halo<D>& halo) {
  if (Domain<D>* domain = halo.domain()) return create_distributed(body, adjacency, *domain);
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

// Several ranks. Each rank offers, per picked pair and end it owns, the bond that end would have the new bond copy
// (its bond of lowest whole-body index, as one rank's lowest local index) as a migration record; every rank gets
// every offer, so all see the same pairs in the same (global-id pair) order and number the new bonds alike.
template <int D>
std::size_t Freezing<D>::create_distributed(Body<D>& body, const BondAdjacency& adjacency, Domain<D>& domain) {
  const Communicator& comm = domain.comm();
  const Particles<D>& p = body.particles;
  Bonds<D>& b = body.bonds;
  std::int64_t offers = 0;
  for (const Picked& m : picked_)
    offers += (static_cast<std::size_t>(m.i) < p.n_owned) + (static_cast<std::size_t>(m.j) < p.n_owned);
  if (comm.sum(offers) == 0) {
    picked_.clear();
    return 0;
  }
  const BondRecord<D> record(body, comm);
  constexpr std::size_t kHead = 4;  // gid_i, gid_j, end (0: i, 1: j), whether a bond to copy follows
  const std::size_t width = kHead + record.slots();
  auto lowest_bond_of = [&](std::size_t a) {
    std::int64_t best = -1;
    for (std::size_t s = adjacency.offset[a]; s < adjacency.offset[a + 1]; ++s) {
      const auto k = static_cast<std::size_t>(adjacency.bond[s]);
      if (best < 0 || domain.global_bond[k] < domain.global_bond[static_cast<std::size_t>(best)])
        best = static_cast<std::int64_t>(k);
    }
    return best;
  };
  std::vector<double> mine;
  for (const Picked& m : picked_)
    for (int end = 0; end < 2; ++end) {
      const auto a = static_cast<std::size_t>(end == 0 ? m.i : m.j);
      if (a >= p.n_owned) continue;
      const std::int64_t like = lowest_bond_of(a);
      const std::size_t at = mine.size();
      mine.resize(at + width, 0.0);
      mine[at] = static_cast<double>(m.gid_i);
      mine[at + 1] = static_cast<double>(m.gid_j);
      mine[at + 2] = end;
      mine[at + 3] = like >= 0 ? 1.0 : 0.0;
      if (like >= 0) record.pack(body, static_cast<std::size_t>(like), &mine[at + kHead]);
    }
  const std::vector<std::vector<double>> offered =
      comm.all_to_all(std::vector<std::vector<double>>(static_cast<std::size_t>(comm.size()), mine));
  std::vector<const double*> all;
  for (const std::vector<double>& from : offered)
    for (std::size_t q = 0; q + width <= from.size(); q += width) all.push_back(&from[q]);
  std::sort(all.begin(), all.end(),
            [](const double* x, const double* y) { return std::tie(x[0], x[1], x[2]) < std::tie(y[0], y[1], y[2]); });
  std::int64_t made = 0;
  for (std::size_t q = 0; q < all.size();) {
    std::size_t e = q;
    while (e < all.size() && all[e][0] == all[q][0] && all[e][1] == all[q][1]) ++e;
    // End i's bond if it has one, else end j's (the order of one rank's choice).
    const double* like = nullptr;
    for (std::size_t f = q; f < e && !like; ++f)
      if (all[f][3] != 0.0) like = all[f] + kHead;
    const auto gid_i = static_cast<std::int64_t>(all[q][0]), gid_j = static_cast<std::int64_t>(all[q][1]);
    q = e;
    if (!like && per_bond_arrays_) continue;
    const std::int64_t global = domain.global_bonds + made++;
    const auto it = std::lower_bound(picked_.begin(), picked_.end(), std::make_pair(gid_i, gid_j),
                                     [](const Picked& x, const std::pair<std::int64_t, std::int64_t>& v) {
                                       return std::tie(x.gid_i, x.gid_j) < std::tie(v.first, v.second);
                                     });
    if (it == picked_.end() || it->gid_i != gid_i || it->gid_j != gid_j || static_cast<std::size_t>(it->i) >= p.n_owned)
      continue;
    // The copied bond's fields (a body of that one bond), or every field's default.
    Body<D> source;
    if (like) record.unpack(source, like, [](std::int64_t) { return std::int32_t{0}; });
    const std::size_t k = b.size();
    auto grow = [&](auto& values, const auto& from, unsigned use) {
      using T = typename std::decay_t<decltype(values)>::value_type;
      if ((use & kFieldOptional) && from.empty()) return;  // an optional field no rank has
      values.push_back(from.empty() ? T{} : from[0]);
    };
    std::apply([&](const auto&... field) { (grow(b.*field.member, source.bonds.*field.member, field.use), ...); },
               Bonds<D>::fields());
    std::apply([&](const auto&... field) { (grow(body.*field.member, source.*field.member, field.use), ...); },
               Body<D>::bond_fields());
    b.i[k] = it->i;
    b.j[k] = it->j;
    b.rest_length[k] = it->rest_length;
    b.frame_index[k] = b.share(it->frame);
    b.alive[k] = 1;
    domain.global_bond.push_back(global);
  }
  domain.global_bonds += made;
  picked_.clear();
  return static_cast<std::size_t>(made);
}

template class Freezing<2>;
template class Freezing<3>;

}  // namespace numfrac

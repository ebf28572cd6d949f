#include "run/parts/fracture.hpp"

#include <algorithm>

#include "run/parts/bond_release.hpp"

namespace numfrac {

template <int D>
Fracture<D>::Fracture(const Scene& scene, const Body<D>& body)
    : enabled_(body_has_strengths(body)), criterion_(scene.fracture.criterion) {
  for (const MaterialSpec& m : scene.materials) {
    density_of_material_.push_back(m.density);
    particle_strength_of_material_.push_back(m.tensile_strength ? BondStrength{*m.tensile_strength, *m.shear_strength}
                                                                : BondStrength{});
  }
}

template <int D>
void Fracture<D>::find_breaking_bonds(const Body<D>& body, const BondPass<D>& pass, Halo<D>& halo, std::int64_t step,
                                      double time) {
  if (criterion_ == FractureSpec::Criterion::particle) find_by_particle(body, pass, halo, step, time);
  else find_by_bond(body, pass, halo, step, time);
  keep_breaking_loads(body, pass);
}

template <int D>
void Fracture<D>::find_by_bond(const Body<D>& body, const BondPass<D>& pass, const Halo<D>& halo, std::int64_t step,
                               double time) {
  const Particles<D>& p = body.particles;
  const Bonds<D>& b = body.bonds;
  const std::vector<double>& failure = pass.work().failure;
  // The bond pass computed each bond's measure; the bonds at or beyond it, in bond order (no per-bond flags).
  breaking_.clear();
  for (std::size_t k = 0; k < b.size(); ++k) {
    if (!(failure[k] >= 1.0)) continue;
    if (!books_bond_here(body, k)) {
      breaking_.push_back(k);  // the rank owning end i records the event
      continue;
    }
    const Vec<D> d = p.position[b.j[k]] - p.position[b.i[k]];
    record_break(body, halo, k, bond_stress(pass.load(body, k), (1.0 / norm(d)) * d, body.section_of(k)),
                 body.strength_of(k), step, time);
  }
}

template <int D>
const std::vector<StressTensor<D>>& Fracture<D>::particle_stresses(const Body<D>& body, const BondPass<D>& pass) {
  const double volume_factor =
      body.packing && body.packing->packing_fraction > 0.0 ? 1.0 / body.packing->packing_fraction : 1.0;
  if (pass.keeps_loads(body)) {
    particle_stress(body.particles, body.bonds, pass.adjacency(), pass.work(), density_of_material_, particle_stress_,
                    volume_factor);
  } else {
    // A pass that keeps no loads: a stored pass for this call only (the particle criterion, which would need it
    // every step, is refused with such passes by the scene reader).
    BondWork<D> stored;
    evaluate_bonds(body.particles, body.bonds, body.laws(), pass.type_ranges(), stored, pass.options());
    particle_stress(body.particles, body.bonds, pass.adjacency(), stored, density_of_material_, particle_stress_,
                    volume_factor);
  }
  return particle_stress_;
}

template <int D>
void Fracture<D>::find_by_particle(const Body<D>& body, const BondPass<D>& pass, Halo<D>& halo, std::int64_t step,
                                   double time) {
  const Particles<D>& p = body.particles;
  const BondAdjacency& adjacency = pass.adjacency();
  const std::vector<double>& failure = pass.work().failure;
  particle_stresses(body, pass);
  particle_pick_.assign(p.n_owned, -1);
  // A failing particle gives up the bond that is nearest its own failure (the largest bond measure).
#pragma omp parallel for schedule(static)
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    const double factor = body.particle_strength_factor.empty() ? 1.0 : body.particle_strength_factor[a];
    const BondStrength& strength = particle_strength_of_material_[p.material[a]];
    if (!strength.breakable() || failure_measure(invariant_stress<D>(particle_stress_[a]), strength, factor) < 1.0)
      continue;
    double worst = -1.0;
    for (std::size_t e = adjacency.offset[a]; e < adjacency.offset[a + 1]; ++e) {
      const auto k = static_cast<std::size_t>(adjacency.bond[e]);
      if (!body.bonds.alive[k]) continue;
      const double m = failure[k];
      if (m > worst) {
        worst = m;
        particle_pick_[a] = static_cast<std::int64_t>(k);
      }
    }
  }
  // On several ranks a bond to a ghost breaks when either end picks it: each owner tells its ghosts the
  // global id of the partner it gives up (-1: none).
  const Bonds<D>& b = body.bonds;
  // A periodic body's bond to an image slot joins its end i to the image's origin (model/periodic.hpp).
  const std::vector<std::int32_t> origin = image_origins(p, body.images);
  auto end_of = [&](std::int32_t end) {
    return static_cast<std::size_t>(origin.empty() ? end : origin[static_cast<std::size_t>(end)]);
  };
  auto other_end = [&](std::size_t k, std::size_t a) { return end_of(b.i[k]) == a ? end_of(b.j[k]) : end_of(b.i[k]); };
  auto bond_between = [&](std::size_t q, std::size_t a) -> std::int64_t {
    if (origin.empty()) return find_bond(adjacency, b, q, a);
    for (std::size_t e = adjacency.offset[q]; e < adjacency.offset[q + 1]; ++e) {
      const auto k = static_cast<std::size_t>(adjacency.bond[e]);
      if (other_end(k, q) == a) return static_cast<std::int64_t>(k);
    }
    return -1;
  };
  std::vector<double> partner_picked;
  if (halo.distributed()) {
    std::vector<double> mine(p.n_owned, -1.0);
    for (std::size_t a = 0; a < p.n_owned; ++a)
      if (particle_pick_[a] >= 0)
        mine[a] = static_cast<double>(p.global_id[other_end(static_cast<std::size_t>(particle_pick_[a]), a)]);
    partner_picked = halo.share_with_ghosts(p, std::move(mine));
  }
  // In particle order, each bond once (both its ends may pick it): deterministic events. The end with the
  // lower global id records the event, with its stress (as one rank, looping in global-id order, does).
  breaking_.clear();
  breaks_now_.assign(b.size(), 0);
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    if (particle_pick_[a] < 0) continue;
    const auto k = static_cast<std::size_t>(particle_pick_[a]);
    if (breaks_now_[k]) continue;
    breaks_now_[k] = 1;
    const auto q = static_cast<std::size_t>(other_end(k, a));
    const bool q_picked = q < p.n_owned ? particle_pick_[q] == static_cast<std::int64_t>(k)
                                        : partner_picked[q] == static_cast<double>(p.global_id[a]);
    if (q_picked && p.global_id[q] < p.global_id[a]) {
      breaking_.push_back(k);  // the other end's rank records it
      continue;
    }
    record_break(body, halo, k, invariant_stress<D>(particle_stress_[a]), particle_strength_of_material_[p.material[a]],
                 step, time, p.global_id[a]);
  }
  if (!halo.distributed()) return;
  // Bonds that only their ghost end gives up: broken here too, recorded by the ghost's owner.
  for (std::size_t q = p.n_owned; q < p.size(); ++q) {
    if (partner_picked[q] < 0.0) continue;
    const auto gid = static_cast<std::int64_t>(partner_picked[q]);
    const auto owned_end = p.global_id.begin() + static_cast<std::ptrdiff_t>(p.n_owned);
    const auto it = std::lower_bound(p.global_id.begin(), owned_end, gid);
    if (it == owned_end || *it != gid) continue;  // not bonded here
    const std::int64_t k = bond_between(q, static_cast<std::size_t>(it - p.global_id.begin()));
    if (k < 0 || breaks_now_[static_cast<std::size_t>(k)]) continue;
    breaks_now_[static_cast<std::size_t>(k)] = 1;
    breaking_.push_back(static_cast<std::size_t>(k));
  }
}

template <int D>
void Fracture<D>::record_break(const Body<D>& body, const Halo<D>& halo, std::size_t k, const BondStress& stress,
                               const BondStrength& strength, std::int64_t step, double time, std::int64_t order) {
  const Particles<D>& p = body.particles;
  const Bonds<D>& b = body.bonds;
  breaking_.push_back(k);
  BreakEvent event;
  event.step = step;
  event.time = time;
  event.gid_i = b.gid_i(p, k);
  event.gid_j = b.gid_j(p, k);
  event.bond = halo.global_bond(k);
  event.order = order >= 0 ? order : event.bond;
  for (int c = 0; c < D; ++c) event.position[c] = 0.5 * (p.position[b.i[k]][c] + p.position[b.j[k]][c]);
  event.tensile = tensile_mode(stress, strength);
  event.normal_stress = stress.normal;
  event.shear_stress = stress.shear;
  events_.push_back(event);
}

template <int D>
void Fracture<D>::keep_breaking_loads(const Body<D>& body, const BondPass<D>& pass) {
  breaking_load_.clear();
  breaking_energy_.clear();
  if (pass.keeps_loads(body)) return;
  for (const std::size_t k : breaking_) {
    double energy = 0.0;
    breaking_load_.push_back(pass.load_and_energy(body, k, energy));
    breaking_energy_.push_back(energy);
  }
}

template <int D>
void Fracture<D>::break_picked(Body<D>& body, const BondPass<D>& pass) {
  for (std::size_t n = 0; n < breaking_.size(); ++n)
    break_bond(body, pass, breaking_[n], n < breaking_load_.size() ? &breaking_load_[n] : nullptr,
               n < breaking_energy_.size() ? &breaking_energy_[n] : nullptr);
  breaking_.clear();
  breaking_load_.clear();
  breaking_energy_.clear();
}

template <int D>
void Fracture<D>::break_bond(Body<D>& body, const BondPass<D>& pass, std::size_t k, const BondLoad<D>* last_load,
                             const double* last_energy) {
  Bonds<D>& b = body.bonds;
  if (!b.alive[k]) return;
  const Particles<D>& p = body.particles;
  const auto i = b.i[k], j = b.j[k];
  // After a step: booked by book_pending_breaks before the next force evaluation.
  if (last_load && last_energy) {
    pending_breaks_.push_back({k, *last_load, *last_energy});
  } else if (pass.keeps_energies(body)) {
    pending_breaks_.push_back({k, last_load ? *last_load : pass.load(body, k), pass.work().energy[k]});
  } else if (pass.loads_mode() != BondLoads::stored && pass.has_run()) {
    // Neither loads nor energies kept: both from the current positions.
    double energy = 0.0;
    const BondLoad<D> load = pass.load_and_energy(body, k, energy);
    pending_breaks_.push_back({k, load, energy});
  } else if (books_bond_here(body, k)) {
    broken_energy_ += body.with_law_of(k, [&](const auto& law) {
      return law
          .evaluate(p.position[i], p.position[j], p.orientation[i], p.orientation[j], b.frame_of(k), b.rest_length[k])
          .energy;
    });
  }
  b.alive[k] = 0;
  ++bond_breaks_;
}

template <int D>
void Fracture<D>::book_pending_breaks(const Body<D>& body, double dt) {
  // Each bond is booked on the rank that owns its end i (run/parts/bond_release.hpp).
  for (const PendingBreak& pb : pending_breaks_)
    if (books_bond_here(body, pb.bond)) broken_energy_ += released_bond_energy(body, pb.bond, pb.load, pb.energy, dt);
  pending_breaks_.clear();
}

template class Fracture<2>;
template class Fracture<3>;

}  // namespace numfrac

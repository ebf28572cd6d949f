#include "run/parts/contacts.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <stdexcept>

#include "model/errors.hpp"
#include "partition/reproducible_sum.hpp"

namespace numfrac {

template <int D>
Contacts<D>::Contacts(const Scene& scene, const Body<D>& body, const Halo<D>& halo) {
  const ContactSpec& spec = scene.contacts;
  enabled_ = spec.enabled;
  if (!enabled_) return;
  const MaterialSpec& material = scene.materials[scene.lattice.material];
  law_.model = spec.model;
  if (spec.model == ContactModel::linear) {
    if (spec.stiffness) {
      law_.stiffness = *spec.stiffness;
    } else {
      if (body.bond_types.empty() || body.bonds.size() == 0)
        throw InputError(scene.file +
                         ": key 'contacts.stiffness': the default is the bonds' k_n, and this body has "
                         "no bonds; give the stiffness in N/m");
      if (body.bond_law.empty()) {
        law_.stiffness = body.bond_types[0].beam.k_n;
      } else {
        // Bonds differ: their mean k_n, a reproducible sum (a distributed set-up gives the same bits; it
        // passes the whole body's mean in as contacts.stiffness).
        if (halo.distributed())
          throw std::logic_error(
              "Contacts: a distributed body with per-bond laws needs contacts.stiffness from the whole body");
        std::vector<double> k_n;
        for (const Beam& b : body.bond_law) k_n.push_back(b.k_n);
        law_.stiffness = reproducible_sum_local(k_n) / static_cast<double>(body.bond_law.size());
      }
    }
    law_.wall_stiffness = law_.stiffness;
  } else {
    const double plane_strain = material.young / (1.0 - material.poisson * material.poisson);
    law_.stiffness = 0.5 * plane_strain;  // two equal spheres: 1/E* = 2 (1 - nu^2) / E
    law_.wall_stiffness = plane_strain;   // a rigid wall
  }
  law_.damping_ratio = damping_ratio_for_restitution(spec.restitution);
  law_.friction = spec.friction;
  law_.rolling_friction = spec.rolling_friction;
  law_.broken_bonds_touch_at_rest_length = spec.broken_bonds_touch_at_rest_length;
  law_.tangential_ratio =
      spec.tangential_ratio ? *spec.tangential_ratio : 2.0 * (1.0 - material.poisson) / (2.0 - material.poisson);
  skin_ = spec.skin * body.length_scale;
  rigid_history_.resize(scene.walls.size() + scene.indenters.size());
  rigid_out_.resize(rigid_history_.size());
  for (std::size_t a = 0; a < body.particles.size(); ++a) max_radius_ = std::max(max_radius_, body.particles.radius[a]);
  max_radius_ = halo.max(max_radius_);
}

template <int D>
void Contacts<D>::evaluate(Body<D>& body, BondAdjacency& adjacency, std::int64_t bond_breaks, Halo<D>& halo,
                           PhaseTimers& timers, const std::vector<RigidSurface<D>>& rigid, double dt) {
  Particles<D>& p = body.particles;
  // A periodic body: pairs and indenters reach across the cell's faces (docs/models/periodic.md).
  const PeriodicCell* cell = body.cell.any() ? &body.cell : nullptr;
  bool stale = contact_list_stale(p, list_, p.n_owned, cell);
  if (halo.distributed()) {
    ScopedPhase timer(timers, Phase::reduce);
    stale = halo.any(stale);
  }
  if (stale) {
    if (Domain<D>* domain = halo.domain()) {
      // Every pair that can touch before the next rebuild is closer than the two largest radii plus the skin.
      domain->rebuild_contact_ghosts(p, 2.0 * max_radius_ + skin_, cell);
      // Contact ghosts have no bonds: the adjacency only grows by empty lists.
      adjacency.offset.resize(p.size() + 1, adjacency.offset.back());
    }
    if (cell) periodic_ = periodic_contacts(p, *cell, body.images);
    build_contact_list(p, adjacency, body.bonds, skin_, list_, p.n_owned, cell ? &periodic_ : nullptr);
  }
  const PeriodicContacts<D>* periodic = cell ? &periodic_ : nullptr;
  sums_ = evaluate_contacts(p, body.bonds, bond_breaks, law_, dt, list_, work_, p.n_owned, periodic);
  if (list_.size() == 0 && rigid.empty()) {
    // Nothing can touch (an intact solid's list is empty): no per-particle contact loads are held, 48 bytes
    // a particle in 3D. The integrator and the boundaries read an empty gather as the zero loads the gather
    // would have written, with the same bits.
    work_.force = {};
    work_.torque = {};
  } else {
    gather_contact_forces(list_, p.n_owned, work_);
  }
  std::optional<CellFrame<D>> frame;
  if (cell && !rigid.empty()) frame.emplace(*cell, 0.0);
  for (std::size_t w = 0; w < rigid.size(); ++w) {
    rigid_out_[w] =
        add_rigid_contacts(p, law_, dt, rigid[w], rigid_history_[w], work_, sums_, frame ? &*frame : nullptr);
    largest_overlap_ratio_ = std::max(largest_overlap_ratio_, rigid_out_[w].max_overlap_ratio);
  }
  // Only the Hertz bound assumes an overlap (the linear spring's stiffness does not depend on it).
  if (law_.model == ContactModel::hertz)
    largest_overlap_ratio_ = std::max(largest_overlap_ratio_, max_pair_overlap_ratio(p, list_, periodic));
}

template <int D>
double Contacts<D>::bytes() const {
  const ContactList<D>& l = list_;
  auto bytes = [](const auto& v) { return static_cast<double>(v.size() * sizeof(v[0])); };
  return bytes(l.i) + bytes(l.j) + bytes(l.bond) + bytes(l.history) + bytes(l.touching) + bytes(l.gid_i) +
         bytes(l.gid_j) + bytes(l.offset) + bytes(l.pair) + bytes(l.is_end_j) + bytes(l.bond_seen_broken) +
         bytes(l.position_at_build) + bytes(work_.result) + bytes(work_.force) + bytes(work_.torque);
}

template <int D>
double Contacts<D>::stiffest_omega2(const Particles<D>& p) const {
  double worst = 0.0;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    double k = law_.wall_stiffness;
    if (law_.model == ContactModel::hertz) k = 2.0 * k * std::sqrt(p.radius[a] * 0.05 * p.radius[a]);
    const double rotational = 1.0 + p.mass[a] * p.radius[a] * p.radius[a] / p.inertia[a];
    const double rolling =
        2.25 * law_.rolling_friction * law_.rolling_friction * p.mass[a] * p.radius[a] * p.radius[a] / p.inertia[a];
    worst = std::max(worst, 2.0 * D * k * std::max({1.0, law_.tangential_ratio * rotational, rolling}) / p.mass[a]);
  }
  return worst;
}

template <int D>
std::size_t Contacts<D>::travelling_values() const {
  return rigid_history_.size() * (sizeof(ContactState<D>) / sizeof(double));
}

template <int D>
std::vector<double> Contacts<D>::pack_travelling(const Particles<D>& p) {
  std::vector<double> values;
  values.reserve(p.n_owned * travelling_values());
  for (std::vector<ContactState<D>>& history : rigid_history_) history.resize(p.n_owned);
  for (std::size_t a = 0; a < p.n_owned; ++a)
    for (const std::vector<ContactState<D>>& history : rigid_history_) migration_detail::put(values, history[a]);
  return values;
}

template <int D>
std::vector<ContactSpring<D>> Contacts<D>::touching_springs(const Particles<D>& p) const {
  std::vector<ContactSpring<D>> springs;
  if (list_.i.empty() && !list_.gid_i.empty()) {
    // The springs a migration carried over, not yet rebuilt into a list (a second migration, or a checkpoint, before
    // the next step): those whose end i is owned here, as a list would give them.
    std::vector<std::int64_t> owned(p.global_id.begin(), p.global_id.begin() + static_cast<std::ptrdiff_t>(p.n_owned));
    std::sort(owned.begin(), owned.end());
    for (std::size_t s = 0; s < list_.gid_i.size(); ++s)
      if (list_.touching[s] && std::binary_search(owned.begin(), owned.end(), list_.gid_i[s]))
        springs.push_back({list_.gid_i[s], list_.gid_j[s], list_.history[s], list_.touching[s]});
    return springs;
  }
  for (std::size_t s = 0; s < list_.size(); ++s)
    if (list_.touching[s] && list_.i[s] < p.n_owned)
      springs.push_back({p.global_id[list_.i[s]], p.global_id[list_.j[s]], list_.history[s], list_.touching[s]});
  return springs;
}

template <int D>
void Contacts<D>::unpack_travelling(const Particles<D>& p, const std::vector<double>& values,
                                    const std::vector<ContactSpring<D>>& springs) {
  for (std::vector<ContactState<D>>& history : rigid_history_) history.assign(p.n_owned, ContactState<D>{});
  const double* in = values.data();
  for (std::size_t a = 0; a < p.n_owned; ++a)
    for (std::vector<ContactState<D>>& history : rigid_history_)
      history[a] = migration_detail::take<ContactState<D>>(in);
  // The list is rebuilt at the next step (with new contact ghosts); it carries these springs over.
  ContactList<D> carried;
  carried.skin = list_.skin;
  carried.builds = list_.builds;
  for (const ContactSpring<D>& spring : springs) {
    carried.gid_i.push_back(spring.gid_i);
    carried.gid_j.push_back(spring.gid_j);
    carried.history.push_back(spring.history);
    carried.touching.push_back(spring.touching);
  }
  list_ = std::move(carried);
  work_.list_build = -1;
}

template class Contacts<2>;
template class Contacts<3>;

}  // namespace numfrac

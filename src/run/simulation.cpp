#include "run/simulation.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>
#include <tuple>

#include "integrate/stability.hpp"
#include "kernels/bond_stream.hpp"
#include "kernels/particle_stress.hpp"
#include "partition/decomposition.hpp"
#include "partition/migration.hpp"
#include "partition/reproducible_sum.hpp"
#include "model/hash_random.hpp"

namespace numfrac {

double EnergyLedger::relative_imbalance() const {
  const double scale = std::max({std::fabs(kinetic()) + std::fabs(elastic), std::fabs(damping_dissipated),
                                 std::fabs(external_work), std::fabs(contact_work), std::fabs(broken_bonds),
                                 std::fabs(initial_total), energy_floor});
  return scale > 0.0 ? std::fabs(imbalance()) / scale : 0.0;
}

template <int D>
Simulation<D>::Simulation(const Scene& scene, Body<D> body) : scene_(scene), body_(std::move(body)) {
  initialise();
}

template <int D>
Simulation<D>::Simulation(const Scene& scene, Body<D> part, std::unique_ptr<Domain<D>> domain)
    : scene_(scene), body_(std::move(part)), domain_(std::move(domain)) {
  initialise();
}

template <int D>
void Simulation<D>::build_local_structures() {
  adjacency_.build(body_.particles, body_.bonds);
  type_ranges_ = bond_type_ranges(body_.bonds);
  // Distributed: each type range splits where its bonds start reaching a ghost (distribute_body and migrate
  // ordered them so).
  interior_ranges_.clear();
  boundary_ranges_.clear();
  const std::size_t n_owned = body_.particles.n_owned;
  for (const BondTypeRange& r : type_ranges_) {
    std::size_t split = r.begin;
    while (split < r.end && static_cast<std::size_t>(body_.bonds.i[split]) < n_owned &&
           static_cast<std::size_t>(body_.bonds.j[split]) < n_owned)
      ++split;
    for (std::size_t k = split; k < r.end; ++k)
      if (domain_ && static_cast<std::size_t>(body_.bonds.i[k]) < n_owned && static_cast<std::size_t>(body_.bonds.j[k]) < n_owned)
        throw std::logic_error("Simulation: interior bonds after boundary bonds in a type range");
    interior_ranges_.push_back({r.type, r.begin, split});
    boundary_ranges_.push_back({r.type, split, r.end});
  }
}

template <int D>
void Simulation<D>::assign_motion_rules() {
  const Particles<D>& p = body_.particles;
  motion_rule_.assign(p.size(), kFreeParticle);
  // A particle in several groups: fixed wins over a prescribed velocity; the first such group counts.
  std::uint8_t index = 0;
  for (int pass = 0; pass < 2; ++pass) {
    const auto wanted = pass == 0 ? GroupSpec::Kind::fixed : GroupSpec::Kind::velocity;
    for (std::size_t g = 0; g < scene_.groups.size(); ++g) {
      if (scene_.groups[g].kind != wanted) continue;
      for (std::size_t a = 0; a < p.size(); ++a)
        if ((p.group_bits[a] >> g & 1u) && motion_rule_[a] == kFreeParticle) motion_rule_[a] = index;
      ++index;
    }
  }
}

template <int D>
void Simulation<D>::initialise() {
  build_local_structures();
  for (std::size_t a = 0; a < body_.particles.size(); ++a) max_radius_ = std::max(max_radius_, body_.particles.radius[a]);
  if (domain_) max_radius_ = domain_->comm().max(max_radius_);
  bond_loads_ = scene_.bonding.loads;
  for (const BondType& t : body_.bond_types) fracture_enabled_ = fracture_enabled_ || t.strength.breakable();
  for (const BondStrength& s : body_.bond_strength) fracture_enabled_ = fracture_enabled_ || s.breakable();
  for (const MaterialSpec& m : scene_.materials) {
    damping_of_material_.push_back(m.damping);
    density_of_material_.push_back(m.density);
  }
  for (const MaterialSpec& m : scene_.materials)
    particle_strength_of_material_.push_back(m.tensile_strength ? BondStrength{*m.tensile_strength, *m.shear_strength}
                                                                : BondStrength{});

  for (int pass = 0; pass < 2; ++pass) {
    const auto wanted = pass == 0 ? GroupSpec::Kind::fixed : GroupSpec::Kind::velocity;
    for (std::size_t g = 0; g < scene_.groups.size(); ++g)
      if (scene_.groups[g].kind == wanted) prescribed_group_.push_back(g);
  }
  assign_motion_rules();
  prescribed_velocity_.resize(prescribed_group_.size());
  for (std::size_t k = 0; k < body_.bonds.size(); ++k) {
    if (!counts_here(k)) continue;
    const double strain_length = 1e-9 * body_.bonds.rest_length[k];
    const double k_n = body_.stiffness_of(k).axial;
    ledger_.energy_floor += 0.5 * k_n * strain_length * strain_length;
  }
  if (domain_) ledger_.energy_floor = domain_->comm().sum(ledger_.energy_floor);
  for (std::size_t g = 0; g < scene_.groups.size(); ++g) {
    const GroupSpec& spec = scene_.groups[g];
    if (spec.kind != GroupSpec::Kind::force) continue;
    AppliedForce<D> f;
    f.group_bit = 1u << g;
    for (int k = 0; k < D; ++k) f.per_particle[k] = spec.force[k] / static_cast<double>(body_.group_size[g]);
    applied_.push_back(f);
  }
  Particles<D>& q = body_.particles;
  for (std::size_t g = 0; g < scene_.groups.size(); ++g) {
    const GroupSpec& spec = scene_.groups[g];
    if (spec.kind != GroupSpec::Kind::initial_velocity) continue;
    for (std::size_t a = 0; a < q.size(); ++a)
      if ((q.group_bits[a] >> g & 1u) && motion_rule_[a] == kFreeParticle)
        for (int c = 0; c < D; ++c)
          q.velocity[a][c] = spec.initial_velocity[c] +
                             spec.initial_strain_rate[c] * (q.position[a][c] - spec.strain_rate_origin[c]);
  }
  setup_contacts();
}

template <int D>
void Simulation<D>::setup_contacts() {
  const ContactSpec& spec = scene_.contacts;
  contacts_enabled_ = spec.enabled;
  if (!contacts_enabled_) return;
  const MaterialSpec& material = scene_.materials[scene_.lattice.material];
  ContactLaw& law = contact_law_;
  law.model = spec.model;
  if (spec.model == ContactModel::linear) {
    if (spec.stiffness) {
      law.stiffness = *spec.stiffness;
    } else {
      if (body_.bond_types.empty() || body_.bonds.size() == 0)
        throw InputError(scene_.file + ": key 'contacts.stiffness': the default is the bonds' k_n, and this body has "
                                       "no bonds; give the stiffness in N/m");
      if (body_.bond_law.empty()) {
        law.stiffness = body_.bond_types[0].beam.k_n;
      } else {
        // Bonds differ: their mean k_n, a reproducible sum (a distributed set-up gives the same bits; it
        // passes the whole body's mean in as contacts.stiffness).
        if (domain_)
          throw std::logic_error("Simulation: a distributed body with per-bond laws needs contacts.stiffness from the whole body");
        std::vector<double> k_n;
        for (const Beam& b : body_.bond_law) k_n.push_back(b.k_n);
        law.stiffness = reproducible_sum_local(k_n) / static_cast<double>(body_.bond_law.size());
      }
    }
    law.wall_stiffness = law.stiffness;
  } else {
    const double plane_strain = material.young / (1.0 - material.poisson * material.poisson);
    law.stiffness = 0.5 * plane_strain;  // two equal spheres: 1/E* = 2 (1 - nu^2) / E
    law.wall_stiffness = plane_strain;   // a rigid wall
  }
  law.damping_ratio = damping_ratio_for_restitution(spec.restitution);
  law.friction = spec.friction;
  law.rolling_friction = spec.rolling_friction;
  law.tangential_ratio =
      spec.tangential_ratio ? *spec.tangential_ratio : 2.0 * (1.0 - material.poisson) / (2.0 - material.poisson);
  contact_skin_ = spec.skin * body_.length_scale;
  for (const WallSpec& w : scene_.walls) {
    Wall<D> wall;
    for (int c = 0; c < D; ++c) {
      wall.point[c] = w.point[c];
      wall.normal[c] = w.normal[c];
      wall.velocity[c] = w.velocity[c];
    }
    wall.friction = w.friction;
    walls_.push_back(wall);
  }
  wall_force_.assign(walls_.size(), Vec<D>{});
}

template <int D>
void Simulation<D>::rebuild_contact_ghosts() {
  Particles<D>& p = body_.particles;
  // Every pair that can touch before the next rebuild is closer than the two largest radii plus the skin.
  domain_->rebuild_contact_ghosts(p, 2.0 * max_radius_ + contact_skin_);
  // Contact ghosts have no bonds: the adjacency only grows by empty lists.
  adjacency_.offset.resize(p.size() + 1, adjacency_.offset.back());
  motion_rule_.resize(p.size(), kFreeParticle);
}

template <int D>
void Simulation<D>::compute_contact_forces() {
  const Particles<D>& p = body_.particles;
  bool stale = contact_list_stale(p, contact_list_, p.n_owned);
  if (domain_) {
    ScopedPhase timer(timers_, Phase::reduce);
    stale = domain_->comm().max(stale ? 1.0 : 0.0) > 0.0;
  }
  if (stale) {
    if (domain_) rebuild_contact_ghosts();
    build_contact_list(p, adjacency_, body_.bonds, contact_skin_, contact_list_, p.n_owned);
  }
  contact_sums_ = evaluate_contacts(p, body_.bonds, bond_breaks_, contact_law_, dt_, contact_list_, contact_work_,
                                    p.n_owned);
  gather_contact_forces(contact_list_, p.n_owned, contact_work_);
  for (std::size_t w = 0; w < walls_.size(); ++w)
    wall_force_[w] = add_wall_contacts(p, contact_law_, time(), dt_, walls_[w], contact_work_, contact_sums_);
}

template <int D>
double Simulation<D>::contact_bytes() const {
  const ContactList<D>& l = contact_list_;
  auto bytes = [](const auto& v) { return static_cast<double>(v.size() * sizeof(v[0])); };
  return bytes(l.i) + bytes(l.j) + bytes(l.bond) + bytes(l.history) + bytes(l.touching) + bytes(l.gid_i) +
         bytes(l.gid_j) + bytes(l.offset) + bytes(l.pair) + bytes(l.is_end_j) + bytes(l.bond_seen_broken) +
         bytes(l.position_at_build) +
         bytes(contact_work_.result) + bytes(contact_work_.force) + bytes(contact_work_.torque);
}

template <int D>
std::size_t Simulation<D>::live_bonds() const {
  std::int64_t live = 0;
  for (std::size_t k = 0; k < body_.bonds.size(); ++k) live += body_.bonds.alive[k] && counts_here(k);
  return static_cast<std::size_t>(domain_ ? domain_->comm().sum(live) : live);
}

template <int D>
std::size_t Simulation<D>::total_bonds() const {
  return domain_ ? static_cast<std::size_t>(domain_->global_bonds) : body_.bonds.size();
}

template <int D>
std::size_t Simulation<D>::total_particles() const {
  return domain_ ? static_cast<std::size_t>(domain_->global_particles) : body_.particles.n_owned;
}

template <int D>
void Simulation<D>::book_pending_breaks() {
  // The leapfrog ledger counts a force's work over the step as the trapezoid 1/2 (F_n + F_n+1) . dx, and a
  // broken bond's F_n+1 is zero, so of the energy U_n it held, 1/2 F_n . dx went into motion and the rest is
  // what the break releases (this keeps the ledger exact through a break). It needs both ends' v(t + dt/2):
  // booked once the ghosts carry it, each bond on the rank that owns its end i.
  const Particles<D>& p = body_.particles;
  for (const PendingBreak& pb : pending_breaks_) {
    if (!counts_here(pb.bond)) continue;
    const auto i = body_.bonds.i[pb.bond], j = body_.bonds.j[pb.bond];
    const BondLoad<D>& r = pb.load;
    const double power = dot(r.force_j, p.velocity[j] - p.velocity[i]) + angular_dot(r.torque_i, p.angular_velocity[i]) +
                         angular_dot(r.torque_j, p.angular_velocity[j]);
    broken_energy_ += pb.energy - 0.5 * dt_ * power;
  }
  pending_breaks_.clear();
}

template <int D>
BondPassOptions Simulation<D>::bond_pass_options() const {
  BondPassOptions options;
  options.failure = fracture_enabled_;
  return options;
}

template <int D>
double Simulation<D>::bond_pass_buffer_bytes() const {
  if (bond_loads_ != BondLoads::streamed) return 0.0;
  return static_cast<double>(omp_get_max_threads()) *
         static_cast<double>(stream_window(body_.bonds, adjacency_, 0, body_.particles.n_owned) *
                             stream_bytes_per_ring_entry<D>());
}

template <int D>
BondLoad<D> Simulation<D>::bond_load(std::size_t k) const {
  if (work_.load.size() == body_.bonds.size()) return work_.load[k];
  return bond_load_of(body_.particles, body_.bonds, body_.laws(), k, bond_pass_options());
}

template <int D>
void Simulation<D>::evaluate_bond_block(const BondTypeRange& block) {
  BondPassOptions options = bond_pass_options();
  options.threaded = false;
  evaluate_bonds(body_.particles, body_.bonds, body_.laws(), {block}, work_, options);
}

template <int D>
double Simulation<D>::compute_bond_forces(bool need_energy) {
  Particles<D>& p = body_.particles;
  bond_pass_done_ = true;
  if (bond_loads_ != BondLoads::stored) {
    // Every owned particle sums its bonds in the pass, ghosts included, so the ghosts are awaited first (no
    // overlap of the halo with interior bonds in these modes).
    // No per-bond energy either: the steps that measure the ledger evaluate the bonds' energies once more.
    if (domain_ && domain_->update_pending()) timers_[Phase::halo] += domain_->finish_update(p);
    BondPassOptions options = bond_pass_options();
    options.energy = false;
    evaluate_bond_forces_streamed(p, body_.bonds, adjacency_, body_.laws(), type_ranges_, p.n_owned, work_, options);
    book_pending_breaks();
    return need_energy ? bond_energy_sum(p, body_.bonds, body_.laws(), p.n_owned, options) : 0.0;
  } else if (domain_ && domain_->update_pending()) {
    // Tasks of kBondBlock bonds. The main thread queues the blocks whose bonds have both ends owned (no
    // ghost needed), waits for the ghost messages (only it calls MPI) while the other threads run those
    // tasks, then queues the blocks that reach a ghost. Results are per bond, so the order tasks run in does
    // not matter. Tasks see everything through pointers: a reference would be copied into each task.
    constexpr std::size_t kBondBlock = 4096;
    work_.resize(body_.bonds.size(), fracture_enabled_);
    Simulation<D>* self = this;
    double waited = 0.0;
    auto queue = [self](const std::vector<BondTypeRange>& ranges) {
      for (const BondTypeRange& r : ranges)
        for (std::size_t begin = r.begin; begin < r.end; begin += kBondBlock) {
          const BondTypeRange block{r.type, begin, std::min(r.end, begin + kBondBlock)};
#pragma omp task firstprivate(block, self)
          self->evaluate_bond_block(block);
        }
    };
#pragma omp parallel
#pragma omp master
    {
      queue(interior_ranges_);
      waited = domain_->finish_update(p);
      queue(boundary_ranges_);
#pragma omp taskwait
    }
    // The main thread's wait; with more than one thread the interior blocks run on the others meanwhile.
    timers_[Phase::halo] += waited;
  } else {
    evaluate_bonds(p, body_.bonds, body_.laws(), type_ranges_, work_, bond_pass_options());
  }
  book_pending_breaks();
  gather_bond_forces(p, adjacency_, work_, p.n_owned);
  if (!need_energy) return 0.0;
  const Bonds<D>& b = body_.bonds;
  return deterministic_sum<1>(work_.energy.size(), [&](std::size_t k, std::array<double, 1>& acc) {
    if (static_cast<std::size_t>(b.i[k]) < p.n_owned) acc[0] += work_.energy[k];
  })[0];
}

template <int D>
void Simulation<D>::find_breaking_bonds() {
  if (scene_.fracture.criterion == FractureSpec::Criterion::particle) {
    find_breaking_bonds_by_particle();
    keep_breaking_loads();
    return;
  }
  const Particles<D>& p = body_.particles;
  const Bonds<D>& b = body_.bonds;
  breaks_now_.assign(b.size(), 0);
  // Every criterion sees the state of this step; the breaks are applied together after the step. The bond
  // pass computed each bond's measure.
#pragma omp parallel for schedule(static)
  for (std::size_t k = 0; k < b.size(); ++k) {
    if (work_.failure[k] >= 1.0) breaks_now_[k] = 1;
  }
  breaking_.clear();
  for (std::size_t k = 0; k < b.size(); ++k) {
    if (!breaks_now_[k]) continue;
    if (!counts_here(k)) {
      breaking_.push_back(k);  // the rank owning end i records the event
      continue;
    }
    const Vec<D> d = p.position[b.j[k]] - p.position[b.i[k]];
    record_break(k, bond_stress(bond_load(k), (1.0 / norm(d)) * d, body_.section_of(k)), body_.strength_of(k));
  }
  keep_breaking_loads();
}

template <int D>
double Simulation<D>::bond_failure_measure(std::size_t k) const {
  return work_.failure[k];
}

template <int D>
const std::vector<StressTensor<D>>& Simulation<D>::compute_particle_stresses() {
  const double volume_factor =
      body_.packing && body_.packing->packing_fraction > 0.0 ? 1.0 / body_.packing->packing_fraction : 1.0;
  if (work_.load.size() == body_.bonds.size()) {
    particle_stress(body_.particles, body_.bonds, adjacency_, work_, density_of_material_, particle_stress_, volume_factor);
  } else {
    // bonding.loads = "streamed" keeps no loads: a stored pass for this call only (the particle criterion,
    // which would need it every step, is refused with that mode by the scene reader).
    BondWork<D> stored;
    evaluate_bonds(body_.particles, body_.bonds, body_.laws(), type_ranges_, stored, bond_pass_options());
    particle_stress(body_.particles, body_.bonds, adjacency_, stored, density_of_material_, particle_stress_, volume_factor);
  }
  return particle_stress_;
}

template <int D>
void Simulation<D>::find_breaking_bonds_by_particle() {
  const Particles<D>& p = body_.particles;
  compute_particle_stresses();
  particle_pick_.assign(p.n_owned, -1);
  // A failing particle gives up the bond that is nearest its own failure (the largest bond measure).
#pragma omp parallel for schedule(static)
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    const double factor = body_.particle_strength_factor.empty() ? 1.0 : body_.particle_strength_factor[a];
    const BondStrength& strength = particle_strength_of_material_[p.material[a]];
    if (!strength.breakable() || failure_measure(invariant_stress<D>(particle_stress_[a]), strength, factor) < 1.0) continue;
    double worst = -1.0;
    for (std::size_t e = adjacency_.offset[a]; e < adjacency_.offset[a + 1]; ++e) {
      const auto k = static_cast<std::size_t>(adjacency_.bond[e]);
      if (!body_.bonds.alive[k]) continue;
      const double m = bond_failure_measure(k);
      if (m > worst) {
        worst = m;
        particle_pick_[a] = static_cast<std::int64_t>(k);
      }
    }
  }
  // On several ranks a bond to a ghost breaks when either end picks it: each owner tells its ghosts the
  // global id of the partner it gives up (-1: none).
  const Bonds<D>& b = body_.bonds;
  auto other_end = [&](std::size_t k, std::size_t a) { return static_cast<std::size_t>(b.i[k]) == a ? b.j[k] : b.i[k]; };
  std::vector<double> partner_picked;
  if (domain_) {
    std::vector<double> mine(p.n_owned, -1.0);
    for (std::size_t a = 0; a < p.n_owned; ++a)
      if (particle_pick_[a] >= 0)
        mine[a] = static_cast<double>(p.global_id[other_end(static_cast<std::size_t>(particle_pick_[a]), a)]);
    partner_picked = domain_->share_with_ghosts(p, std::move(mine));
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
    record_break(k, invariant_stress<D>(particle_stress_[a]), particle_strength_of_material_[p.material[a]],
                 p.global_id[a]);
  }
  if (!domain_) return;
  // Bonds that only their ghost end gives up: broken here too, recorded by the ghost's owner.
  for (std::size_t q = p.n_owned; q < p.size(); ++q) {
    if (partner_picked[q] < 0.0) continue;
    const auto gid = static_cast<std::int64_t>(partner_picked[q]);
    const auto it = std::lower_bound(p.global_id.begin(), p.global_id.begin() + static_cast<std::ptrdiff_t>(p.n_owned), gid);
    if (it == p.global_id.begin() + static_cast<std::ptrdiff_t>(p.n_owned) || *it != gid) continue;  // not bonded here
    const std::int64_t k = find_bond(adjacency_, b, q, static_cast<std::size_t>(it - p.global_id.begin()));
    if (k < 0 || breaks_now_[static_cast<std::size_t>(k)]) continue;
    breaks_now_[static_cast<std::size_t>(k)] = 1;
    breaking_.push_back(static_cast<std::size_t>(k));
  }
}

template <int D>
void Simulation<D>::record_break(std::size_t k, const BondStress& stress, const BondStrength& strength,
                                 std::int64_t order) {
  const Particles<D>& p = body_.particles;
  const Bonds<D>& b = body_.bonds;
  breaking_.push_back(k);
  BreakEvent event;
  event.step = step_;
  event.time = time();
  event.gid_i = b.gid_i(body_.particles, k);
  event.gid_j = b.gid_j(body_.particles, k);
  event.bond = domain_ ? domain_->global_bond[k] : static_cast<std::int64_t>(k);
  event.order = order >= 0 ? order : event.bond;
  for (int c = 0; c < D; ++c) event.position[c] = 0.5 * (p.position[b.i[k]][c] + p.position[b.j[k]][c]);
  event.tensile = tensile_mode(stress, strength);
  event.normal_stress = stress.normal;
  event.shear_stress = stress.shear;
  events_.push_back(event);
}

template <int D>
void Simulation<D>::keep_breaking_loads() {
  breaking_load_.clear();
  breaking_energy_.clear();
  if (work_.load.size() == body_.bonds.size()) return;
  for (const std::size_t k : breaking_) {
    double energy = 0.0;
    breaking_load_.push_back(bond_load_of(body_.particles, body_.bonds, body_.laws(), k, bond_pass_options(), &energy));
    breaking_energy_.push_back(energy);
  }
}

template <int D>
void Simulation<D>::break_bond(std::size_t k, const BondLoad<D>* last_load, const double* last_energy) {
  Bonds<D>& b = body_.bonds;
  if (!b.alive[k]) return;
  const Particles<D>& p = body_.particles;
  const auto i = b.i[k], j = b.j[k];
  // After a step: booked by book_pending_breaks before the next force evaluation.
  if (last_load && last_energy) {
    pending_breaks_.push_back({k, *last_load, *last_energy});
  } else if (work_.energy.size() == b.size()) {
    pending_breaks_.push_back({k, last_load ? *last_load : bond_load(k), work_.energy[k]});
  } else if (bond_loads_ != BondLoads::stored && bond_pass_done_) {
    // Neither loads nor energies kept: both from the current positions.
    double energy = 0.0;
    const BondLoad<D> load = bond_load_of(p, b, body_.laws(), k, bond_pass_options(), &energy);
    pending_breaks_.push_back({k, load, energy});
  } else if (counts_here(k)) {
    broken_energy_ += body_.with_law_of(k, [&](const auto& law) {
      return law.evaluate(p.position[i], p.position[j], p.orientation[i], p.orientation[j], b.frame_of(k), b.rest_length[k])
          .energy;
    });
  }
  b.alive[k] = 0;
  ++bond_breaks_;
}

template <int D>
void Simulation<D>::update_prescribed_velocities(double t_mid) {
  for (std::size_t k = 0; k < prescribed_group_.size(); ++k) {
    const GroupSpec& g = scene_.groups[prescribed_group_[k]];
    Vec<D> v{};
    if (g.kind == GroupSpec::Kind::velocity) {
      const double wave = std::sin(2.0 * M_PI * g.frequency * t_mid + g.phase);
      for (int c = 0; c < D; ++c) v[c] = g.velocity[c] + g.velocity_amplitude[c] * wave;
    }
    prescribed_velocity_[k] = v;
  }
}

template <int D>
void Simulation<D>::set_dt(double dt) {
  if (step_ != 0) throw std::logic_error("Simulation::set_dt after the first step");
  dt_ = dt;
}

template <int D>
void Simulation<D>::set_critical_step(double critical) {
  critical_step_ = critical;
}

template <int D>
void Simulation<D>::step(bool measure) {
  measure = measure || step_ == 0;
  double elastic = 0.0;
  {
    ScopedPhase timer(timers_, Phase::bonds);
    elastic = compute_bond_forces(measure);
  }
  if (contacts_enabled_) {
    ScopedPhase timer(timers_, Phase::contacts);
    compute_contact_forces();
  }
  if (fracture_enabled_) {
    ScopedPhase timer(timers_, Phase::fracture);
    find_breaking_bonds();
  }
  LeapfrogSums s;
  {
    ScopedPhase timer(timers_, Phase::integrate);
    update_prescribed_velocities(time() + 0.5 * dt_);
    LeapfrogInputs<D> in;
    in.dt = dt_;
    in.damping_of_material = &damping_of_material_;
    in.motion_rule = &motion_rule_;
    in.prescribed_velocity = &prescribed_velocity_;
    for (int k = 0; k < D; ++k) in.gravity[k] = scene_.gravity[k];
    in.applied = &applied_;
    if (contacts_enabled_) {
      in.contact_force = &contact_work_.force;
      in.contact_torque = &contact_work_.torque;
    }
    in.measure = measure;
    s = leapfrog_step(body_.particles, in);
  }
  damping_sum_ += dt_ * s.damping_power;
  external_sum_ += dt_ * s.external_power;
  contact_sum_ += dt_ * s.contact_power;
  if (step_ == 0) {
    damping_start_ = dt_ * s.damping_power - s.damping_correction;
    external_start_ = dt_ * s.external_power - s.external_correction;
    contact_start_ = dt_ * s.contact_power - s.contact_correction;
  }
  if (measure) {
    // Each term is a sum over particles (or bonds, counted on the rank of end i): one collective sum.
    std::vector<double> terms = {s.kinetic_translation,
                                 s.kinetic_rotation,
                                 elastic,
                                 damping_sum_ - s.damping_correction - damping_start_,
                                 external_sum_ - s.external_correction - external_start_,
                                 broken_energy_,
                                 contact_sum_ - s.contact_correction - contact_start_,
                                 contact_sums_.elastic,
                                 static_cast<double>(contact_sums_.touching)};
    if (domain_) {
      for (const Vec<D>& f : wall_force_)
        for (int c = 0; c < D; ++c) terms.push_back(f[c]);
      ScopedPhase timer(timers_, Phase::reduce);
      domain_->comm().sum(terms);
      std::size_t at = 9;
      for (Vec<D>& f : wall_force_)
        for (int c = 0; c < D; ++c) f[c] = terms[at++];
    }
    ledger_.step = step_;
    ledger_.time = time();
    ledger_.kinetic_translation = terms[0];
    ledger_.kinetic_rotation = terms[1];
    ledger_.elastic = terms[2];
    ledger_.damping_dissipated = terms[3];
    ledger_.external_work = terms[4];
    ledger_.broken_bonds = terms[5];
    ledger_.contact_work = terms[6];
    ledger_.contact_elastic = terms[7];
    contact_sums_.elastic = terms[7];
    contact_sums_.touching = static_cast<std::size_t>(terms[8]);
    if (step_ == 0) ledger_.initial_total = ledger_.kinetic() + ledger_.elastic;
  }
  if (!breaking_.empty()) {
    // Removed after the step: the next force evaluation no longer sees them.
    ScopedPhase timer(timers_, Phase::fracture);
    for (std::size_t n = 0; n < breaking_.size(); ++n)
      break_bond(breaking_[n], n < breaking_load_.size() ? &breaking_load_[n] : nullptr,
                 n < breaking_energy_.size() ? &breaking_energy_[n] : nullptr);
    breaking_.clear();
    breaking_load_.clear();
    breaking_energy_.clear();
  }
  double worst = s.max_step_ratio;
  int worst_rank = 0;
  if (domain_) {
    ScopedPhase timer(timers_, Phase::reduce);
    // NaN compares false everywhere: send it as +infinity so that MAXLOC finds it.
    std::tie(worst, worst_rank) = domain_->comm().max_and_rank(std::isnan(worst) ? HUGE_VAL : worst);
  }
  if (!(worst <= 0.5)) throw_unstable(s, worst, worst_rank);
  ++step_;
  // The owners send the new state of every ghost; the next force evaluation waits for it.
  if (domain_) domain_->start_update(body_.particles);
}

template <int D>
void Simulation<D>::throw_unstable(const LeapfrogSums& s, double worst, int worst_rank) {
  std::string text;
  const bool mine = !domain_ || domain_->rank() == worst_rank;
  if (mine) {
    const Particles<D>& p = body_.particles;
    const std::size_t a = s.fastest;
    std::ostringstream msg;
    msg << "unstable at step " << step_ << " (t = " << time() << " s): particle " << p.global_id[a] << " at (";
    for (int k = 0; k < D; ++k) msg << (k ? ", " : "") << p.position[a][k];
    msg << ") m ";
    if (std::isfinite(s.max_step_ratio))
      msg << "moved " << s.max_step_ratio << " times its radius in one step (|v| = " << norm(p.velocity[a]) << " m/s)";
    else
      msg << "has a non-finite position or velocity";
    msg << "; dt = " << dt_ << " s";
    if (critical_step_ > 0.0) msg << " is " << dt_ / critical_step_ << " of the computed critical step " << critical_step_ << " s";
    msg << ". Lower time.dt (or time.safety with dt = \"auto\").";
    text = msg.str();
  }
  (void)worst;
  if (domain_) domain_->comm().broadcast(text, worst_rank);
  throw UnstableError(text);
}

template <int D>
void Simulation<D>::migrate(const std::vector<int>& destination) {
  if (!domain_) throw std::logic_error("Simulation::migrate on a body that is not distributed");
  Particles<D>& p = body_.particles;
  if (destination.size() != p.n_owned) throw std::logic_error("Simulation::migrate: one destination per owned particle");
  {
    ScopedPhase timer(timers_, Phase::halo);
    domain_->finish_update(p);
  }
  book_pending_breaks();
  // Wall springs travel with their particle; contact springs with both ends.
  constexpr std::size_t state_values = sizeof(ContactState<D>) / sizeof(double);
  const std::size_t extra_values = walls_.size() * state_values;
  std::vector<double> extras(p.n_owned * extra_values);
  for (std::size_t w = 0; w < walls_.size(); ++w) {
    walls_[w].history.resize(p.n_owned);
    for (std::size_t a = 0; a < p.n_owned; ++a)
      std::memcpy(&extras[a * extra_values + w * state_values], &walls_[w].history[a], sizeof(ContactState<D>));
  }
  std::vector<ContactSpring<D>> springs_out, springs_in;
  const ContactList<D>& list = contact_list_;
  for (std::size_t s = 0; s < list.size(); ++s)
    if (list.touching[s] && list.i[s] < p.n_owned)
      springs_out.push_back({p.global_id[list.i[s]], p.global_id[list.j[s]], list.history[s], list.touching[s]});
  body_ = numfrac::migrate(body_, *domain_, destination, extras, extra_values, springs_out, springs_in);
  build_local_structures();
  assign_motion_rules();
  Particles<D>& q = body_.particles;
  for (std::size_t w = 0; w < walls_.size(); ++w) {
    walls_[w].history.assign(q.n_owned, ContactState<D>{});
    for (std::size_t a = 0; a < q.n_owned; ++a)
      std::memcpy(&walls_[w].history[a], &extras[a * extra_values + w * state_values], sizeof(ContactState<D>));
  }
  // The contact list is rebuilt at the next step (with new contact ghosts); it carries these springs over.
  ContactList<D> carried;
  carried.skin = contact_list_.skin;
  carried.builds = contact_list_.builds;
  for (const ContactSpring<D>& spring : springs_in) {
    carried.gid_i.push_back(spring.gid_i);
    carried.gid_j.push_back(spring.gid_j);
    carried.history.push_back(spring.history);
    carried.touching.push_back(spring.touching);
  }
  contact_list_ = std::move(carried);
  contact_work_.list_build = -1;
  work_ = BondWork<D>{};
  bond_pass_done_ = false;
}

template <int D>
std::pair<std::int64_t, std::int64_t> Simulation<D>::repartition() {
  if (!domain_) return {0, 0};
  const Communicator& comm = domain_->comm();
  const Particles<D>& p = body_.particles;
  const Bonds<D>& b = body_.bonds;
  std::vector<std::int64_t> gids(p.global_id.begin(), p.global_id.begin() + static_cast<std::ptrdiff_t>(p.n_owned));
  std::vector<double> xyz;
  for (std::size_t a = 0; a < p.n_owned; ++a)
    for (int c = 0; c < 3; ++c) xyz.push_back(c < D ? p.position[a][c] : 0.0);
  std::vector<std::int64_t> live;
  for (std::size_t k = 0; k < b.size(); ++k)
    if (b.alive[k] && counts_here(k)) live.insert(live.end(), {b.gid_i(body_.particles, k), b.gid_j(body_.particles, k)});
  const std::vector<std::int64_t> all_gids = comm.gather_to_root(gids), all_live = comm.gather_to_root(live);
  const std::vector<double> all_xyz = comm.gather_to_root(xyz);
  ScopedPhase timer(timers_, Phase::migrate);
  std::vector<int> owner;
  std::int64_t cut = 0;
  if (comm.is_root()) {
    const std::size_t n = all_gids.size();
    std::vector<Vec3> positions(n);
    for (std::size_t q = 0; q < n; ++q) {
      const auto g = static_cast<std::size_t>(all_gids[q]);
      if (g >= n) throw std::logic_error("Simulation::repartition: global ids are not 0..N-1");
      for (int c = 0; c < 3; ++c) positions[g][c] = all_xyz[3 * q + static_cast<std::size_t>(c)];
    }
    std::vector<std::int32_t> bi, bj;
    for (std::size_t e = 0; e + 1 < all_live.size(); e += 2) {
      bi.push_back(static_cast<std::int32_t>(all_live[e]));
      bj.push_back(static_cast<std::int32_t>(all_live[e + 1]));
    }
    PartitionOptions options;
    options.parts = comm.size();
    PartitionResult result = partition_bond_graph(positions, bi, bj, options);
    owner = std::move(result.owner);
    cut = result.edge_cut;
  }
  comm.broadcast(owner);
  std::vector<int> destination(p.n_owned);
  std::int64_t moved = 0;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    destination[a] = owner[static_cast<std::size_t>(p.global_id[a])];
    moved += destination[a] != domain_->rank();
  }
  migrate(destination);
  return {comm.sum(moved), static_cast<std::int64_t>(comm.max(static_cast<double>(cut)))};
}

template <int D>
double Simulation<D>::gershgorin_omega2(bool translation, bool rotation) const {
  const Particles<D>& p = body_.particles;
  const Bonds<D>& b = body_.bonds;
  double worst = 0.0;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    if (motion_rule_[a] != kFreeParticle) continue;
    double t_diag = 0.0, t_off = 0.0, r_diag = 0.0, r_off = 0.0;
    for (std::size_t s = adjacency_.offset[a]; s < adjacency_.offset[a + 1]; ++s) {
      const std::int32_t k = adjacency_.bond[s];
      if (!b.alive[k]) continue;
      const std::int32_t q = adjacency_.is_end_j[s] ? b.i[k] : b.j[k];
      const BondStiffness ks = body_.stiffness_of(k);
      const double partner_free = motion_rule_[q] == kFreeParticle ? 1.0 : 0.0;
      const double m = p.mass[a], I = p.inertia[a], mq = p.mass[q], Iq = p.inertia[q];
      const double translational = std::max(ks.axial, ks.shear);
      t_diag += translational / m;
      t_off += partner_free * translational / std::sqrt(m * mq);
      r_diag += ks.rotation / I;
      r_off += partner_free * ks.rotation_cross / std::sqrt(I * Iq);
      if (translation && rotation) {
        t_off += ks.coupling / std::sqrt(m * I) + partner_free * ks.coupling / std::sqrt(m * Iq);
        r_off += ks.coupling / std::sqrt(I * m) + partner_free * ks.coupling / std::sqrt(I * mq);
      }
    }
    if (translation) worst = std::max(worst, t_diag + t_off);
    if (rotation) worst = std::max(worst, r_diag + r_off);
  }
  return domain_ ? domain_->comm().max(worst) : worst;
}

template <int D>
double Simulation<D>::lanczos_omega2(bool rotations, int* iterations) {
  Particles<D>& p = body_.particles;
  constexpr int R = DimTraits<D>::rotational_dofs;
  const int per = D + (rotations ? R : 0);
  std::vector<std::size_t> free;
  for (std::size_t a = 0; a < p.n_owned; ++a)
    if (motion_rule_[a] == kFreeParticle) free.push_back(a);
  // On several ranks the vectors are spread like the owned particles; ghosts follow each perturbation, and the
  // dot products are reproducible sums, so the bound has the same bits on any rank count.
  const Communicator* comm = domain_ ? &domain_->comm() : nullptr;
  auto global_max = [&](double x) { return comm ? comm->max(x) : x; };
  const std::vector<Vec<D>> x0 = p.position;
  const std::vector<Orientation<D>> q0 = p.orientation;
  // One-sided differences from the forces at the current state: one bond pass per iteration instead of two.
  // The O(h) truncation is ~1e-7 of K v at h = 1e-7 of the spacing, far below the Lanczos tolerance (1e-5).
  if (domain_) domain_->start_update(p);
  compute_bond_forces(false);
  const std::vector<Vec<D>> f_rest(p.force.begin(), p.force.begin() + static_cast<std::ptrdiff_t>(p.n_owned));
  const std::vector<AngularVector<D>> t_rest(p.torque.begin(), p.torque.begin() + static_cast<std::ptrdiff_t>(p.n_owned));
  const double spacing = body_.length_scale;

  // Per free particle: sqrt(m) and sqrt(I), taken once (the divisions below keep the bits of dividing by
  // sqrt(m) in place).
  const std::size_t n_free = free.size();
  std::vector<double> sqrt_mass(n_free), sqrt_inertia(n_free);
  for (std::size_t n = 0; n < n_free; ++n) {
    sqrt_mass[n] = std::sqrt(p.mass[free[n]]);
    sqrt_inertia[n] = std::sqrt(p.inertia[free[n]]);
  }
  const auto n_free_signed = static_cast<std::ptrdiff_t>(n_free);

  // y = M^-1/2 K M^-1/2 v by a difference of the bond forces. Every loop is element-wise (or a max), so the
  // threads do not change the bits.
  auto apply = [&](const std::vector<double>& v, std::vector<double>& y) {
    double largest = 0.0;
#pragma omp parallel for schedule(static) reduction(max : largest)
    for (std::ptrdiff_t n = 0; n < n_free_signed; ++n) {
      const auto k = static_cast<std::size_t>(n) * static_cast<std::size_t>(per);
      for (int c = 0; c < D; ++c) largest = std::max(largest, std::fabs(v[k + c]) / sqrt_mass[n]);
      for (int c = D; c < per; ++c) largest = std::max(largest, std::fabs(v[k + c]) * p.radius[free[n]] / sqrt_inertia[n]);
    }
    largest = global_max(largest);
    const double h = largest > 0.0 ? 1e-7 * spacing / largest : 1.0;
#pragma omp parallel for schedule(static)
    for (std::ptrdiff_t n = 0; n < n_free_signed; ++n) {
      const std::size_t a = free[n];
      const auto k = static_cast<std::size_t>(n) * static_cast<std::size_t>(per);
      for (int c = 0; c < D; ++c) p.position[a][c] = x0[a][c] + h * v[k + c] / sqrt_mass[n];
      if (rotations) {
        if constexpr (D == 2) {
          p.orientation[a] = q0[a] + h * v[k + D] / sqrt_inertia[n];
        } else {
          Vec3 phi;
          for (int c = 0; c < 3; ++c) phi[c] = h * v[k + D + c] / sqrt_inertia[n];
          p.orientation[a] = quat_from_rotation_vector(phi) * q0[a];
        }
      }
    }
    if (domain_) domain_->start_update(p);
    compute_bond_forces(false);
#pragma omp parallel for schedule(static)
    for (std::ptrdiff_t n = 0; n < n_free_signed; ++n) {
      const std::size_t a = free[n];
      const auto k = static_cast<std::size_t>(n) * static_cast<std::size_t>(per);
      const Vec<D> kx = (-1.0 / h) * (p.force[a] - f_rest[a]);
      for (int c = 0; c < D; ++c) y[k + c] = kx[c] / sqrt_mass[n];
      if (rotations) {
        if constexpr (D == 2) {
          y[k + D] = (-1.0 / h) * (p.torque[a] - t_rest[a]) / sqrt_inertia[n];
        } else {
          const Vec3 kr = (-1.0 / h) * (p.torque[a] - t_rest[a]);
          for (int c = 0; c < 3; ++c) y[k + D + c] = kr[c] / sqrt_inertia[n];
        }
      }
    }
  };
  LanczosSpace space;
  std::int64_t free_total = static_cast<std::int64_t>(free.size());
  if (comm) free_total = comm->sum(free_total);
  space.global_size = static_cast<std::size_t>(free_total) * static_cast<std::size_t>(per);
  space.start = [&](std::size_t k) {
    return hashed_uniform(static_cast<std::uint64_t>(p.global_id[free[k / static_cast<std::size_t>(per)]]) *
                              static_cast<std::uint64_t>(per) + k % static_cast<std::size_t>(per));
  };
  std::vector<double> terms;
  space.dot = [&](const std::vector<double>& x, const std::vector<double>& y) {
    terms.resize(x.size());
    const auto size = static_cast<std::ptrdiff_t>(x.size());
#pragma omp parallel for schedule(static)
    for (std::ptrdiff_t k = 0; k < size; ++k) terms[k] = x[k] * y[k];
    return comm ? reproducible_sum(terms, *comm) : reproducible_sum_local(terms);
  };
  const LanczosResult r = lanczos_largest(free.size() * static_cast<std::size_t>(per), apply, 60, 1e-5, space);
  p.position = x0;
  p.orientation = q0;
  if (domain_) domain_->start_update(p);
  compute_bond_forces(false);
  if (iterations) *iterations = r.iterations;
  return r.largest;
}

template <int D>
StepBound Simulation<D>::step_bound(bool with_lanczos, bool with_translation) {
  auto critical = [](double omega2) {
    return omega2 > 0.0 ? 2.0 / std::sqrt(omega2) : std::numeric_limits<double>::infinity();
  };
  StepBound b;
  b.gershgorin = critical(gershgorin_omega2(true, true));
  b.gershgorin_translation = critical(gershgorin_omega2(true, false));
  b.gershgorin_rotation = critical(gershgorin_omega2(false, true));
  if (with_lanczos) {
    int it_full = 0, it_trans = 0;
    b.lanczos = critical(lanczos_omega2(true, &it_full));
    if (with_translation) b.lanczos_translation = critical(lanczos_omega2(false, &it_trans));
    b.lanczos_iterations = it_full + it_trans;
  }
  if (contacts_enabled_) {
    // The stiffest contact: the smallest particle against a wall (m* = m) or squeezed between neighbours, with
    // the normal and tangential springs of D contacts in series with it; Hertz at an overlap of 5% of its radius.
    const Particles<D>& p = body_.particles;
    double worst = 0.0;
    for (std::size_t a = 0; a < p.n_owned; ++a) {
      double k = contact_law_.wall_stiffness;
      if (contact_law_.model == ContactModel::hertz) k = 2.0 * k * std::sqrt(p.radius[a] * 0.05 * p.radius[a]);
      const double rotational = 1.0 + p.mass[a] * p.radius[a] * p.radius[a] / p.inertia[a];
      const double rolling = 2.25 * contact_law_.rolling_friction * contact_law_.rolling_friction * p.mass[a] *
                             p.radius[a] * p.radius[a] / p.inertia[a];
      worst = std::max(worst, 2.0 * D * k * std::max({1.0, contact_law_.tangential_ratio * rotational, rolling}) / p.mass[a]);
    }
    if (domain_) worst = domain_->comm().max(worst);
    b.contact = critical(worst);
    b.lanczos = std::min(b.lanczos, b.contact);
    b.gershgorin = std::min(b.gershgorin, b.contact);
  }
  critical_step_ = with_lanczos ? b.lanczos : b.gershgorin;
  return b;
}

template class Simulation<2>;
template class Simulation<3>;

}  // namespace numfrac

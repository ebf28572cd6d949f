#include "run/simulation.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "kernels/reduce.hpp"
#include "partition/decomposition.hpp"
#include "partition/migration.hpp"

namespace numfrac {

double EnergyLedger::relative_imbalance() const {
  const double scale =
      std::max({std::fabs(kinetic()) + std::fabs(elastic), std::fabs(damping_dissipated), std::fabs(external_work),
                std::fabs(contact_work), std::fabs(broken_bonds), std::fabs(melted_energy), std::fabs(plastic_work),
                std::fabs(initial_total), energy_floor});
  return scale > 0.0 ? std::fabs(imbalance()) / scale : 0.0;
}

template <int D>
Simulation<D>::Simulation(const Scene& scene, Body<D> body) : Simulation(scene, std::move(body), nullptr) {}

template <int D>
Simulation<D>::Simulation(const Scene& scene, Body<D> part, std::unique_ptr<Domain<D>> domain)
    : scene_(scene),
      body_(std::move(part)),
      halo_(std::move(domain)),
      bond_pass_(scene_, body_),
      boundaries_(scene_, body_, halo_),
      contacts_(scene_, body_, halo_),
      rigid_(scene_, body_, halo_),
      fracture_(scene_, body_),
      melting_(scene_, body_),
      plasticity_(scene_, body_),
      freezing_(scene_, body_, halo_),
      external_forces_(scene_, body_, bond_pass_, &halo_),
      integrator_(scene_),
      probes_(scene_, body_),
      calving_(scene_, body_) {
  halo_.set_images(body_.cell, body_.images);
  bond_pass_.rebuild(body_, halo_.distributed());
  if (freezing_.enabled()) bond_pass_.set_created_from(freezing_.set_up_bonds());
  ledger_.energy_floor = energy_floor();
  boundaries_.set_initial_velocities(body_);
  if (freezing_.enabled() && halo_.distributed()) {
    // Freezing picks the bond a new one copies by whole-body index: a migration in place gives every bond its
    // index on every rank that holds it (set-up gives it on end i's rank only).
    halo_.domain()->created_from = static_cast<std::int64_t>(freezing_.set_up_bonds());
    migrate_in_place();
  }
}

template <int D>
double Simulation<D>::energy_floor() const {
  double floor = 0.0;
  for (std::size_t k = 0; k < body_.bonds.size(); ++k) {
    if (static_cast<std::size_t>(body_.bonds.i[k]) >= body_.particles.n_owned) continue;
    const double strain_length = 1e-9 * body_.bonds.rest_length[k];
    floor += 0.5 * body_.stiffness_of(k).axial * strain_length * strain_length;
  }
  return halo_.sum(floor);
}

template <int D>
void Simulation<D>::set_dt(double dt) {
  if (step_ != 0) throw std::logic_error("Simulation::set_dt after the first step");
  dt_ = dt;
}

template <int D>
void Simulation<D>::step(bool measure) {
  measure = measure || step_ == 0;
  double elastic = 0.0;
  {
    ScopedPhase timer(timers_, Phase::bonds);
    elastic = compute_bond_forces(measure);
  }
  // Icebergs at this step's state (the bonds broken after the last step are gone; the ghosts are fresh).
  if (calving_.due(step_)) {
    ScopedPhase timer(timers_, Phase::diagnostics);
    calving_.detect(body_, halo_, step_, time());
  }
  if (body_.cell.shear_rate != 0.0) {
    const PeriodicCell& cell = body_.cell;
    cell_shear_force_ = cell_shear_force();
    cell_work_sum_ += 0.5 * cell_shear_force_ * (cell.shear_strain(time() + dt_) - cell.shear_strain(time() - dt_));
    if (step_ == 0) cell_work_start_ = 0.5 * cell_shear_force_ * (cell.shear_strain(0.0) - cell.shear_strain(-dt_));
  }
  if (contacts_.enabled()) {
    ScopedPhase timer(timers_, Phase::contacts);
    contacts_.evaluate(body_, bond_pass_.adjacency(), fracture_.breaks(), halo_, timers_, rigid_.surfaces(), dt_);
  }
  if (fracture_.enabled()) {
    ScopedPhase timer(timers_, Phase::fracture);
    fracture_.find_breaking_bonds(body_, bond_pass_, halo_, step_, time());
  }
  if (melting_.enabled()) {
    ScopedPhase timer(timers_, Phase::fracture);
    melting_.find_melting_bonds(body_, bond_pass_, step_, dt_);
  }
  if (plasticity_.enabled()) {
    ScopedPhase timer(timers_, Phase::fracture);
    plasticity_.find_yielding_bonds(body_, bond_pass_, melting_);
  }
  if (freezing_.enabled()) {
    ScopedPhase timer(timers_, Phase::fracture);
    freezing_.find_freezing_pairs(body_, bond_pass_.adjacency(), contacts_.list(), step_, dt_);
  }
  if (probes_.due(step_)) {
    ScopedPhase timer(timers_, Phase::diagnostics);
    probes_.measure(body_, bond_pass_, halo_, step_, time());
  }
  LeapfrogSums sums;
  {
    ScopedPhase timer(timers_, Phase::integrate);
    if (external_forces_.active()) external_forces_.evaluate(body_.particles, time());
    const bool touching = contacts_.enabled();
    boundaries_.update(body_, halo_, time(), dt_, touching ? &contacts_.work().force : nullptr,
                       touching ? &contacts_.work().torque : nullptr, external_forces_.force());
    sums = integrator_.advance(body_, boundaries_, contacts_, external_forces_, dt_, measure);
    if (external_forces_.active()) external_forces_.book(body_.particles, dt_, step_ == 0);
    if (rigid_.size() > 0) rigid_.advance(contacts_.rigid_contacts(), halo_, step_, dt_, measure, sums);
  }
  ledger_book_.book(sums, dt_, step_ == 0);
  if (measure) measure_ledger(sums, elastic);
  if (fracture_.picked_any()) {
    ScopedPhase timer(timers_, Phase::fracture);
    fracture_.break_picked(body_, bond_pass_);
  }
  if (melting_.enabled()) {
    ScopedPhase timer(timers_, Phase::fracture);
    melting_.melt_and_freeze(body_);
  }
  if (plasticity_.enabled()) {
    ScopedPhase timer(timers_, Phase::fracture);
    plasticity_.reform_yielded(body_);
  }
  bool frozen_across_ranks = false;
  if (freezing_.enabled()) {
    ScopedPhase timer(timers_, Phase::fracture);
    if (freezing_.create_picked(body_, bond_pass_.adjacency(), halo_) > 0) {
      if (halo_.distributed()) {
        frozen_across_ranks = true;  // migrated in place after the step
      } else {
        bond_pass_.rebuild(body_, false);
        contacts_.rebuild_list_next();
      }
    }
  }
  integrator_.check_stable(body_, sums, halo_, timers_, step_, dt_, critical_step_);
  ++step_;
  // The owners send the new state of every ghost; the next force evaluation waits for it. Periodic images
  // follow, placed by the cell at the new time (a shearing cell moves them).
  body_.cell.time = time();
  halo_.start_update(body_.particles);
  if (frozen_across_ranks) migrate_in_place();
}

template <int D>
double Simulation<D>::compute_bond_forces(bool need_energy) {
  const double elastic = bond_pass_.evaluate(body_, halo_, timers_, need_energy);
  fracture_.book_pending_breaks(body_, dt_);
  if (melting_.enabled()) melting_.book_pending_melts(body_, dt_);
  if (plasticity_.enabled()) plasticity_.book_pending(body_, dt_);
  return elastic;
}

template <int D>
void Simulation<D>::measure_ledger(const LeapfrogSums& s, double elastic) {
  LedgerTerms terms =
      ledger_book_.terms(s, elastic, fracture_.broken_energy(), contacts_.sums().elastic, contacts_.sums().touching,
                         melting_.melted_energy(), plasticity_.plastic_work());
  if (body_.cell.shear_rate != 0.0) {
    const PeriodicCell& cell = body_.cell;
    terms.external_work += cell_work_sum_ - cell_work_start_ -
                           0.5 * cell_shear_force_ * (cell.shear_strain(time() + dt_) - cell.shear_strain(time()));
  }
  if (halo_.distributed()) {
    std::vector<double> values = terms.packed();
    ScopedPhase timer(timers_, Phase::reduce);
    halo_.sum(values);
    terms.unpack(values);
  }
  ledger_book_.record(ledger_, terms, step_, time());
  if (external_forces_.active()) {
    // Each force field's share of the external work (information, like contact_elastic).
    std::vector<double> works = external_forces_.works(dt_);
    halo_.sum(works);
    ledger_.field_names.clear();
    for (std::size_t f = 0; f < external_forces_.size(); ++f)
      ledger_.field_names.emplace_back(external_forces_.name(f));
    ledger_.field_work = std::move(works);
  }
  contacts_.sums().elastic = terms.contact_elastic;
  contacts_.sums().touching = static_cast<std::size_t>(terms.contacts_touching);
  if (contacts_.enabled() && contacts_.law().model == ContactModel::hertz) {
    // Rewritten while the largest overlap grows, so that it names the largest one seen so far.
    const double seen = halo_.max(contacts_.largest_overlap_ratio());
    if (seen > Contacts<D>::kHertzBoundOverlap && seen > largest_overlap_warned_) {
      largest_overlap_warned_ = seen;
      // The Hertz tangent stiffness grows as sqrt(overlap), the contact's frequency as its fourth root.
      const double bound = critical_step_of(halo_.max(contacts_.stiffest_omega2(body_.particles)));
      const double covering = bound * std::pow(Contacts<D>::kHertzBoundOverlap / seen, 0.25);
      std::ostringstream msg;
      msg << "a Hertz contact overlap reached " << seen << " of the particle radius (largest by step " << step_
          << ", t = " << time() << " s), beyond the " << Contacts<D>::kHertzBoundOverlap
          << " the contact step bound assumes: that contact's critical step is " << covering << " s (the bound "
          << bound << " s x (" << Contacts<D>::kHertzBoundOverlap << " / " << seen << ")^(1/4)) against dt = " << dt_
          << " s; a dt of " << 0.5 * covering << " s or less (half of it) resolves such an impact";
      contact_warning_ = msg.str();
    }
  }
}

template <int D>
StepBound Simulation<D>::step_bound(bool with_lanczos, bool with_translation) {
  const BondAdjacency& adjacency = bond_pass_.adjacency();
  StepBound b;
  b.gershgorin = critical_step_of(gershgorin_omega2(body_, adjacency, boundaries_, halo_, true, true));
  b.gershgorin_translation = critical_step_of(gershgorin_omega2(body_, adjacency, boundaries_, halo_, true, false));
  b.gershgorin_rotation = critical_step_of(gershgorin_omega2(body_, adjacency, boundaries_, halo_, false, true));
  if (with_lanczos) {
    const std::function<void()> bond_forces = [this] { compute_bond_forces(false); };
    auto lanczos = [&](bool rotations, int* iterations) {
      const double omega2 = lanczos_omega2(body_, boundaries_, halo_, bond_forces, rotations, iterations);
      // The loads at the restored state.
      halo_.start_update(body_.particles);
      compute_bond_forces(false);
      return omega2;
    };
    int it_full = 0, it_trans = 0;
    b.lanczos = critical_step_of(lanczos(true, &it_full));
    if (with_translation) b.lanczos_translation = critical_step_of(lanczos(false, &it_trans));
    b.lanczos_iterations = it_full + it_trans;
  }
  if (contacts_.enabled()) {
    b.contact = critical_step_of(halo_.max(contacts_.stiffest_omega2(body_.particles)));
    b.lanczos = std::min(b.lanczos, b.contact);
    b.gershgorin = std::min(b.gershgorin, b.contact);
  }
  critical_step_ = with_lanczos ? b.lanczos : b.gershgorin;
  return b;
}

template <int D>
double Simulation<D>::cell_shear_force() const {
  const Particles<D>& p = body_.particles;
  const Bonds<D>& b = body_.bonds;
  const BondWork<D>& work = bond_pass_.work();
  std::vector<std::int8_t> cells_y(p.size(), 0);
  for (const PeriodicImage& image : body_.images) cells_y[static_cast<std::size_t>(image.slot)] = image.cells[1];
  return deterministic_sum<1>(b.size(), [&](std::size_t k, std::array<double, 1>& acc) {
    const auto j = static_cast<std::size_t>(b.j[k]);
    if (!b.alive[k] || static_cast<std::size_t>(b.i[k]) >= p.n_owned || cells_y[j] == 0) return;
    acc[0] -= work.load[k].force_j[0] * static_cast<double>(cells_y[j]) * body_.cell.length[1];
  })[0];
}

template <int D>
StressTensor<D> Simulation<D>::cell_stress() const {
  const Particles<D>& p = body_.particles;
  const Bonds<D>& b = body_.bonds;
  const BondWork<D>& work = bond_pass_.work();
  std::vector<double> sum(D * D, 0.0);
  if (work.load.size() == b.size()) {
    const auto total = deterministic_sum<D * D>(b.size(), [&](std::size_t k, std::array<double, D * D>& acc) {
      if (!b.alive[k] || static_cast<std::size_t>(b.i[k]) >= p.n_owned) return;
      const Vec<D> r = p.position[b.j[k]] - p.position[b.i[k]];
      const Vec<D>& f = work.load[k].force_j;
      for (int row = 0; row < D; ++row)
        for (int col = 0; col < D; ++col) acc[static_cast<std::size_t>(row * D + col)] -= r[row] * f[col];
    });
    std::copy(total.begin(), total.end(), sum.begin());
  }
  halo_.sum(sum);
  const double volume = body_.cell.template measure<D>() * (D == 2 ? scene_.lattice.thickness : 1.0);
  StressTensor<D> stress{};
  for (std::size_t c = 0; c < stress.size(); ++c) stress[c] = sum[c] / volume;
  return stress;
}

template <int D>
std::size_t Simulation<D>::live_bonds() const {
  std::int64_t live = 0;
  for (std::size_t k = 0; k < body_.bonds.size(); ++k)
    live += body_.bonds.alive[k] && static_cast<std::size_t>(body_.bonds.i[k]) < body_.particles.n_owned;
  return static_cast<std::size_t>(halo_.sum(live));
}

template <int D>
std::int64_t Simulation<D>::bonds_melted() const {
  return halo_.sum(melting_.melts());
}

template <int D>
std::int64_t Simulation<D>::bonds_yielded() const {
  return halo_.sum(plasticity_.yields());
}

template <int D>
std::size_t Simulation<D>::total_bonds() const {
  return halo_.distributed() ? static_cast<std::size_t>(halo_.domain()->global_bonds) : body_.bonds.size();
}

template <int D>
std::size_t Simulation<D>::total_particles() const {
  return halo_.distributed() ? static_cast<std::size_t>(halo_.domain()->global_particles) : body_.particles.n_owned;
}

// The per-particle extras of a migration with the calving labels after each particle's contact values, and
// back: the contacts' part returned, the labels handed to the calving part.
template <int D>
std::vector<double> Simulation<D>::interleave_calving(const std::vector<double>& contact, std::size_t contact_values,
                                                      std::size_t owned) const {
  std::vector<double> out;
  out.reserve(owned * (contact_values + 1));
  for (std::size_t a = 0; a < owned; ++a) {
    out.insert(out.end(), contact.begin() + static_cast<std::ptrdiff_t>(a * contact_values),
               contact.begin() + static_cast<std::ptrdiff_t>((a + 1) * contact_values));
    out.push_back(0.0);
    calving_.pack_travelling(a, &out.back());
  }
  return out;
}

template <int D>
std::vector<double> Simulation<D>::take_calving(const std::vector<double>& extras, std::size_t contact_values,
                                                std::size_t owned) {
  std::vector<double> contact, labels;
  contact.reserve(owned * contact_values);
  labels.reserve(owned);
  for (std::size_t a = 0; a < owned; ++a) {
    const auto row = extras.begin() + static_cast<std::ptrdiff_t>(a * (contact_values + 1));
    contact.insert(contact.end(), row, row + static_cast<std::ptrdiff_t>(contact_values));
    labels.push_back(row[static_cast<std::ptrdiff_t>(contact_values)]);
  }
  calving_.unpack_travelling(owned, labels);
  return contact;
}

template <int D>
void Simulation<D>::migrate(const std::vector<int>& destination) {
  migrate(destination, {});
}

template <int D>
void Simulation<D>::migrate_in_place(const std::vector<AddedBond>& added) {
  ScopedPhase timer(timers_, Phase::migrate);
  migrate(std::vector<int>(body_.particles.n_owned, halo_.rank()), added);
}

template <int D>
void Simulation<D>::migrate(const std::vector<int>& destination, const std::vector<AddedBond>& added) {
  Domain<D>* domain = halo_.domain();
  if (!domain) throw std::logic_error("Simulation::migrate on a body that is not distributed");
  if (body_.cell.any())
    throw InputError(
        "--repartition-every: a periodic body keeps the partition it started with (its periodic "
        "images do not migrate)");
  Particles<D>& p = body_.particles;
  if (destination.size() != p.n_owned)
    throw std::logic_error("Simulation::migrate: one destination per owned particle");
  {
    ScopedPhase timer(timers_, Phase::halo);
    halo_.finish_update(p);
  }
  fracture_.book_pending_breaks(body_, dt_);
  if (melting_.enabled()) melting_.book_pending_melts(body_, dt_);
  if (plasticity_.enabled()) plasticity_.book_pending(body_, dt_);
  // Wall springs travel with their particle; contact springs with both ends.
  std::vector<double> extras = contacts_.pack_travelling(p);
  // The calving labels travel after the contacts' values, one per particle.
  const std::size_t contact_values = contacts_.travelling_values(), calving_values = calving_.travelling_values();
  if (calving_values > 0) extras = interleave_calving(extras, contact_values, p.n_owned);
  std::vector<ContactSpring<D>> springs_in;
  body_ = numfrac::migrate(body_, *domain, destination, extras, contact_values + calving_values,
                           contacts_.touching_springs(p), springs_in, added);
  if (calving_values > 0) extras = take_calving(extras, contact_values, body_.particles.n_owned);
  if (freezing_.enabled()) bond_pass_.set_created_from(freezing_.first_created(body_, halo_));
  bond_pass_.rebuild(body_, true);
  boundaries_.assign(body_);
  contacts_.unpack_travelling(body_.particles, extras, springs_in);
  bond_pass_.forget_results();
}

template <int D>
std::vector<double> Simulation<D>::particle_costs(const CostModel& model) const {
  const Particles<D>& p = body_.particles;
  const Bonds<D>& b = body_.bonds;
  std::vector<double> bonds(p.n_owned, 0.0), contacts(p.n_owned, 0.0), ghosts(p.n_owned, 0.0);
  for (std::size_t k = 0; k < b.size(); ++k) {
    if (!b.alive[k]) continue;
    for (const auto end : {static_cast<std::size_t>(b.i[k]), static_cast<std::size_t>(b.j[k])})
      if (end < p.n_owned) bonds[end] += 1.0;
  }
  contacts_.count_pairs(p.n_owned, contacts);
  if (const Domain<D>* domain = halo_.domain()) domain->count_sends(p.n_owned, ghosts);
  std::vector<double> cost(p.n_owned);
  for (std::size_t a = 0; a < p.n_owned; ++a) cost[a] = model.of(bonds[a], contacts[a], ghosts[a]);
  return cost;
}

template <int D>
std::pair<std::int64_t, std::int64_t> Simulation<D>::repartition() {
  Domain<D>* domain = halo_.domain();
  if (!domain) return {0, 0};
  if (body_.cell.any())
    throw InputError(
        "--repartition-every: a periodic body keeps the partition it started with (its periodic "
        "images do not migrate)");
  ScopedPhase timer(timers_, Phase::migrate);
  const Particles<D>& p = body_.particles;
  const Bonds<D>& b = body_.bonds;
  // This rank's part of the live-bond graph: its owned particles, each with its live partners and their ranks.
  LocalGraph graph;
  graph.dimension = D;
  graph.gid.assign(p.global_id.begin(), p.global_id.begin() + static_cast<std::ptrdiff_t>(p.n_owned));
  for (std::size_t a = 0; a < p.n_owned; ++a)
    for (int c = 0; c < 3; ++c) graph.xyz.push_back(c < D ? p.position[a][c] : 0.0);
  const std::vector<double> cost = particle_costs(cost_model_);
  graph.weight.assign(cost.begin(), cost.end());
  const std::vector<int> rank_of = domain->owners(p.size());
  std::vector<std::vector<std::pair<std::int64_t, int>>> partners(p.n_owned);
  for (std::size_t k = 0; k < b.size(); ++k) {
    if (!b.alive[k]) continue;
    const auto i = static_cast<std::size_t>(b.i[k]), j = static_cast<std::size_t>(b.j[k]);
    if (i < p.n_owned) partners[i].emplace_back(p.global_id[j], rank_of[j]);
    if (j < p.n_owned) partners[j].emplace_back(p.global_id[i], rank_of[i]);
  }
  graph.edge_offset.assign(1, 0);
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    for (const auto& [gid, r] : partners[a]) {
      graph.edge_gid.push_back(gid);
      graph.edge_rank.push_back(r);
    }
    graph.edge_offset.push_back(graph.edge_gid.size());
  }
  partners.clear();
  last_repartition_ = repartition_graph(graph, domain->comm(), repartition_options_);
  migrate(last_repartition_.destination);
  return {last_repartition_.moved, last_repartition_.cut};
}

template class Simulation<2>;
template class Simulation<3>;

}  // namespace numfrac

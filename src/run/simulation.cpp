#include "run/simulation.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "integrate/stability.hpp"
#include "kernels/particle_stress.hpp"

namespace numfrac {

double EnergyLedger::relative_imbalance() const {
  const double scale = std::max({std::fabs(kinetic()) + std::fabs(elastic), std::fabs(damping_dissipated),
                                 std::fabs(external_work), std::fabs(contact_work), std::fabs(broken_bonds),
                                 std::fabs(initial_total), energy_floor});
  return scale > 0.0 ? std::fabs(imbalance()) / scale : 0.0;
}

template <int D>
Simulation<D>::Simulation(const Scene& scene, Body<D> body) : scene_(scene), body_(std::move(body)) {
  adjacency_.build(body_.particles, body_.bonds);
  type_ranges_ = bond_type_ranges(body_.bonds);
  for (const BondType& t : body_.bond_types) fracture_enabled_ = fracture_enabled_ || t.strength.breakable();
  for (const BondStrength& s : body_.bond_strength) fracture_enabled_ = fracture_enabled_ || s.breakable();
  for (const MaterialSpec& m : scene_.materials) {
    damping_of_material_.push_back(m.damping);
    density_of_material_.push_back(m.density);
  }
  for (const MaterialSpec& m : scene_.materials)
    particle_strength_of_material_.push_back(m.tensile_strength ? BondStrength{*m.tensile_strength, *m.shear_strength}
                                                                : BondStrength{});

  const Particles<D>& p = body_.particles;
  motion_rule_.assign(p.size(), kFreeParticle);
  // A particle in several groups: fixed wins over a prescribed velocity; the first such group counts.
  for (int pass = 0; pass < 2; ++pass) {
    const auto wanted = pass == 0 ? GroupSpec::Kind::fixed : GroupSpec::Kind::velocity;
    for (std::size_t g = 0; g < scene_.groups.size(); ++g) {
      if (scene_.groups[g].kind != wanted) continue;
      const auto index = static_cast<std::uint8_t>(prescribed_group_.size());
      prescribed_group_.push_back(g);
      for (std::size_t a = 0; a < p.size(); ++a)
        if ((p.group_bits[a] >> g & 1u) && motion_rule_[a] == kFreeParticle) motion_rule_[a] = index;
    }
  }
  prescribed_velocity_.resize(prescribed_group_.size());
  for (std::size_t k = 0; k < body_.bonds.size(); ++k) {
    const double strain_length = 1e-9 * body_.bonds.rest_length[k];
    const double k_n = body_.stiffness_of(k).axial;
    ledger_.energy_floor += 0.5 * k_n * strain_length * strain_length;
  }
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
        for (int c = 0; c < D; ++c) q.velocity[a][c] = spec.initial_velocity[c];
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
        // Bonds differ: their mean k_n.
        double sum = 0.0;
        for (const Beam& b : body_.bond_law) sum += b.k_n;
        law.stiffness = sum / static_cast<double>(body_.bond_law.size());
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
void Simulation<D>::compute_contact_forces() {
  const Particles<D>& p = body_.particles;
  if (contact_list_stale(p, contact_list_)) build_contact_list(p, adjacency_, body_.bonds, contact_skin_, contact_list_);
  contact_sums_ = evaluate_contacts(p, body_.bonds.alive, contact_law_, dt_, contact_list_, contact_work_);
  gather_contact_forces(contact_list_, p.n_owned, contact_work_);
  for (std::size_t w = 0; w < walls_.size(); ++w)
    wall_force_[w] = add_wall_contacts(p, contact_law_, time(), dt_, walls_[w], contact_work_, contact_sums_);
}

template <int D>
std::size_t Simulation<D>::live_bonds() const {
  return static_cast<std::size_t>(std::count(body_.bonds.alive.begin(), body_.bonds.alive.end(), 1));
}

template <int D>
double Simulation<D>::compute_bond_forces(bool need_energy) {
  evaluate_bonds(body_.particles, body_.bonds, body_.bond_types, type_ranges_, work_, body_.bond_law);
  gather_bond_forces(body_.particles, adjacency_, work_, body_.particles.n_owned);
  return need_energy ? total_bond_energy(work_) : 0.0;
}

template <int D>
void Simulation<D>::find_breaking_bonds() {
  if (scene_.fracture.criterion == FractureSpec::Criterion::particle) {
    find_breaking_bonds_by_particle();
    return;
  }
  const Particles<D>& p = body_.particles;
  const Bonds<D>& b = body_.bonds;
  breaks_now_.assign(b.size(), 0);
  // Every criterion sees the state of this step; the breaks are applied together after the step.
#pragma omp parallel for schedule(static)
  for (std::size_t k = 0; k < b.size(); ++k) {
    if (bond_failure_measure(k) >= 1.0) breaks_now_[k] = 1;
  }
  breaking_.clear();
  for (std::size_t k = 0; k < b.size(); ++k) {
    if (!breaks_now_[k]) continue;
    const Vec<D> d = p.position[b.j[k]] - p.position[b.i[k]];
    record_break(k, bond_stress(work_.result[k], (1.0 / norm(d)) * d, body_.section_of(k)), body_.strength_of(k));
  }
}

template <int D>
double Simulation<D>::bond_failure_measure(std::size_t k) const {
  const Particles<D>& p = body_.particles;
  const Bonds<D>& b = body_.bonds;
  const BondStrength& strength = body_.strength_of(k);
  if (!b.alive[k] || !strength.breakable()) return 0.0;
  const Vec<D> d = p.position[b.j[k]] - p.position[b.i[k]];
  const BondStress stress = bond_stress(work_.result[k], (1.0 / norm(d)) * d, body_.section_of(k));
  return failure_measure(stress, strength, b.strength_factor.empty() ? 1.0 : b.strength_factor[k]);
}

template <int D>
const std::vector<StressTensor<D>>& Simulation<D>::compute_particle_stresses() {
  const double volume_factor =
      body_.packing && body_.packing->packing_fraction > 0.0 ? 1.0 / body_.packing->packing_fraction : 1.0;
  particle_stress(body_.particles, body_.bonds, adjacency_, work_, density_of_material_, particle_stress_, volume_factor);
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
  // In particle order, each bond once (both its ends may pick it): deterministic events.
  breaking_.clear();
  breaks_now_.assign(body_.bonds.size(), 0);
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    if (particle_pick_[a] < 0) continue;
    const auto k = static_cast<std::size_t>(particle_pick_[a]);
    if (breaks_now_[k]) continue;
    breaks_now_[k] = 1;
    record_break(k, invariant_stress<D>(particle_stress_[a]), particle_strength_of_material_[p.material[a]]);
  }
}

template <int D>
void Simulation<D>::record_break(std::size_t k, const BondStress& stress, const BondStrength& strength) {
  const Particles<D>& p = body_.particles;
  const Bonds<D>& b = body_.bonds;
  breaking_.push_back(k);
  BreakEvent event;
  event.step = step_;
  event.time = time();
  event.gid_i = b.gid_i[k];
  event.gid_j = b.gid_j[k];
  for (int c = 0; c < D; ++c) event.position[c] = 0.5 * (p.position[b.i[k]][c] + p.position[b.j[k]][c]);
  event.tensile = tensile_mode(stress, strength);
  event.normal_stress = stress.normal;
  event.shear_stress = stress.shear;
  events_.push_back(event);
}

template <int D>
void Simulation<D>::break_bond(std::size_t k) {
  Bonds<D>& b = body_.bonds;
  if (!b.alive[k]) return;
  const Particles<D>& p = body_.particles;
  const auto i = b.i[k], j = b.j[k];
  if (work_.result.size() == b.size()) {
    // After a step: the leapfrog ledger counts a force's work over the step as the trapezoid
    // 1/2 (F_n + F_n+1) . dx, and the bond's F_n+1 is now zero, so of the energy U_n it held, 1/2 F_n . dx went
    // into motion and the rest is what the break releases. This keeps the ledger exact through a break.
    const BondResult<D>& r = work_.result[k];
    const double power = dot(r.force_j, p.velocity[j] - p.velocity[i]) + angular_dot(r.torque_i, p.angular_velocity[i]) +
                         angular_dot(r.torque_j, p.angular_velocity[j]);
    broken_energy_ += r.energy - 0.5 * dt_ * power;
  } else {
    broken_energy_ += body_.with_law_of(k, [&](const auto& law) {
      return law.evaluate(p.position[i], p.position[j], p.orientation[i], p.orientation[j], b.frame[k], b.rest_length[k])
          .energy;
    });
  }
  b.alive[k] = 0;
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
    ledger_.step = step_;
    ledger_.time = time();
    ledger_.kinetic_translation = s.kinetic_translation;
    ledger_.kinetic_rotation = s.kinetic_rotation;
    ledger_.elastic = elastic;
    ledger_.damping_dissipated = damping_sum_ - s.damping_correction - damping_start_;
    ledger_.external_work = external_sum_ - s.external_correction - external_start_;
    ledger_.broken_bonds = broken_energy_;
    ledger_.contact_work = contact_sum_ - s.contact_correction - contact_start_;
    ledger_.contact_elastic = contact_sums_.elastic;
    if (step_ == 0) ledger_.initial_total = ledger_.kinetic() + ledger_.elastic;
  }
  if (!breaking_.empty()) {
    // Removed after the step: the next force evaluation no longer sees them.
    ScopedPhase timer(timers_, Phase::fracture);
    for (const std::size_t k : breaking_) break_bond(k);
    breaking_.clear();
  }
  if (!(s.max_step_ratio <= 0.5)) {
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
    throw UnstableError(msg.str());
  }
  ++step_;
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
  return worst;
}

template <int D>
double Simulation<D>::lanczos_omega2(bool rotations, int* iterations) {
  Particles<D>& p = body_.particles;
  constexpr int R = DimTraits<D>::rotational_dofs;
  const int per = D + (rotations ? R : 0);
  std::vector<std::size_t> free;
  for (std::size_t a = 0; a < p.n_owned; ++a)
    if (motion_rule_[a] == kFreeParticle) free.push_back(a);
  const std::vector<Vec<D>> x0 = p.position;
  const std::vector<Orientation<D>> q0 = p.orientation;
  std::vector<Vec<D>> f_plus(p.n_owned);
  std::vector<AngularVector<D>> t_plus(p.n_owned);
  const double spacing = body_.length_scale;

  // y = M^-1/2 K M^-1/2 v by a central difference of the bond forces.
  auto apply = [&](const std::vector<double>& v, std::vector<double>& y) {
    double largest = 0.0;
    for (std::size_t n = 0; n < free.size(); ++n) {
      const std::size_t a = free[n];
      for (int c = 0; c < D; ++c) largest = std::max(largest, std::fabs(v[n * per + c]) / std::sqrt(p.mass[a]));
      for (int c = D; c < per; ++c)
        largest = std::max(largest, std::fabs(v[n * per + c]) * p.radius[a] / std::sqrt(p.inertia[a]));
    }
    const double eps = largest > 0.0 ? 1e-7 * spacing / largest : 1.0;
    for (int sign = 1; sign >= -1; sign -= 2) {
      for (std::size_t n = 0; n < free.size(); ++n) {
        const std::size_t a = free[n];
        const double h = sign * eps;
        for (int c = 0; c < D; ++c) p.position[a][c] = x0[a][c] + h * v[n * per + c] / std::sqrt(p.mass[a]);
        if (rotations) {
          if constexpr (D == 2) {
            p.orientation[a] = q0[a] + h * v[n * per + D] / std::sqrt(p.inertia[a]);
          } else {
            Vec3 phi;
            for (int c = 0; c < 3; ++c) phi[c] = h * v[n * per + D + c] / std::sqrt(p.inertia[a]);
            p.orientation[a] = quat_from_rotation_vector(phi) * q0[a];
          }
        }
      }
      compute_bond_forces(false);
      if (sign == 1) {
        std::copy(p.force.begin(), p.force.begin() + p.n_owned, f_plus.begin());
        std::copy(p.torque.begin(), p.torque.begin() + p.n_owned, t_plus.begin());
      }
    }
    for (std::size_t n = 0; n < free.size(); ++n) {
      const std::size_t a = free[n];
      const Vec<D> kx = (-0.5 / eps) * (f_plus[a] - p.force[a]);
      for (int c = 0; c < D; ++c) y[n * per + c] = kx[c] / std::sqrt(p.mass[a]);
      if (rotations) {
        if constexpr (D == 2) {
          y[n * per + D] = (-0.5 / eps) * (t_plus[a] - p.torque[a]) / std::sqrt(p.inertia[a]);
        } else {
          const Vec3 kr = (-0.5 / eps) * (t_plus[a] - p.torque[a]);
          for (int c = 0; c < 3; ++c) y[n * per + D + c] = kr[c] / std::sqrt(p.inertia[a]);
        }
      }
    }
  };
  const LanczosResult r = lanczos_largest(free.size() * static_cast<std::size_t>(per), apply);
  p.position = x0;
  p.orientation = q0;
  compute_bond_forces(false);
  if (iterations) *iterations = r.iterations;
  return r.largest;
}

template <int D>
StepBound Simulation<D>::step_bound(bool with_lanczos) {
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
    b.lanczos_translation = critical(lanczos_omega2(false, &it_trans));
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

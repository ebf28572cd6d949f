#include "run/parts/boundaries.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include "model/errors.hpp"
#include "scene/raster_geometry.hpp"

namespace numfrac {
namespace {

template <int D>
bool in_group(const Body<D>& body, std::size_t a, std::size_t g) {
  return body.group_sets.contains(body.particles.group_set[a], g);
}

// x over the step: the damped kick of a dof of `mass` under `load` (leapfrog.hpp's rule).
const char* const kTranslationKeys[] = {"x", "y", "z"};
const char* const kRotationKeys[] = {"rx", "ry", "rz"};

// Solves the n x n system a x = b in place (partial pivoting; n <= 3).
void solve_small(std::array<std::array<double, 3>, 3> a, std::array<double, 3>& b, int n) {
  for (int k = 0; k < n; ++k) {
    int pivot = k;
    for (int i = k + 1; i < n; ++i)
      if (std::fabs(a[static_cast<std::size_t>(i)][static_cast<std::size_t>(k)]) >
          std::fabs(a[static_cast<std::size_t>(pivot)][static_cast<std::size_t>(k)]))
        pivot = i;
    std::swap(a[static_cast<std::size_t>(k)], a[static_cast<std::size_t>(pivot)]);
    std::swap(b[static_cast<std::size_t>(k)], b[static_cast<std::size_t>(pivot)]);
    for (int i = k + 1; i < n; ++i) {
      const auto I = static_cast<std::size_t>(i), K = static_cast<std::size_t>(k);
      const double f = a[I][K] / a[K][K];
      for (int j = k; j < n; ++j) a[I][static_cast<std::size_t>(j)] -= f * a[K][static_cast<std::size_t>(j)];
      b[I] -= f * b[K];
    }
  }
  for (int k = n - 1; k >= 0; --k) {
    const auto K = static_cast<std::size_t>(k);
    for (int j = k + 1; j < n; ++j) b[K] -= a[K][static_cast<std::size_t>(j)] * b[static_cast<std::size_t>(j)];
    b[K] /= a[K][K];
  }
}

}  // namespace

template <int D>
void Boundaries<D>::build(const Scene& scene, const Body<D>& body) {
  groups_ = scene.groups;
  for (const MaterialSpec& m : scene.materials) damping_of_material_.push_back(m.damping);
  for (int k = 0; k < D; ++k) gravity_[k] = scene.gravity[k];
  for (int pass = 0; pass < 2; ++pass) {
    const auto wanted = pass == 0 ? GroupSpec::Kind::fixed : GroupSpec::Kind::velocity;
    for (std::size_t g = 0; g < groups_.size(); ++g)
      if (groups_[g].kind == wanted) prescribed_group_.push_back(g);
  }
  prescribed_velocity_.resize(prescribed_group_.size());
  group_slots_ = prescribed_group_.size();
  columns_ = scene.shape.columns;
  for (std::size_t g = 0; g < groups_.size(); ++g) {
    const GroupSpec& spec = groups_[g];
    if (spec.kind == GroupSpec::Kind::controlled) {
      ControlledGroup c;
      c.group = g;
      c.report.group = g;
      controlled_.push_back(c);
    }
    if (spec.kind != GroupSpec::Kind::force) continue;
    Vec<D> f{};
    for (int k = 0; k < D; ++k) f[k] = spec.force[k] / static_cast<double>(body.group_size[g]);
    applied_.per_particle.push_back(f);
  }
  // Per set of groups (the body's table, the same on every rank and kept through migrations): its applied
  // loads in the scene's order, its prescribed index (the first fixed, then the first velocity group; as
  // assign() numbers them) and its controlled groups.
  std::vector<std::uint32_t> force_index(groups_.size(), kFreeParticle),
      prescribed_index(groups_.size(), kFreeParticle);
  for (std::size_t g = 0, f = 0; g < groups_.size(); ++g)
    if (groups_[g].kind == GroupSpec::Kind::force) force_index[g] = static_cast<std::uint32_t>(f++);
  for (std::size_t k = 0; k < prescribed_group_.size(); ++k)
    prescribed_index[prescribed_group_[k]] = static_cast<std::uint32_t>(k);
  const GroupSets& sets = body.group_sets;
  applied_.first.assign(1, 0);
  prescribed_of_set_.assign(sets.size(), kFreeParticle);
  controlled_of_set_.assign(sets.size(), {});
  for (std::uint32_t s = 0; s < sets.size(); ++s) {
    for (const std::uint32_t g : sets.groups(s)) {
      if (force_index[g] != kFreeParticle) applied_.index.push_back(force_index[g]);
      prescribed_of_set_[s] = std::min(prescribed_of_set_[s], prescribed_index[g]);
    }
    applied_.first.push_back(static_cast<std::uint32_t>(applied_.index.size()));
    for (std::size_t k = 0; k < controlled_.size(); ++k)
      if (sets.contains(s, controlled_[k].group)) controlled_of_set_[s].push_back(k);
  }
}

template <int D>
Boundaries<D>::Boundaries(const Scene& scene, const Body<D>& body) {
  build(scene, body);
  const std::string conflict = assign(body);
  if (!conflict.empty()) throw InputError(scene.file + ": " + conflict);
  set_up_controlled(body, nullptr);
}

template <int D>
Boundaries<D>::Boundaries(const Scene& scene, const Body<D>& body, const Halo<D>& halo) {
  build(scene, body);
  std::string conflict = assign(body);
  const auto [worst, rank] = halo.max_and_rank(conflict.empty() ? 0.0 : 1.0);
  if (worst > 0.0) {
    halo.broadcast(conflict, rank);
    throw InputError(scene.file + ": " + conflict);
  }
  set_up_controlled(body, &halo);
}

template <int D>
std::string Boundaries<D>::assign(const Body<D>& body) {
  const Particles<D>& p = body.particles;
  motion_rule_.resize(p.size());
  for (std::size_t a = 0; a < p.size(); ++a) motion_rule_[a] = prescribed_of_set_[p.group_set[a]];
  // Velocity groups from map fields: a prescribed index per particle, after the groups' own.
  prescribed_group_.resize(group_slots_);
  prescribed_velocity_.resize(group_slots_);
  field_velocity_.clear();
  for (std::size_t a = 0; a < p.size(); ++a) {
    const std::uint32_t rule = motion_rule_[a];
    if (rule == kFreeParticle) continue;
    const GroupSpec& g = groups_[prescribed_group_[rule]];
    if (g.kind != GroupSpec::Kind::velocity || !(g.velocity_field[0] || g.velocity_field[1] || g.velocity_field[2]))
      continue;
    motion_rule_[a] = static_cast<std::uint32_t>(prescribed_group_.size());
    prescribed_group_.push_back(prescribed_group_[rule]);
    field_velocity_.push_back(field_velocity_at(g, p.initial_position[a]));
    prescribed_velocity_.push_back(prescribed_velocity_[rule] + field_velocity_.back());
  }
  motion_.clear();
  combination_.clear();
  translation_owner_.clear();
  rotation_owner_.clear();
  for (ControlledGroup& c : controlled_) c.members.clear();
  if (controlled_.empty()) return {};
  std::string conflict;
  auto particle_text = [&](std::size_t a) {
    std::ostringstream s;
    s << "particle " << p.global_id[a] << " at (";
    for (int k = 0; k < D; ++k) s << (k ? ", " : "") << p.position[a][k];
    s << ") m";
    return s.str();
  };
  std::map<std::vector<std::size_t>, std::uint32_t> combination_index;
  for (std::size_t a = 0; a < p.size(); ++a) {
    const std::vector<std::size_t>& combo = controlled_of_set_[p.group_set[a]];
    if (combo.empty()) continue;
    if (a < p.n_owned)
      for (const std::size_t k : combo) controlled_[k].members.push_back(a);
    if (motion_rule_[a] != kFreeParticle && conflict.empty()) {
      const std::size_t legacy = prescribed_group_[motion_rule_[a]];
      conflict = "groups '" + groups_[legacy].name + "' and '" + groups_[controlled_[combo[0]].group].name +
                 "' both control " + particle_text(a) + " (" +
                 (groups_[legacy].kind == GroupSpec::Kind::fixed ? "fixed = true" : "velocity") +
                 " controls every component): a component is controlled by one group at most";
    }
    auto [it, inserted] = combination_index.try_emplace(combo, static_cast<std::uint32_t>(motion_.size()));
    if (inserted) {
      std::array<int, D> t_owner;
      std::array<int, R> r_owner;
      t_owner.fill(-1);
      r_owner.fill(-1);
      for (const std::size_t k : combo) {
        const GroupSpec& g = groups_[controlled_[k].group];
        if (g.rigid && combo.size() > 1 && conflict.empty())
          conflict = "groups '" + groups_[controlled_[combo[0]].group].name + "' and '" +
                     groups_[controlled_[combo[1]].group].name + "' both control " + particle_text(a) + " ('" + g.name +
                     "' moves as one rigid body and controls every component): a component is controlled " +
                     "by one group at most";
        for (int c = 0; c < D; ++c) {
          if (g.translation[static_cast<std::size_t>(c)].mode == ControlMode::free && !g.rigid) continue;
          if (t_owner[static_cast<std::size_t>(c)] >= 0 && conflict.empty())
            conflict = "groups '" +
                       groups_[controlled_[static_cast<std::size_t>(t_owner[static_cast<std::size_t>(c)])].group].name +
                       "' and '" + g.name + "' both control component " + kTranslationKeys[c] + " of " +
                       particle_text(a) + ": a component is controlled by one group at most";
          t_owner[static_cast<std::size_t>(c)] = static_cast<int>(k);
        }
        for (int c = 0; c < R; ++c) {
          if (rotation_control(g, c).mode == ControlMode::free && !g.rigid) continue;
          if (r_owner[static_cast<std::size_t>(c)] >= 0 && conflict.empty())
            conflict = "groups '" +
                       groups_[controlled_[static_cast<std::size_t>(r_owner[static_cast<std::size_t>(c)])].group].name +
                       "' and '" + g.name + "' both control component " + kRotationKeys[D == 2 ? 2 : c] + " of " +
                       particle_text(a) + ": a component is controlled by one group at most";
          r_owner[static_cast<std::size_t>(c)] = static_cast<int>(k);
        }
      }
      motion_.emplace_back();
      combination_.push_back(combo);
      translation_owner_.push_back(t_owner);
      rotation_owner_.push_back(r_owner);
    }
    if (motion_rule_[a] == kFreeParticle) motion_rule_[a] = first_controlled() + it->second;
  }
  return conflict;
}

template <int D>
bool Boundaries<D>::needs_sums(const ControlledGroup& c) const {
  const GroupSpec& g = groups_[c.group];
  if (g.rigid) return true;
  for (int k = 0; k < D; ++k)
    if (g.translation[static_cast<std::size_t>(k)].mode == ControlMode::force) return true;
  for (int k = 0; k < R; ++k)
    if (rotation_control(g, k).mode == ControlMode::force) return true;
  return false;
}

template <int D>
void Boundaries<D>::set_up_controlled(const Body<D>& body, const Halo<D>* halo) {
  const Particles<D>& p = body.particles;
  auto sum = [&](const std::vector<double>& terms) {
    return halo ? halo->reproducible_sum(terms) : numfrac::reproducible_sum(terms, nullptr);
  };
  // Per scene group: the mass centroid of the initial positions (initial rigid rotations, controlled groups).
  initial_center_.assign(groups_.size(), Vec<D>{});
  for (std::size_t g = 0; g < groups_.size(); ++g) {
    const GroupSpec& spec = groups_[g];
    const bool centroid_needed = spec.kind == GroupSpec::Kind::controlled ||
                                 (spec.kind == GroupSpec::Kind::initial_velocity && !spec.rotation_center &&
                                  norm(spec.initial_angular_velocity) > 0.0);
    if (!centroid_needed) continue;
    std::vector<double> m_terms;
    std::array<std::vector<double>, D> x_terms;
    for (std::size_t a = 0; a < p.n_owned; ++a) {
      if (!in_group(body, a, g)) continue;
      m_terms.push_back(p.mass[a]);
      for (int k = 0; k < D; ++k) x_terms[static_cast<std::size_t>(k)].push_back(p.mass[a] * p.initial_position[a][k]);
    }
    const double mass = sum(m_terms);
    for (int k = 0; k < D; ++k)
      initial_center_[g][k] = mass > 0.0 ? sum(x_terms[static_cast<std::size_t>(k)]) / mass : 0.0;
  }
  for (ControlledGroup& c : controlled_) {
    std::vector<double> m_terms, i_terms, g_terms;
    for (const std::size_t a : c.members) {
      m_terms.push_back(p.mass[a]);
      i_terms.push_back(p.inertia[a]);
      g_terms.push_back(p.mass[a] * damping_of_material_[p.material[a]]);
    }
    c.mass = sum(m_terms);
    c.particle_inertia = sum(i_terms);
    c.initial_center = initial_center_[c.group];
    // The group's damping: its members' mass-weighted mean (the rate of C = g M over the group).
    c.damping = c.mass > 0.0 ? sum(g_terms) / c.mass : 0.0;
    c.report.center = c.initial_center;
  }
}

template <int D>
void Boundaries<D>::set_initial_velocities(Body<D>& body) const {
  Particles<D>& q = body.particles;
  // The body may arrive moving (an imported file's velocities). Fixed and velocity groups win: their members
  // start at rest, as without a file. Then each initial-velocity group sets its members' motion, in the scene's
  // order (a later group over an earlier one).
  for (std::size_t a = 0; a < q.size(); ++a)
    if (!free(a)) {
      q.velocity[a] = Vec<D>{};
      q.angular_velocity[a] = Ang{};
    }
  for (std::size_t g = 0; g < groups_.size(); ++g) {
    const GroupSpec& spec = groups_[g];
    if (spec.kind != GroupSpec::Kind::initial_velocity) continue;
    const bool spins = norm(spec.initial_angular_velocity) > 0.0;
    Vec<D> center{};
    for (int k = 0; k < D; ++k) center[k] = spec.rotation_center ? (*spec.rotation_center)[k] : initial_center_[g][k];
    for (std::size_t a = 0; a < q.size(); ++a) {
      if (!in_group(body, a, g) || !free(a)) continue;
      for (int c = 0; c < D; ++c)
        q.velocity[a][c] =
            spec.initial_velocity[c] + spec.initial_strain_rate[c] * (q.position[a][c] - spec.strain_rate_origin[c]);
      q.velocity[a] += field_velocity_at(spec, q.initial_position[a]);
      if (!spins) {
        q.angular_velocity[a] = Ang{};
        continue;
      }
      // Rigid rotation: v += omega x (x - x0), and every particle spins at omega.
      const Vec<D> r = q.position[a] - center;
      if constexpr (D == 2) {
        const double w = spec.initial_angular_velocity[2];
        q.velocity[a] += Vec<D>{{-w * r[1], w * r[0]}};
        q.angular_velocity[a] = w;
      } else {
        q.velocity[a] += cross(spec.initial_angular_velocity, r);
        q.angular_velocity[a] = spec.initial_angular_velocity;
      }
    }
  }
}

template <int D>
void Boundaries<D>::update(double t_mid) {
  for (std::size_t k = 0; k < prescribed_group_.size(); ++k) {
    const GroupSpec& g = groups_[prescribed_group_[k]];
    Vec<D> v{};
    if (g.kind == GroupSpec::Kind::velocity) {
      const double wave = std::sin(2.0 * M_PI * g.frequency * t_mid + g.phase);
      for (int c = 0; c < D; ++c) v[c] = g.velocity[c] + g.velocity_amplitude[c] * wave;
    }
    if (k >= group_slots_) v += field_velocity_[k - group_slots_];
    prescribed_velocity_[k] = v;
  }
}

template <int D>
Vec<D> Boundaries<D>::field_velocity_at(const GroupSpec& g, const Vec<D>& initial_position) const {
  Vec<D> v{};
  if (!columns_) return v;
  Vec3 x{};
  for (int c = 0; c < D; ++c) x[c] = initial_position[c];
  // The reader checked that every field has data under all the ice.
  for (int c = 0; c < D; ++c)
    if (const std::optional<std::size_t> f = g.velocity_field[static_cast<std::size_t>(c)])
      v[c] = columns_->field_at(*f, x).value_or(0.0);
  return v;
}

template <int D>
void Boundaries<D>::update(const Body<D>& body, const Halo<D>& halo, double t, double dt,
                           const std::vector<Vec<D>>* contact_force, const std::vector<Ang>* contact_torque,
                           const std::vector<Vec<D>>* field_force) {
  update(t + 0.5 * dt);
  if (controlled_.empty()) return;
  const Particles<D>& p = body.particles;
  // Every controlled group's sums over its members, in one batch of reproducible sums (two collectives per
  // step in all): force and torque, and for a rigid group the first and second mass moments and the moment of
  // the forces, all about the initial centroid.
  constexpr std::size_t inertia_terms = D == 2 ? 1 : 6;
  auto quantities_of = [&](const ControlledGroup& c) -> std::size_t {
    if (!needs_sums(c)) return 0;
    return D + R + (groups_[c.group].rigid ? D + R + inertia_terms : 0);
  };
  std::size_t quantities = 0;
  for (const ControlledGroup& c : controlled_) quantities += quantities_of(c);
  sum_terms_.resize(quantities);
  for (std::vector<double>& v : sum_terms_) v.clear();
  std::size_t base = 0;
  for (const ControlledGroup& c : controlled_) {
    const std::size_t q = quantities_of(c);
    if (q == 0) continue;
    const bool rigid = groups_[c.group].rigid;
    std::vector<double>* const terms = sum_terms_.data() + base;
    for (std::size_t k = 0; k < q; ++k) terms[k].reserve(c.members.size());
    for (const std::size_t a : c.members) {
      const double m = p.mass[a];
      Vec<D> f = p.force[a] + m * gravity_;
      // An empty gather holds no contact loads (Contacts::evaluate): zero, added as the gather's zeros were.
      if (contact_force) f += contact_force->empty() ? Vec<D>{} : (*contact_force)[a];
      if (field_force) f += (*field_force)[a];
      for (std::uint32_t k = applied_.first[p.group_set[a]]; k < applied_.first[p.group_set[a] + 1]; ++k)
        f += applied_.per_particle[applied_.index[k]];
      Ang tq = p.torque[a];
      if (contact_torque) tq += contact_torque->empty() ? Ang{} : (*contact_torque)[a];
      std::size_t n = 0;
      for (int k = 0; k < D; ++k) terms[n++].push_back(f[k]);
      for (int k = 0; k < R; ++k) terms[n++].push_back(detail::component(tq, k));
      if (!rigid) continue;
      const Vec<D> r = p.position[a] - c.initial_center;
      for (int k = 0; k < D; ++k) terms[n++].push_back(m * r[k]);
      if constexpr (D == 2) {
        terms[n++].push_back(cross(r, f));
        terms[n++].push_back(m * dot(r, r));
      } else {
        const Vec3 rf = cross(r, f);
        for (int k = 0; k < 3; ++k) terms[n++].push_back(rf[k]);
        for (const auto& [i, j] : {std::pair{0, 0}, {1, 1}, {2, 2}, {0, 1}, {0, 2}, {1, 2}})
          terms[n++].push_back(m * r[i] * r[j]);
      }
    }
    base += q;
  }
  halo.reproducible_sums(sum_terms_, sums_);
  base = 0;
  for (ControlledGroup& c : controlled_) {
    const GroupSpec& g = groups_[c.group];
    const bool rigid = g.rigid;
    Vec<D> force{}, first_moment{};
    std::array<double, R> torque{}, force_moment{};
    std::array<double, inertia_terms> second_moment{};
    if (const std::size_t q = quantities_of(c); q > 0) {
      const double* total = sums_.data() + base;
      base += q;
      for (int k = 0; k < D; ++k) force[k] = *total++;
      for (int k = 0; k < R; ++k) torque[static_cast<std::size_t>(k)] = *total++;
      if (rigid) {
        for (int k = 0; k < D; ++k) first_moment[k] = *total++;
        for (int k = 0; k < R; ++k) force_moment[static_cast<std::size_t>(k)] = *total++;
        for (std::size_t k = 0; k < inertia_terms; ++k) second_moment[k] = *total++;
      }
    }
    c.report.member_force = force;
    ControlledMotion<D>& motion = c.motion;
    const double h = 0.5 * c.damping * dt;
    if (!rigid) {
      for (int k = 0; k < D; ++k) {
        const ComponentControl& ctl = g.translation[static_cast<std::size_t>(k)];
        auto& rule = motion.translation[static_cast<std::size_t>(k)];
        switch (ctl.mode) {
          case ControlMode::free: rule = ComponentRule::free; break;
          case ControlMode::fixed:
            rule = ComponentRule::velocity;
            motion.translation_value[k] = 0.0;
            break;
          case ControlMode::velocity:
            rule = ComponentRule::velocity;
            motion.translation_value[k] = ctl.value(t + 0.5 * dt);
            break;
          case ControlMode::displacement:
            rule = ComponentRule::target;
            motion.translation_value[k] = ctl.value(t + dt);
            break;
          case ControlMode::force:
            // The members move as one in this component: the group's mass under the control and their forces.
            rule = ComponentRule::velocity;
            c.velocity[k] =
                damped_controlled_velocity(ctl, t, dt, 0.0, 0.0, c.velocity[k], c.mass, force[k], c.damping);
            motion.translation_value[k] = c.velocity[k];
            break;
        }
      }
      for (int k = 0; k < R; ++k) {
        const auto K = static_cast<std::size_t>(k);
        const ComponentControl& ctl = rotation_control(g, k);
        c.report.member_moment[K] = torque[K];
        if (ctl.mode == ControlMode::free) {
          motion.rotation[K] = ComponentRule::free;
          continue;
        }
        motion.rotation[K] = ComponentRule::velocity;
        double w = 0.0;
        if (ctl.mode == ControlMode::velocity) w = ctl.value(t + 0.5 * dt);
        else if (ctl.mode == ControlMode::displacement) w = (ctl.value(t + dt) - ctl.value(t)) / dt;
        else if (ctl.mode == ControlMode::force)
          w = damped_controlled_velocity(ctl, t, dt, 0.0, 0.0, c.spin[K], c.particle_inertia, torque[K], c.damping);
        c.spin[K] = w;
        c.rotation[K] += dt * w;
        motion.rotation_value[K] = w;
      }
      c.report.velocity = c.velocity;
      c.report.spin = c.spin;
      c.report.rotation = c.rotation;
      continue;
    }
    // A rigid group: centroid, moment of the forces and inertia about it.
    const Vec<D> d = (1.0 / c.mass) * first_moment;
    const Vec<D> center = c.initial_center + d;
    std::array<double, R> moment{};
    std::array<std::array<double, 3>, 3> inertia{};
    if constexpr (D == 2) {
      moment[0] = torque[0] + force_moment[0] - cross(d, force);
      inertia[0][0] = c.particle_inertia + second_moment[0] - c.mass * dot(d, d);
    } else {
      const Vec3 about = cross(d, force);
      for (int k = 0; k < 3; ++k)
        moment[static_cast<std::size_t>(k)] =
            torque[static_cast<std::size_t>(k)] + force_moment[static_cast<std::size_t>(k)] - about[k];
      // J = sum I_a 1 + sum m (|r|^2 1 - r r^T), shifted from the initial centroid to the centroid.
      const std::array<std::array<double, 3>, 3> s = {{{second_moment[0], second_moment[3], second_moment[4]},
                                                       {second_moment[3], second_moment[1], second_moment[5]},
                                                       {second_moment[4], second_moment[5], second_moment[2]}}};
      const double trace = s[0][0] + s[1][1] + s[2][2];
      for (std::size_t i = 0; i < 3; ++i)
        for (std::size_t j = 0; j < 3; ++j)
          inertia[i][j] = (i == j ? c.particle_inertia + trace - c.mass * dot(d, d) : 0.0) - s[i][j] +
                          c.mass * d[static_cast<int>(i)] * d[static_cast<int>(j)];
    }
    for (int k = 0; k < D; ++k)
      c.velocity[k] = damped_controlled_velocity(g.translation[static_cast<std::size_t>(k)], t, dt, c.initial_center[k],
                                                 center[k], c.velocity[k], c.mass, force[k], c.damping);
    // Rotation: the prescribed components given; the others from their angular momentum, L += dt (M + moment)
    // (damped), and J w = L on their rows.
    std::array<double, 3> applied_moment{};
    for (int k = 0; k < R; ++k) {
      const ComponentControl& ctl = rotation_control(g, k);
      if (ctl.mode == ControlMode::force) applied_moment[static_cast<std::size_t>(k)] = ctl.value(t);
    }
    if constexpr (D == 3) {
      if (g.moment_in_body_frame) {
        const Vec3 m = rotate(c.orientation, Vec3{{applied_moment[0], applied_moment[1], applied_moment[2]}});
        for (int k = 0; k < 3; ++k) applied_moment[static_cast<std::size_t>(k)] = m[k];
      }
    }
    std::array<int, R> free_rows{};
    int n_free = 0;
    std::array<double, R> w = c.spin;
    for (int k = 0; k < R; ++k) {
      const auto K = static_cast<std::size_t>(k);
      const ComponentControl& ctl = rotation_control(g, k);
      if (ctl.mode == ControlMode::free || ctl.mode == ControlMode::force) {
        c.angular_momentum[K] = ((1.0 - h) * c.angular_momentum[K] + dt * (applied_moment[K] + moment[K])) / (1.0 + h);
        free_rows[static_cast<std::size_t>(n_free++)] = k;
      } else {
        w[K] = controlled_velocity(ctl, t, dt, 0.0, c.rotation[K], w[K], 1.0, 0.0);
      }
    }
    if (n_free > 0) {
      std::array<std::array<double, 3>, 3> a{};
      std::array<double, 3> b{};
      for (int i = 0; i < n_free; ++i) {
        const auto I = static_cast<std::size_t>(i), row = static_cast<std::size_t>(free_rows[I]);
        b[I] = c.angular_momentum[row];
        for (int k = 0; k < R; ++k) {
          const auto K = static_cast<std::size_t>(k);
          bool is_free = false;
          for (int j = 0; j < n_free; ++j) is_free = is_free || free_rows[static_cast<std::size_t>(j)] == k;
          if (!is_free) b[I] -= inertia[row][K] * w[K];
        }
        for (int j = 0; j < n_free; ++j)
          a[I][static_cast<std::size_t>(j)] =
              inertia[row][static_cast<std::size_t>(free_rows[static_cast<std::size_t>(j)])];
      }
      solve_small(a, b, n_free);
      for (int i = 0; i < n_free; ++i)
        w[static_cast<std::size_t>(free_rows[static_cast<std::size_t>(i)])] = b[static_cast<std::size_t>(i)];
    }
    // The prescribed rows' angular momentum follows their motion (L = J w).
    for (int k = 0; k < R; ++k) {
      const auto K = static_cast<std::size_t>(k);
      const ControlMode mode = rotation_control(g, k).mode;
      if (mode == ControlMode::free || mode == ControlMode::force) continue;
      double l = 0.0;
      for (int j = 0; j < R; ++j) l += inertia[K][static_cast<std::size_t>(j)] * w[static_cast<std::size_t>(j)];
      c.angular_momentum[K] = l;
    }
    c.spin = w;
    for (int k = 0; k < R; ++k) c.rotation[static_cast<std::size_t>(k)] += dt * w[static_cast<std::size_t>(k)];
    motion.rigid = true;
    motion.center = center;
    motion.center_step = dt * c.velocity;
    if constexpr (D == 2) {
      const double cs = std::cos(dt * w[0]), sn = std::sin(dt * w[0]);
      motion.turn = {cs, -sn, sn, cs};
      motion.spin_rate = w[0];
    } else {
      const Vec3 spin{{w[0], w[1], w[2]}};
      const Quat turn = quat_from_rotation_vector(dt * spin);
      for (int j = 0; j < 3; ++j) {
        Vec3 e{};
        e[j] = 1.0;
        const Vec3 column = rotate(turn, e);
        for (int i = 0; i < 3; ++i) motion.turn[static_cast<std::size_t>(i * 3 + j)] = column[i];
      }
      motion.spin_rate = spin;
      detail::advance_orientation(c.orientation, spin, dt);
    }
    c.report.center = center;
    c.report.velocity = c.velocity;
    c.report.member_moment = moment;
    c.report.rotation = c.rotation;
    c.report.spin = c.spin;
  }
  // Each combination of groups on this rank: its groups' motions, component by component.
  for (std::size_t e = 0; e < motion_.size(); ++e) {
    const std::vector<std::size_t>& combo = combination_[e];
    if (combo.size() == 1) {
      motion_[e] = controlled_[combo[0]].motion;
      continue;
    }
    ControlledMotion<D>& m = motion_[e];
    m = ControlledMotion<D>{};
    for (int k = 0; k < D; ++k) {
      const int owner = translation_owner_[e][static_cast<std::size_t>(k)];
      if (owner < 0) continue;
      const ControlledMotion<D>& from = controlled_[static_cast<std::size_t>(owner)].motion;
      m.translation[static_cast<std::size_t>(k)] = from.translation[static_cast<std::size_t>(k)];
      m.translation_value[k] = from.translation_value[k];
    }
    for (int k = 0; k < R; ++k) {
      const int owner = rotation_owner_[e][static_cast<std::size_t>(k)];
      if (owner < 0) continue;
      const ControlledMotion<D>& from = controlled_[static_cast<std::size_t>(owner)].motion;
      m.rotation[static_cast<std::size_t>(k)] = from.rotation[static_cast<std::size_t>(k)];
      m.rotation_value[static_cast<std::size_t>(k)] = from.rotation_value[static_cast<std::size_t>(k)];
    }
  }
}

template <int D>
const typename Boundaries<D>::GroupState* Boundaries<D>::controlled_state(const std::string& name) const {
  for (const ControlledGroup& c : controlled_)
    if (groups_[c.group].name == name) return &c.report;
  return nullptr;
}

template class Boundaries<2>;
template class Boundaries<3>;

}  // namespace numfrac

#include "run/parts/rigid_boundaries.hpp"

#include <cmath>
#include <sstream>
#include <tuple>

#include "model/errors.hpp"

namespace numfrac {

namespace {
bool moves_with_mass(const ComponentControl& c) { return c.mode == ControlMode::free || c.mode == ControlMode::force; }
// v(-dt/2) of a component: its prescribed velocity, its initial velocity (free, force) or 0.
double start_velocity(const ComponentControl& c, double initial) {
  if (c.mode == ControlMode::velocity) return c.value(0.0);
  return moves_with_mass(c) ? initial : 0.0;
}
}  // namespace

template <int D>
RigidBoundaries<D>::RigidBoundaries(const Scene& scene, const Body<D>& body, const Halo<D>& halo) {
  auto add = [&](const std::string& name, const std::array<ComponentControl, 3>& translation,
                 const std::array<ComponentControl, 3>* rotation, std::optional<double> mass, const Vec3& point,
                 const Vec3& initial_velocity, RigidSurface<D> surface) {
    State s;
    s.mass = mass ? *mass : 0.0;
    for (int c = 0; c < D; ++c) {
      Dof& d = s.translation[c];
      d.control = translation[c];
      d.x0 = d.x = point[c];
      d.v = start_velocity(d.control, initial_velocity[c]);
      dynamic_ = dynamic_ || moves_with_mass(d.control);
    }
    for (std::size_t c = 0; c < s.rotation.size(); ++c) {
      Dof& d = s.rotation[c];
      d.control = rotation ? (*rotation)[D == 2 ? 2 : c] : ComponentControl{ControlMode::fixed, {}};
      d.v = start_velocity(d.control, 0.0);
      dynamic_ = dynamic_ || moves_with_mass(d.control);
    }
    // Solid disc (2D, per its mass) 1/2 M R^2, solid sphere 2/5 M R^2: the inertia of a free or moment-controlled
    // rotation.
    s.inertia = (D == 2 ? 0.5 : 0.4) * s.mass * surface.radius * surface.radius;
    surface.mass = s.mass;
    names_.push_back(name);
    states_.push_back(s);
    surfaces_.push_back(surface);
    publish(surfaces_.size() - 1);
  };
  for (const WallSpec& w : scene.walls) {
    RigidSurface<D> s;
    for (int c = 0; c < D; ++c) s.normal[c] = w.normal[c];
    s.friction = w.friction;
    if (w.height_field) {
      s.shape = RigidSurface<D>::Shape::height_field;
      s.height_field = w.height_field.get();
      beds_.push_back(w.height_field);
    }
    add(w.name, w.translation, nullptr, w.mass, w.point, w.initial_velocity, s);
  }
  for (const IndenterSpec& in : scene.indenters) {
    RigidSurface<D> s;
    s.shape =
        in.shape == IndenterSpec::Shape::sphere ? RigidSurface<D>::Shape::sphere : RigidSurface<D>::Shape::cylinder;
    for (int c = 0; c < D; ++c) s.normal[c] = in.axis[c];
    s.radius = in.radius;
    s.friction = in.friction;
    add(in.name, in.translation, in.shape == IndenterSpec::Shape::sphere ? &in.rotation : nullptr, in.mass, in.center,
        in.initial_velocity, s);
  }
  const std::size_t n = surfaces_.size();
  position_at_force_.resize(n);
  velocity_at_force_.resize(n);
  force_.assign(n, Vec<D>{});
  moment_.assign(n, AngularVector<D>{});
  for (std::size_t b = 0; b < n; ++b) {
    position_at_force_[b] = surfaces_[b].point;
    velocity_at_force_[b] = surfaces_[b].velocity;
  }
  // An indenter placed into the body: the first contact would fire the particles off. Named with the particle
  // that overlaps it most (of the whole body).
  const Particles<D>& p = body.particles;
  // Likewise a raster bed (a height field) that the body's base sinks into.
  for (std::size_t b = 0; b < n; ++b) {
    const bool bed = surfaces_[b].shape == RigidSurface<D>::Shape::height_field;
    if (!is_indenter(b) && !bed) continue;
    const RigidSurface<D>& s = surfaces_[b];
    double worst = 0.0;
    std::size_t who = 0;
    for (std::size_t a = 0; a < p.n_owned; ++a) {
      double ratio = 0.0;
      if (bed) {
        ratio = (p.radius[a] - s.height_field->gap(p.position[a])) / p.radius[a];
      } else {
        Vec<D> d = p.position[a] - s.point;
        if (s.shape == RigidSurface<D>::Shape::cylinder) d = d - dot(d, s.normal) * s.normal;
        ratio = (s.radius + p.radius[a] - norm(d)) / p.radius[a];
      }
      if (ratio > worst) {
        worst = ratio;
        who = a;
      }
    }
    int rank = 0;
    std::tie(worst, rank) = halo.max_and_rank(worst);
    if (worst <= kStartOverlapTolerance) continue;
    std::string text;
    if (halo.rank() == rank) {
      std::ostringstream msg;
      msg << scene.file << (bed ? ": key 'bed.lowered': the bed" : ": key 'indenters." + names_[b] + "': the indenter")
          << " starts overlapping the body: particle " << p.global_id[who] << " at (";
      for (int c = 0; c < D; ++c) msg << (c ? ", " : "") << p.position[who][c];
      msg << ") m lies " << worst * p.radius[who] << " m = " << worst << " of its radius inside it (at most "
          << kStartOverlapTolerance << " allowed); "
          << (bed ? "lower the bed (lowered, m) to at least the largest particle radius"
                  : "move center or change radius so that it starts touching or apart");
      text = msg.str();
    }
    halo.broadcast(text, rank);
    throw InputError(text);
  }
}

template <int D>
void RigidBoundaries<D>::publish(std::size_t b) {
  const State& s = states_[b];
  RigidSurface<D>& surface = surfaces_[b];
  for (int c = 0; c < D; ++c) {
    surface.point[c] = s.translation[c].x;
    surface.velocity[c] = s.translation[c].v;
  }
  if (surface.shape == RigidSurface<D>::Shape::sphere) {
    if constexpr (D == 2) surface.angular_velocity = s.rotation[0].v;
    else
      for (int c = 0; c < 3; ++c) surface.angular_velocity[c] = s.rotation[c].v;
  }
}

template <int D>
void RigidBoundaries<D>::advance(const std::vector<RigidContactOut<D>>& contact, const Halo<D>& halo, std::int64_t step,
                                 double dt, bool measure, LeapfrogSums& sums) {
  constexpr std::size_t width = kRigidTermWidth<D>;
  const double t = static_cast<double>(step) * dt, t_next = static_cast<double>(step + 1) * dt;
  // On several ranks the reduction costs collectives: only when the motion needs it or the step is measured.
  const bool reduce = dynamic_ || measure || !halo.distributed();
  const bool book = halo.rank() == 0;
  // Column k of each body's per-particle rows, summed to the same bits whatever their order or rank: every
  // column of every body in one batch (two collectives in all on several ranks).
  std::vector<double> column_sums;
  if (reduce) {
    std::vector<std::vector<double>> columns(surfaces_.size() * width);
    for (std::size_t b = 0; b < surfaces_.size(); ++b) {
      const std::vector<double>& terms = contact[b].terms;
      const std::size_t rows = terms.size() / width;
      for (std::size_t k = 0; k < width; ++k) {
        std::vector<double>& column = columns[b * width + k];
        column.resize(rows);
        for (std::size_t r = 0; r < rows; ++r) column[r] = terms[r * width + k];
      }
    }
    halo.reproducible_sums(columns, column_sums);
  }
  for (std::size_t b = 0; b < surfaces_.size(); ++b) {
    State& s = states_[b];
    std::array<double, width> load{};
    if (reduce) {
      for (std::size_t k = 0; k < width; ++k) load[k] = column_sums[b * width + k];
      position_at_force_[b] = surfaces_[b].point;
      velocity_at_force_[b] = surfaces_[b].velocity;
      for (int c = 0; c < D; ++c) force_[b][c] = load[c];
      if constexpr (D == 2) moment_[b] = load[2];
      else
        for (int c = 0; c < 3; ++c) moment_[b][c] = load[3 + c];
    }
    // One dof: v(t + dt/2) and x(t + dt); the work of a dof with its own inertia into the ledger's sums.
    auto step_dof = [&](Dof& d, double inertia, double reaction) {
      const double v_old = d.v;
      const double v_new = controlled_velocity(d.control, t, dt, d.x0, d.x, v_old, inertia, reaction);
      switch (d.control.mode) {
        case ControlMode::fixed: d.x = d.x0; break;
        case ControlMode::displacement: d.x = d.x0 + d.control.value(t_next); break;
        case ControlMode::velocity:
          // A constant velocity is integrated exactly (the walls' x0 + t v).
          if (d.control.value.kind == TimeFunction::Kind::constant) d.x = d.x0 + t_next * d.control.value.value;
          else d.x += dt * v_new;
          break;
        default: d.x += dt * v_new;
      }
      d.v = v_new;
      if (!moves_with_mass(d.control) || !book) return;
      const double v_bar = 0.5 * (v_old + v_new);
      const double applied = d.control.mode == ControlMode::force ? d.control.value(t) : 0.0;
      sums.contact_power += reaction * v_bar;
      sums.external_power += applied * v_bar;
      if (measure) {
        sums.contact_correction += 0.5 * dt * reaction * v_new;
        sums.external_correction += 0.5 * dt * applied * v_new;
      }
      return;
    };
    for (int c = 0; c < D; ++c) {
      const double v_old = s.translation[c].v;
      step_dof(s.translation[c], s.mass, load[c]);
      if (measure && book && moves_with_mass(s.translation[c].control))
        sums.kinetic_translation += 0.5 * s.mass * v_old * s.translation[c].v;
    }
    for (std::size_t c = 0; c < s.rotation.size(); ++c) {
      const double w_old = s.rotation[c].v;
      step_dof(s.rotation[c], s.inertia, load[D + c]);
      if (measure && book && moves_with_mass(s.rotation[c].control))
        sums.kinetic_rotation += 0.5 * s.inertia * w_old * s.rotation[c].v;
    }
    publish(b);
  }
}

template <int D>
void RigidBoundaries<D>::save_state(PartStateOut& out) const {
  state_fields(*this, out);
}

template <int D>
void RigidBoundaries<D>::restore_state(PartStateIn& in) {
  state_fields(*this, in);
  for (std::size_t b = 0; b < states_.size(); ++b) publish(b);
}

template class RigidBoundaries<2>;
template class RigidBoundaries<3>;

}  // namespace numfrac

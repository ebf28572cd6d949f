#include "run/parts/fretting.hpp"

#include <algorithm>
#include <cstdio>
#include <string>

#include "model/errors.hpp"

namespace numfrac {

template <int D>
std::vector<IndenterContact<D>> indenter_contacts(const Simulation<D>& sim, std::size_t b) {
  using Shape = typename RigidSurface<D>::Shape;
  std::vector<IndenterContact<D>> out;
  if (!sim.contacts_enabled()) return out;
  const Particles<D>& p = sim.particles();
  const ContactLaw& law = sim.contact_law();
  const RigidSurface<D>& surface = sim.rigid().surfaces()[b];
  const std::vector<ContactState<D>>& history = sim.contacts().rigid_history(b);
  for (std::size_t a = 0; a < p.n_owned && a < history.size(); ++a) {
    // The overlap and the Hertz radius as add_rigid_contacts (kernels/contacts.hpp) takes them.
    Vec<D> d = p.position[a] - surface.point;
    Vec<D> n{};
    double overlap = 0.0;
    if (surface.shape == Shape::plane) {
      overlap = p.radius[a] - dot(d, surface.normal);
      n = surface.normal;
    } else {
      if (surface.shape == Shape::cylinder) d = d - dot(d, surface.normal) * surface.normal;
      const double distance = norm(d);
      overlap = surface.radius + p.radius[a] - distance;
      if (distance > 0.0) n = (1.0 / distance) * d;
    }
    if (overlap <= 0.0) continue;
    double r_eff = p.radius[a];
    if (surface.shape == Shape::sphere) r_eff = p.radius[a] * surface.radius / (p.radius[a] + surface.radius);
    else if (surface.shape == Shape::cylinder)
      r_eff = std::sqrt(p.radius[a] * p.radius[a] * surface.radius / (p.radius[a] + surface.radius));
    double f_n = 0.0, k_tangent = 0.0;
    if (law.model == ContactModel::linear) {
      f_n = law.wall_stiffness * overlap;
      k_tangent = law.wall_stiffness;
    } else {
      const double k_h = (4.0 / 3.0) * law.wall_stiffness * std::sqrt(r_eff);
      f_n = k_h * overlap * std::sqrt(overlap);
      k_tangent = 1.5 * k_h * std::sqrt(overlap);
    }
    IndenterContact<D> c;
    c.global_id = static_cast<std::int64_t>(p.global_id[a]);
    c.offset = p.position[a] - surface.point;
    c.normal = n;
    c.normal_force = f_n;
    c.tangential_force = (-law.tangential_ratio * k_tangent) * history[a].tangential;
    c.friction_cap = surface.friction * f_n;
    c.sliding = norm(c.tangential_force) >= (1.0 - kSlidingTolerance) * c.friction_cap;
    out.push_back(c);
  }
  return out;
}

LineContactFigures line_contact_figures(const std::vector<IndenterContact<2>>& contacts, double spacing,
                                        double thickness) {
  LineContactFigures f;
  f.touching = contacts.size();
  double sum_f = 0.0, sum_fx2 = 0.0, sum_m = 0.0, sum_mx2 = 0.0;
  double stuck_min = 0.0, stuck_max = 0.0;
  const double area = spacing * thickness;
  for (const IndenterContact<2>& c : contacts) {
    const double x = c.offset[0];
    const double load = -c.normal_force * c.normal[1];
    f.load += load;
    f.tangential += c.tangential_force[0];
    sum_f += c.normal_force;
    sum_fx2 += c.normal_force * x * x;
    f.peak_sample = std::max(f.peak_sample, c.normal_force / area);
    const double margin = std::max(0.0, c.friction_cap - norm(c.tangential_force));
    sum_m += margin;
    sum_mx2 += margin * x * x;
    if (!c.sliding) {
      stuck_min = f.stuck == 0 ? x : std::min(stuck_min, x);
      stuck_max = f.stuck == 0 ? x : std::max(stuck_max, x);
      ++f.stuck;
    }
  }
  if (sum_f > 0.0) f.half_width = 2.0 * std::sqrt(sum_fx2 / sum_f);
  if (sum_m > 0.0) f.stick_half_width = 2.0 * std::sqrt(sum_mx2 / sum_m);
  if (f.stuck > 0) f.stuck_extent = 0.5 * (stuck_max - stuck_min) + 0.5 * spacing;
  // p^2 = A - B x^2 by least squares over the contacts: p0 = sqrt(A).
  double s1 = 0.0, sx = 0.0, sxx = 0.0, sy = 0.0, sxy = 0.0;
  for (const IndenterContact<2>& c : contacts) {
    const double u = c.offset[0] * c.offset[0], p = c.normal_force / area;
    s1 += 1.0, sx += u, sxx += u * u, sy += p * p, sxy += u * p * p;
  }
  const double det = s1 * sxx - sx * sx;
  if (contacts.size() >= 3 && det > 0.0) {
    const double intercept = (sy * sxx - sx * sxy) / det;
    f.peak_pressure_fit = intercept > 0.0 ? std::sqrt(intercept) : 0.0;
  }
  return f;
}

namespace {
// A number as %.6g (the messages' times and frequencies).
std::string shortest(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.6g", v);
  return text;
}

}  // namespace

template <int D>
Fretting<D>::Fretting(const Scene& scene, const Simulation<D>& sim, std::int64_t steps, double dt) {
  if (!scene.fretting) return;
  enabled_ = true;
  spec_ = *scene.fretting;
  const RigidBoundaries<D>& rigid = sim.rigid();
  for (std::size_t b = 0; b < rigid.size(); ++b)
    if (rigid.is_indenter(b) && rigid.name(b) == spec_.indenter) pad_ = b;
  x0_ = rigid.surfaces()[pad_].point[0];
  const double end = spec_.start + static_cast<double>(spec_.cycles) / spec_.frequency;
  const double run_end = static_cast<double>(steps) * dt;
  if (end > run_end * (1.0 + 1e-12))
    throw InputError(scene.file + ": key 'fretting.cycles': " + std::to_string(spec_.cycles) + " cycles at " +
                     shortest(spec_.frequency) + " Hz from start = " + shortest(spec_.start) +
                     " s end at t = " + shortest(end) + " s, after the run's end at t = " + shortest(run_end) + " s (" +
                     std::to_string(steps) + " steps); give fewer cycles or a longer run");
  const Particles<D>& p = sim.particles();
  double top = -1e300;
  for (std::size_t a = 0; a < p.n_owned; ++a) top = std::max(top, p.initial_position[a][D - 1]);
  surface_ = top;
}

template <int D>
std::vector<std::string> Fretting<D>::cycle_columns() {
  return {"cycle",
          "time",
          "normal_load",
          "tangential_force_amplitude",
          "displacement_amplitude",
          "slip_amplitude",
          "dissipated_energy",
          "broken_bonds",
          "broken_in_cycle",
          "crack_depth"};
}

template <int D>
std::vector<std::string> Fretting<D>::loop_columns() {
  return {"cycle", "step", "time", "displacement", "tangential_force", "normal_load"};
}

template <int D>
void Fretting<D>::observe(const Simulation<D>& sim, const std::function<double(double)>& max_over_ranks) {
  if (!enabled_ || cycle_ >= spec_.cycles) return;
  const std::int64_t step = sim.step_index() - 1;  // the step whose start state the forces are of
  const double t = static_cast<double>(step) * sim.dt();
  const RigidBoundaries<D>& rigid = sim.rigid();
  const double x = rigid.positions()[pad_][0] - x0_;
  const double q = -rigid.forces()[pad_][0];
  const double load = rigid.forces()[pad_][D - 1];
  const double period = 1.0 / spec_.frequency;
  if (t < spec_.start) {
    // The press: the last sample before the cycling opens the first cycle's first trapezoid.
    last_x_ = x, last_q_ = q, have_last_ = true;
    return;
  }
  if (have_last_) {
    work_ += 0.5 * (q + last_q_) * (x - last_x_);
    if (last_q_ < 0.0 && q >= 0.0) rising_zero_ = last_x_ + (x - last_x_) * (-last_q_ / (q - last_q_)), rose_ = true;
    if (last_q_ > 0.0 && q <= 0.0) falling_zero_ = last_x_ + (x - last_x_) * (last_q_ / (last_q_ - q)), fell_ = true;
  }
  if (samples_ == 0) q_min_ = q_max_ = q, x_min_ = x_max_ = x;
  q_min_ = std::min(q_min_, q), q_max_ = std::max(q_max_, q);
  x_min_ = std::min(x_min_, x), x_max_ = std::max(x_max_, x);
  load_sum_ += load;
  ++samples_;
  last_x_ = x, last_q_ = q, have_last_ = true;
  const std::int64_t cycle_number = cycle_ + 1;
  if (std::find(spec_.record_cycles.begin(), spec_.record_cycles.end(), cycle_number) != spec_.record_cycles.end() &&
      step % spec_.loop_every == 0)
    loop_rows_.push_back({double(cycle_number), double(step), t, x, q, load});
  // The cycle ends at the first sample at or after its end time (to round-off of the step times).
  const double cycle_end = spec_.start + static_cast<double>(cycle_number) * period;
  if (t < cycle_end - 1e-9 * period) return;
  if (!surface_known_) surface_ = max_over_ranks(surface_), surface_known_ = true;
  const double broken = static_cast<double>(sim.total_bonds() - sim.live_bonds());
  double deepest = 0.0;
  const Bonds<D>& bonds = sim.bonds();
  const Particles<D>& p = sim.particles();
  for (std::size_t k = 0; k < bonds.size(); ++k) {
    if (bonds.alive[k]) continue;
    const double mid = 0.5 * (p.initial_position[static_cast<std::size_t>(bonds.i[k])][D - 1] +
                              p.initial_position[static_cast<std::size_t>(bonds.j[k])][D - 1]);
    deepest = std::max(deepest, surface_ - mid);
  }
  deepest = max_over_ranks(deepest);
  const double slip = rose_ && fell_ ? 0.5 * std::fabs(falling_zero_ - rising_zero_) : 0.0;
  cycle_rows_.push_back({double(cycle_number), t, load_sum_ / double(samples_), 0.5 * (q_max_ - q_min_),
                         0.5 * (x_max_ - x_min_), slip, work_, broken, broken - broken_before_, deepest});
  broken_before_ = broken;
  ++cycle_;
  // The next cycle starts at this sample.
  work_ = 0.0, load_sum_ = 0.0, samples_ = 0, rose_ = fell_ = false;
  q_min_ = q_max_ = q, x_min_ = x_max_ = x;
}

template class Fretting<2>;
template class Fretting<3>;

template std::vector<IndenterContact<2>> indenter_contacts(const Simulation<2>&, std::size_t);
template std::vector<IndenterContact<3>> indenter_contacts(const Simulation<3>&, std::size_t);

}  // namespace numfrac

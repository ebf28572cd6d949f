// Contact law between unbonded particles, and between a particle and a wall (Cundall and Strack 1979):
//   normal:      f_n = k delta + c d(delta)/dt           (linear spring-dashpot), or
//                f_n = k_h delta^(3/2) + c_h d(delta)/dt  (Hertz, 3D), k_h = 4/3 E* sqrt(R*)
//   tangential:  a spring xi that keeps its history while the contact lasts, F_t = -k_t xi, capped by
//                Coulomb |F_t| <= mu max(f_n, 0) (sliding resets xi to the cap).
// delta = r_i + r_j - |x_j - x_i| > 0 is the overlap, n the unit normal from i to j; forces act at the contact
// point (r_i along n from i, r_j against n from j), so the tangential force also gives torques.
// The dashpot is set from a coefficient of restitution e: for the linear law the damping ratio
// zeta = -ln e / sqrt(pi^2 + ln^2 e), c = 2 zeta sqrt(m* k), gives exactly e for a free binary collision
// (the dashpot may pull at the very end of the contact, as in the analytic solution); the Hertz law uses the
// same zeta on the tangent stiffness, c_h = 2 zeta sqrt(m* 3/2 k_h delta^(1/2)) (Tsuji et al. 1992 form, where e
// follows zeta only approximately).
//   rolling (optional, mu_r > 0): a spring on the relative rolling rotation theta_r (Ai et al. 2011, EPSD
//                type), M_r = -k_r theta_r on j (+ on i), k_r = 2.25 k_n mu_r^2 R*^2, capped by
//                |M_r| <= mu_r R* max(f_n, 0): a rolling sphere feels a constant resisting torque.
// A wall is a half-space (a plane with a unit normal pointing into the domain); it is the contact's i end,
// with infinite mass and radius, and may move at a constant velocity (an indenter, a press platen).
#pragma once

#include <algorithm>
#include <cmath>

#include "model/particles.hpp"
#include "model/vec.hpp"

namespace numfrac {

enum class ContactModel { linear, hertz };

struct ContactLaw {
  ContactModel model = ContactModel::linear;
  double stiffness = 0.0;         // linear: k, N/m; hertz: E* of two particles, Pa
  double wall_stiffness = 0.0;    // the same against a rigid wall (hertz: E* = E / (1 - nu^2))
  double damping_ratio = 0.0;     // zeta, from the restitution
  double friction = 0.0;          // mu, particle-particle
  double tangential_ratio = 1.0;  // k_t / k_n (hertz: of the tangent normal stiffness)
  double rolling_friction = 0.0;  // mu_r (0: no rolling resistance)
  // A pair whose bond broke touches at the bond's rest length where that is shorter than the sum of the radii
  // (a lattice whose bonds are shorter than its spacing, e.g. lattice.follows_base on a sloping bed), so a
  // bond shorter than the radii that breaks does not start a contact already deep in overlap.
  bool broken_bonds_touch_at_rest_length = false;
};

// What a contact remembers while it lasts.
template <int D>
struct ContactState {
  Vec<D> tangential{};         // xi, m
  AngularVector<D> rolling{};  // theta_r, rad
};

// zeta of a linear spring-dashpot with restitution e in (0, 1].
inline double damping_ratio_for_restitution(double e) {
  if (e >= 1.0) return 0.0;
  const double l = std::log(e);
  return -l / std::sqrt(M_PI * M_PI + l * l);
}

template <int D>
struct ContactResult {
  Vec<D> force_j{};  // N, on j (on i: -force_j)
  AngularVector<D> torque_i{}, torque_j{};
  double elastic = 0.0;  // J, stored in the normal and tangential springs
};

namespace contact_detail {
// omega x (s n) for an arm s n.
inline Vec2 spin_velocity(double w, const Vec2& arm) { return {-w * arm[1], w * arm[0]}; }
inline Vec3 spin_velocity(const Vec3& w, const Vec3& arm) { return cross(w, arm); }
inline double arm_torque(const Vec2& arm, const Vec2& f) { return cross(arm, f); }
inline Vec3 arm_torque(const Vec3& arm, const Vec3& f) { return cross(arm, f); }
}  // namespace contact_detail

namespace contact_detail {
// The part of a relative angular velocity that rolls (3D: normal to n; the spin about n is twist).
inline double rolling_part(double w, const Vec2&) { return w; }
inline Vec3 rolling_part(const Vec3& w, const Vec3& n) { return w - dot(w, n) * n; }
inline double angular_norm(double w) { return std::fabs(w); }
inline double angular_norm(const Vec3& w) { return norm(w); }
}  // namespace contact_detail

// One contact. n: unit normal from i to j; overlap > 0; relative velocity of the contact point of j against
// that of i, and relative angular velocity omega_j - omega_i; r_i, r_j the arms (r_i = 0 for a wall);
// stiffness as in the law (pair or wall); m_eff, r_eff the reduced mass and radius. state: the contact's
// springs, updated in place over dt.
template <int D>
ContactResult<D> evaluate_contact(const ContactLaw& law, double stiffness, double friction, const Vec<D>& n,
                                  double overlap, const Vec<D>& v_rel, const AngularVector<D>& w_rel, double r_i,
                                  double r_j, double m_eff, double r_eff, double dt, ContactState<D>& state) {
  Vec<D>& xi = state.tangential;
  using namespace contact_detail;
  ContactResult<D> out;
  const double v_normal = dot(v_rel, n);  // > 0: separating
  double f_n, k_tangent;
  if (law.model == ContactModel::linear) {
    f_n = stiffness * overlap;
    k_tangent = stiffness;
    out.elastic = 0.5 * stiffness * overlap * overlap;
  } else {
    const double k_h = (4.0 / 3.0) * stiffness * std::sqrt(r_eff);
    const double root = std::sqrt(overlap);
    f_n = k_h * overlap * root;
    k_tangent = 1.5 * k_h * root;
    out.elastic = 0.4 * k_h * overlap * overlap * root;
  }
  f_n -= 2.0 * law.damping_ratio * std::sqrt(m_eff * k_tangent) * v_normal;
  // Tangential spring: carried into the current tangent plane (keeping its length), then stretched by the slip.
  const double k_t = law.tangential_ratio * k_tangent;
  const double length = norm(xi);
  Vec<D> xi_t = xi - dot(xi, n) * n;
  const double projected = norm(xi_t);
  if (projected > 0.0) xi_t = (length / projected) * xi_t;
  const Vec<D> v_tangent = v_rel - v_normal * n;
  xi_t += dt * v_tangent;
  Vec<D> f_t = -k_t * xi_t;
  const double cap = friction * std::max(f_n, 0.0), f_t_size = norm(f_t);
  if (f_t_size > cap) {
    f_t = f_t_size > 0.0 ? (cap / f_t_size) * f_t : Vec<D>{};
    xi_t = k_t > 0.0 ? (-1.0 / k_t) * f_t : Vec<D>{};
  }
  xi = xi_t;
  out.elastic += k_t > 0.0 ? 0.5 * dot(f_t, f_t) / k_t : 0.0;
  out.force_j = f_n * n + f_t;
  out.torque_j = arm_torque((-r_j) * n, f_t);
  out.torque_i = arm_torque((-r_i) * n, f_t);
  if (law.rolling_friction > 0.0) {
    const double k_r = 2.25 * k_tangent * law.rolling_friction * law.rolling_friction * r_eff * r_eff;
    AngularVector<D> theta = rolling_part(state.rolling, n) + dt * rolling_part(w_rel, n);
    AngularVector<D> moment = -k_r * theta;
    const double limit = law.rolling_friction * r_eff * std::max(f_n, 0.0), size = angular_norm(moment);
    if (size > limit) {
      moment = (limit / size) * moment;
      theta = (-1.0 / k_r) * moment;
    }
    state.rolling = theta;
    out.elastic += 0.5 * angular_norm(moment) * angular_norm(moment) / k_r;
    out.torque_j += moment;
    out.torque_i -= moment;
  }
  return out;
}

}  // namespace numfrac

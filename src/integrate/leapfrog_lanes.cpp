#include "integrate/leapfrog_lanes.hpp"

#include <cmath>

namespace numfrac {

namespace {

// Vec's dot (model/vec.hpp): the sum starts from 0.0.
template <int N>
[[gnu::always_inline]] inline double dot_of(const double (&a)[N], const double (&b)[N]) {
  double s = 0.0;
  for (int c = 0; c < N; ++c) s += a[c] * b[c];
  return s;
}

// Lane l: leapfrog_step's free-particle branch and its drift, orientation update and step ratio, operation for
// operation (Vec's operators multiply each component by the scalar, s * v as v_c * s).
template <int D>
[[gnu::always_inline]] inline void step_lane(FreeParticleLanes<D>& lanes, int l, double dt, bool measure) {
  constexpr int R = FreeParticleLanes<D>::R;
  const double m = lanes.mass[l], inertia = lanes.inertia[l], g = lanes.damping[l];
  const double keep = lanes.kick_keep[l], scale = lanes.kick_scale[l];
  const double push = scale * dt / m, spin = scale * dt / inertia;
  double v_old[D], v_new[D], v_bar[D], w_old[R], w_new[R], w_bar[R];
  double external[D], contact[D], contact_t[R], kick[D];
  for (int c = 0; c < D; ++c) {
    v_old[c] = lanes.velocity[c][l];
    v_new[c] = v_old[c] * keep + lanes.total[c][l] * push;
    v_bar[c] = (v_old[c] + v_new[c]) * 0.5;
    external[c] = lanes.external[c][l];
    contact[c] = lanes.contact[c][l];
    kick[c] = v_new[c] - v_old[c];
  }
  for (int c = 0; c < R; ++c) {
    w_old[c] = lanes.angular_velocity[c][l];
    w_new[c] = w_old[c] * keep + lanes.spin_load[c][l] * spin;
    w_bar[c] = (w_old[c] + w_new[c]) * 0.5;
    contact_t[c] = lanes.contact_torque[c][l];
  }
  // ang_norm2 and angular_dot: dot in 3D, a plain product in 2D.
  auto ang_dot = [](const double(&a)[R], const double(&b)[R]) {
    if constexpr (R == 3) return dot_of(a, b);
    else return a[0] * b[0];
  };
  lanes.damping_power[l] = g * (m * dot_of(v_bar, v_bar) + inertia * ang_dot(w_bar, w_bar));
  lanes.external_power[l] = dot_of(external, v_bar);
  lanes.contact_power[l] = dot_of(contact, v_bar) + ang_dot(contact_t, w_bar);
  if (measure) {
    lanes.damping_correction[l] = 0.5 * dt * g * (m * dot_of(v_bar, v_new) + inertia * ang_dot(w_bar, w_new));
    lanes.external_correction[l] = 0.5 * dt * dot_of(external, v_new);
    lanes.contact_correction[l] = 0.5 * dt * (dot_of(contact, v_new) + ang_dot(contact_t, w_new));
    lanes.kinetic_translation[l] = 0.5 * m * dot_of(v_old, v_new);
    lanes.kinetic_rotation[l] = 0.5 * inertia * ang_dot(w_old, w_new);
  }
  for (int c = 0; c < D; ++c) {
    lanes.velocity[c][l] = v_new[c];
    lanes.position[c][l] = lanes.position[c][l] + v_new[c] * dt;
  }
  for (int c = 0; c < R; ++c) lanes.angular_velocity[c][l] = w_new[c];
  if constexpr (D == 2) {
    lanes.orientation[0][l] = lanes.orientation[0][l] + dt * w_new[0];
    lanes.outside_series[l] = 0;
  } else {
    // detail::advance_orientation's series branch, its quaternion product and normalisation.
    double phi[3];
    for (int c = 0; c < 3; ++c) phi[c] = w_new[c] * dt;
    const double a2 = dot_of(phi, phi);
    const double cos_half =
        1.0 - a2 * (1.0 / 8.0 - a2 * (1.0 / 384.0 - a2 * (1.0 / 46080.0 - a2 * (1.0 / 10321920.0))));
    const double sinc_half =
        0.5 - a2 * (1.0 / 48.0 - a2 * (1.0 / 3840.0 - a2 * (1.0 / 645120.0 - a2 * (1.0 / 185794560.0))));
    const double tw = cos_half, tx = sinc_half * phi[0], ty = sinc_half * phi[1], tz = sinc_half * phi[2];
    const double qw = lanes.orientation[0][l], qx = lanes.orientation[1][l], qy = lanes.orientation[2][l],
                 qz = lanes.orientation[3][l];
    const double rw = tw * qw - tx * qx - ty * qy - tz * qz;
    const double rx = tw * qx + tx * qw + ty * qz - tz * qy;
    const double ry = tw * qy - tx * qz + ty * qw + tz * qx;
    const double rz = tw * qz + tx * qy - ty * qx + tz * qw;
    const double n2 = rw * rw + rx * rx + ry * ry + rz * rz;
    const double inv = std::fabs(n2 - 1.0) < 1e-8 ? 1.5 - 0.5 * n2 : 1.0 / std::sqrt(n2);
    const bool series = a2 < 0.05 * 0.05;
    // Outside the series the caller turns the particle from its old orientation, which stays.
    lanes.orientation[0][l] = series ? inv * rw : qw;
    lanes.orientation[1][l] = series ? inv * rx : qx;
    lanes.orientation[2][l] = series ? inv * ry : qy;
    lanes.orientation[3][l] = series ? inv * rz : qz;
    lanes.outside_series[l] = series ? 0 : 1;
  }
  lanes.step_ratio2[l] = dt * dt * dot_of(kick, kick) / (lanes.radius[l] * lanes.radius[l]);
}

template <int D>
[[gnu::always_inline]] inline void step_lanes(FreeParticleLanes<D>& lanes, double dt, bool measure) {
  if (measure) {
#pragma omp simd
    for (int l = 0; l < kLeapfrogLanes; ++l) step_lane(lanes, l, dt, true);
  } else {
#pragma omp simd
    for (int l = 0; l < kLeapfrogLanes; ++l) step_lane(lanes, l, dt, false);
  }
}

}  // namespace

#if defined(__x86_64__) && defined(__GNUC__)
#define NUMFRAC_CLONES __attribute__((target_clones("default", "arch=x86-64-v3", "arch=x86-64-v4")))
#else
#define NUMFRAC_CLONES
#endif
NUMFRAC_CLONES
void step_free_particle_lanes(FreeParticleLanes<3>& lanes, double dt, bool measure) { step_lanes(lanes, dt, measure); }
NUMFRAC_CLONES
void step_free_particle_lanes(FreeParticleLanes<2>& lanes, double dt, bool measure) { step_lanes(lanes, dt, measure); }
#undef NUMFRAC_CLONES

}  // namespace numfrac

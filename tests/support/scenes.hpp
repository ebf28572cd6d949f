// Small scenes and helpers shared by the tests.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "io/scene_reader.hpp"
#include "model/errors.hpp"
#include "model/hash_random.hpp"
#include "run/simulation.hpp"
#include "scene/builder.hpp"
#include "support/scene_text.hpp"

namespace numfrac::testing {

// A 3D FCC block (about 400 particles) of a stiff solid, optionally clamped at x = 0.
inline std::string block_3d(bool clamped, double damping = 0.0, const std::string& extra = "") {
  std::string s = "\ndimension = 3\n" + rock("damping = " + std::to_string(damping) + "\n") +
                  lattice_table("fcc", "0.01") + box_geometry("0.0, 0.0, 0.0", "0.08, 0.04, 0.04") + auto_steps(100) +
                  no_snapshots();
  if (clamped) s += fixed_group("clamp", "-1.0, -1.0, -1.0", "0.001, 1.0, 1.0");
  return s + extra;
}

// A 2D triangular plate (about 100 discs).
inline std::string plate_2d(bool clamped, double damping = 0.0, double poisson = 0.2, const std::string& extra = "") {
  std::string s =
      "\ndimension = 2\n" + ice("1.0e9", std::to_string(poisson), "damping = " + std::to_string(damping) + "\n") +
      lattice_table("triangular", "0.1") + box_geometry("0.0, 0.0", "1.2, 0.7") + auto_steps(100) + no_snapshots();
  if (clamped) s += fixed_group("clamp", "-1.0, -1.0", "0.001, 2.0");
  return s + extra;
}

// Random velocities (m/s) and angular velocities on the free particles: every mode is excited.
template <int D>
void shake(Particles<D>& p, double speed, double spin, std::uint64_t seed = 1) {
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    for (int c = 0; c < D; ++c) p.velocity[a][c] = speed * hashed_uniform(seed * 1000003 + 10 * a + c);
    if constexpr (D == 2) {
      p.angular_velocity[a] = spin * hashed_uniform(seed * 1000003 + 10 * a + 5);
    } else {
      for (int c = 0; c < 3; ++c) p.angular_velocity[a][c] = spin * hashed_uniform(seed * 1000003 + 10 * a + 5 + c);
    }
  }
}

// Random strain: each particle displaced by up to 1 % of `spacing` and rotated by up to 0.05 rad; `seed` (a
// multiplier of the particle index) picks the draws.
template <int D>
void prestrain(Particles<D>& p, double spacing, std::uint64_t seed) {
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    for (int c = 0; c < D; ++c) p.position[a][c] += 0.01 * spacing * hashed_uniform(seed * a + c);
    if constexpr (D == 2) {
      p.orientation[a] = 0.05 * hashed_uniform(seed * a + 7);
    } else {
      const Vec3 phi{{hashed_uniform(seed * a + 11), hashed_uniform(seed * a + 13), hashed_uniform(seed * a + 17)}};
      p.orientation[a] = quat_from_rotation_vector(0.05 * phi);
    }
  }
}

// Largest speed of the owned particles, m/s.
template <int D>
double max_speed(const Particles<D>& p) {
  double v = 0.0;
  for (std::size_t a = 0; a < p.n_owned; ++a) v = std::max(v, norm(p.velocity[a]));
  return v;
}

// Shakes the particles (1e-3 m/s, 1e-1 rad/s) and runs `steps` steps at the step set: returns the largest speed
// seen relative to the start. A run stopped as unstable leaves the UnstableError's message in *failure.
template <int D>
double shaken_growth(Simulation<D>& sim, int steps, std::string* failure) {
  shake(sim.particles(), 1e-3, 1e-1);
  const double v0 = max_speed(sim.particles());
  double worst = 1.0;
  try {
    for (int n = 0; n < steps; ++n) {
      sim.step(false);
      worst = std::max(worst, max_speed(sim.particles()) / v0);
    }
  } catch (const UnstableError& e) {
    *failure = e.what();
  }
  return worst;
}

template <int D>
struct TestRun {
  Scene scene;
  Simulation<D> sim;
  explicit TestRun(const std::string& toml, const std::vector<std::string>& overrides = {})
      : scene(read_scene_text(toml, "test.toml", overrides)), sim(scene, build_body<D>(scene)) {}
};

// A 2D scene that reading or setting up must refuse: one InputError whose message holds each of `expected`.
inline void expect_refused(const std::string& toml, const std::vector<std::string>& expected) {
  try {
    TestRun<2> run(toml);
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    const std::string what = e.what();
    for (const std::string& s : expected) EXPECT_NE(what.find(s), std::string::npos) << s << " not in: " << what;
  }
}

}  // namespace numfrac::testing

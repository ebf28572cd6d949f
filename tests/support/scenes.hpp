// Small scenes and helpers shared by the tests.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "io/scene_reader.hpp"
#include "model/hash_random.hpp"
#include "run/simulation.hpp"
#include "scene/builder.hpp"

namespace numfrac::testing {

// A 3D FCC block (about 400 particles) of a stiff solid, optionally clamped at x = 0.
inline std::string block_3d(bool clamped, double damping = 0.0, const std::string& extra = "") {
  std::string s = R"(
dimension = 3
[materials.rock]
density = 2500.0
young = 3.0e9
poisson = 0.2
damping = )" + std::to_string(damping) + R"(
[lattice]
type = "fcc"
spacing = 0.01
[geometry]
shape = { type = "box", min = [0.0, 0.0, 0.0], max = [0.08, 0.04, 0.04] }
[time]
dt = "auto"
steps = 100
[output]
snapshots = false
)";
  if (clamped) s += "[groups.clamp]\nregion = { type = \"box\", min = [-1.0, -1.0, -1.0], max = [0.001, 1.0, 1.0] }\nfixed = true\n";
  return s + extra;
}

// A 2D triangular plate (about 100 discs).
inline std::string plate_2d(bool clamped, double damping = 0.0, double poisson = 0.2, const std::string& extra = "") {
  std::string s = R"(
dimension = 2
[materials.ice]
density = 910.0
young = 1.0e9
poisson = )" + std::to_string(poisson) + R"(
damping = )" + std::to_string(damping) + R"(
[lattice]
type = "triangular"
spacing = 0.1
[geometry]
shape = { type = "box", min = [0.0, 0.0], max = [1.2, 0.7] }
[time]
dt = "auto"
steps = 100
[output]
snapshots = false
)";
  if (clamped) s += "[groups.clamp]\nregion = { type = \"box\", min = [-1.0, -1.0], max = [0.001, 2.0] }\nfixed = true\n";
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

template <int D>
struct TestRun {
  Scene scene;
  Simulation<D> sim;
  explicit TestRun(const std::string& toml, const std::vector<std::string>& overrides = {})
      : scene(read_scene_text(toml, "test.toml", overrides)), sim(scene, build_body<D>(scene)) {}
};

}  // namespace numfrac::testing

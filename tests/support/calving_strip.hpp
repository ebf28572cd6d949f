// A hand-built calving case (tests/validation/test_calving.cpp, tests/mpi/test_distributed.cpp): a free 2D strip
// 1.2 m x 0.4 m (triangular lattice, 0.1 m) with no gravity, anchored at x < 0.25 m, whose bonds across
// x = kStripCuts[0], [1], [2] are cut after steps 7, 17 and 27, and one particle of the middle block is cut
// loose after step 37; icebergs are detected every 5 steps (min_particles 4), to step 40.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include "run/simulation.hpp"
#include "support/scene_text.hpp"

namespace numfrac::testing {

inline constexpr double kStripCuts[3] = {0.82, 0.42, 1.02};  // m, cut in this order
inline constexpr double kStripDebrisPoint[2] = {0.6, 0.2};   // m: the particle nearest to it is cut loose
inline constexpr std::int64_t kStripSteps = 41;              // the detection at step 40 runs in the last step

inline std::string calving_strip_scene() {
  return "dimension = 2\n" + ice() + lattice_table("triangular", "0.1") + box_geometry("0.0, 0.0", "1.2, 0.4") +
         fixed_group("anchor", "-1.0, -1.0", "0.25, 1.0") + auto_steps(kStripSteps) + no_snapshots() +
         "[calving]\nevery = 5\nmin_particles = 4\nglacier_group = \"anchor\"\n";
}

// The global id of the particle nearest to kStripDebrisPoint (on a whole body: one rank).
template <int D>
std::int64_t strip_debris_particle(const Particles<D>& p) {
  std::int64_t gid = -1;
  double best = HUGE_VAL;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    const double d =
        std::hypot(p.initial_position[a][0] - kStripDebrisPoint[0], p.initial_position[a][1] - kStripDebrisPoint[1]);
    if (d < best) best = d, gid = p.global_id[a];
  }
  return gid;
}

// Runs the strip's steps, cutting between them (every rank cuts its own copies of the bonds); a distributed
// body is repartitioned after step `repartition_after` (0: never), so the labels migrate.
template <int D>
void run_calving_strip(Simulation<D>& sim, std::int64_t debris_gid, std::int64_t repartition_after = 0) {
  for (std::int64_t n = 0; n < kStripSteps; ++n) {
    sim.step(false);
    const std::int64_t done = sim.step_index();
    if (repartition_after > 0 && done == repartition_after && sim.domain()) sim.repartition();
    const Particles<D>& p = sim.particles();
    const Bonds<D>& b = sim.bonds();
    for (std::size_t k = 0; k < b.size(); ++k) {
      if (!b.alive[k]) continue;
      const double xi = p.initial_position[b.i[k]][0], xj = p.initial_position[b.j[k]][0];
      bool cut = false;
      for (int c = 0; c < 3; ++c)
        if (done == 8 + 10 * c) cut = (xi < kStripCuts[c]) != (xj < kStripCuts[c]);
      if (done == 38) cut = b.gid_i(p, k) == debris_gid || b.gid_j(p, k) == debris_gid;
      if (cut) sim.break_bond(k);
    }
  }
}

}  // namespace numfrac::testing

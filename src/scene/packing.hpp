// Random packings of discs (2D) and spheres (3D) with given radii (docs/models/random-packing.md).
//
// Dense packings are jammed in a periodic box by growing the radii in small steps and removing the overlaps
// after each step (a force-biased / Jodrey-Tory type scheme: Jacobi sweeps that push every overlapping pair
// apart, with heavy-ball momentum), until a growth step can no longer be relaxed below the overlap tolerance.
// Growing the radii by s is the same as shrinking the box by 1/s, so the result is rescaled to the given
// radii at the end. Each sweep is O(N) over a Verlet list, parallel over particles with no atomics: the result
// is the same for any thread count.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "model/vec.hpp"

namespace numfrac {

// Particles with radii (and, when imported, material indices and explicit bonds): what a packing generator
// or a particle file hands to the builder. Positions have three components; z = 0 in 2D.
struct ParticleSet {
  int dimension = 3;
  std::vector<Vec3> position;                      // m
  std::vector<double> radius;                      // m
  std::vector<std::uint16_t> material;             // index into PackingSpec::materials; empty = all 0
  std::vector<std::array<std::int64_t, 2>> bonds;  // row indices; empty = bond by proximity
  // Initial motion (imported files): v(-dt/2) in m/s, and the angular velocity in rad/s (2D: its z component
  // only). Empty = at rest.
  std::vector<Vec3> velocity, angular_velocity;
  // Imported files' temperature column (deg C, -273.15 < T <= 0), for a rheology's A(T); empty = none.
  std::vector<double> temperature;
  std::size_t size() const { return position.size(); }
};

struct PeriodicPacking {
  std::vector<Vec3> position;  // in [0, box)
  std::vector<double> radius;
  Vec3 box{};  // m, periodic box edges (z unused in 2D)
  double packing_fraction = 0.0;
  double max_overlap = 0.0;  // largest overlap / (r_i + r_j) left
  int growth_steps = 0;
  long sweeps = 0;
  long list_builds = 0;
  double target_fraction = 0.0;  // grow_periodic: the fraction grown to (before the final shrink)
};

struct JammingOptions {
  double overlap_tolerance = 0.005;  // largest accepted overlap / (r_i + r_j) of the result
  double growth_tolerance = 0.05;    // the same while far from jamming (tightened to overlap_tolerance near it)
  double expected_fraction = 0.64;   // where jamming is expected (the tolerance is tight from 0.92 of it)
  double momentum = 0.6;             // heavy-ball share of the last move in each sweep
  int sweeps_per_growth = 60;        // a growth step that needs more is undone and halved
  std::uint64_t seed = 1;
};

// Jams the particles with these radii in a periodic box whose edges are proportional to `box_shape` (the final
// edges follow from the jammed packing fraction). Radii are kept; positions are random (Philox keyed by seed
// and particle index) before jamming.
PeriodicPacking jam_periodic(int dimension, const std::vector<double>& radii, const Vec3& box_shape,
                             const JammingOptions& options);

// A fixed growth schedule (grow_periodic): its sweep count does not depend on the number of particles.
struct GrowthSchedule {
  std::size_t sample_particles = 2000;  // the jammed sample that sets the target fraction
  double target_factor = 1.0;           // grow to this times the sample's jammed fraction
  int growth_steps = 60;
  int sweeps_per_step = 16;
  int final_sweeps = 400;
};

// The particles with these radii grown on a fixed schedule in a periodic box of edges box_shape (scaled, as
// jam_periodic, to the fraction reached): random start (Philox keyed by seed and index), growth to the
// jammed fraction of a small sample of the same radii, relaxation, and a final shrink to the tolerance.
// O(N) time, the same result for any thread count.
PeriodicPacking grow_periodic(int dimension, const std::vector<double>& radii, const Vec3& box_shape,
                              const JammingOptions& options, const GrowthSchedule& schedule);

// Uniform in [0, 1) from (seed, index, stream): Philox, independent of order, threads and ranks.
double packing_uniform(std::uint64_t seed, std::uint64_t index, std::uint64_t stream);

// Pairs (a < b) of a particle set closer than cutoff * (r_a + r_b), sorted; O(N) by binning.
std::vector<std::pair<std::int32_t, std::int32_t>> proximity_pairs(const std::vector<Vec3>& x,
                                                                   const std::vector<double>& r, double cutoff);

}  // namespace numfrac

// The leapfrog step of free particles (integrate/leapfrog.hpp), kLeapfrogLanes consecutive particles at once,
// laid out as structure-of-arrays lanes so that every operation is one vector instruction (`#pragma omp simd`
// over a fixed trip count). Each lane does the scalar loop's operations in its order (the kicks, the mid-step
// velocities, each particle's power terms, the drift, the orientation's series and its normalisation, the
// step ratio), and the file is compiled without FMA contraction (CMakeLists.txt), as the baseline build of the
// scalar loop is: the results are its bits. The ledger's sums stay in the caller, which adds the lanes' terms
// particle by particle in the loop's order. A 3D lane turned by 0.05 rad or more in one step (the series'
// limit) is flagged, and the caller turns that particle with the scalar update.
#pragma once

#include <cstdint>

namespace numfrac {

inline constexpr int kLeapfrogLanes = 8;

template <int D>
struct FreeParticleLanes {
  static constexpr int R = D == 3 ? 3 : 1;  // rotational components
  static constexpr int Q = D == 3 ? 4 : 1;  // orientation components (quaternion w, x, y, z; or the angle)
  // Inputs per lane.
  alignas(64) double mass[kLeapfrogLanes], inertia[kLeapfrogLanes], radius[kLeapfrogLanes];
  alignas(64) double damping[kLeapfrogLanes], kick_scale[kLeapfrogLanes], kick_keep[kLeapfrogLanes];
  alignas(64) double total[D][kLeapfrogLanes];      // N, bond + external + contact force
  alignas(64) double spin_load[R][kLeapfrogLanes];  // N m, bond + contact torque
  alignas(64) double external[D][kLeapfrogLanes], contact[D][kLeapfrogLanes], contact_torque[R][kLeapfrogLanes];
  // In and out: v(t - dt/2) -> v(t + dt/2), the same for omega; x(t) -> x(t + dt); the orientation.
  alignas(64) double velocity[D][kLeapfrogLanes], angular_velocity[R][kLeapfrogLanes];
  alignas(64) double position[D][kLeapfrogLanes], orientation[Q][kLeapfrogLanes];
  // Outputs per lane: the terms the loop adds to its sums (leapfrog.hpp LeapfrogSums), and the step ratio^2.
  alignas(64) double damping_power[kLeapfrogLanes], external_power[kLeapfrogLanes], contact_power[kLeapfrogLanes];
  alignas(64) double damping_correction[kLeapfrogLanes], external_correction[kLeapfrogLanes];
  alignas(64) double contact_correction[kLeapfrogLanes], kinetic_translation[kLeapfrogLanes];
  alignas(64) double kinetic_rotation[kLeapfrogLanes], step_ratio2[kLeapfrogLanes];
  alignas(64) std::int64_t outside_series[kLeapfrogLanes];  // 3D: turned too far, orientation not updated
};

// One step of the lanes' particles (measure: the correction and kinetic terms too). Built for baseline x86-64,
// AVX2 and AVX-512 (GCC target_clones); every clone gives the same bits.
void step_free_particle_lanes(FreeParticleLanes<3>& lanes, double dt, bool measure);
void step_free_particle_lanes(FreeParticleLanes<2>& lanes, double dt, bool measure);

}  // namespace numfrac

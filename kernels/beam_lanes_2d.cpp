#include "kernels/beam_lanes_2d.hpp"

#include "physics/fracture.hpp"

namespace numfrac {

namespace {

// The 2D load measures of the fracture criterion in detail::load_measures_of's operations and order (Vec2's
// dot starts from 0.0, Vec2 * double multiplies each component by the scalar), so the measure is the
// reference's bits.
[[gnu::always_inline]] inline LoadMeasures<double> load_measures_2d(double ex, double ey, double force_x,
                                                                    double force_y, double torque_i, double torque_j) {
  const double axial = -((0.0 + force_x * ex) + force_y * ey);
  const double vx = force_x + ex * axial;
  const double vy = force_y + ey * axial;
  const double transverse = std::sqrt((0.0 + vx * vx) + vy * vy);
  return {axial, transverse, max_of(std::fabs(torque_i), std::fabs(torque_j)), 0.0};
}

// Lane l: the law and the failure measure, the reference's source. A function of its own, called from the
// `omp simd` loop, so that its aggregates are the function's locals (kernels/beam_lanes.cpp says why).
[[gnu::always_inline]] inline void evaluate_lane(BeamLanes2D& lanes, int l) {
  const BeamBond2<double> bond{lanes.dx[l],          lanes.dy[l],          lanes.theta_i[l],     lanes.theta_j[l],
                               lanes.arm_angle_i[l], lanes.arm_angle_j[l], lanes.rest_length[l], lanes.k_n[l],
                               lanes.k_bend[l],      lanes.k_bend_cross[l]};
  BeamState2<double> s = beam_law_2d(bond);
  lanes.force_x[l] = s.force_x;
  lanes.force_y[l] = s.force_y;
  lanes.torque_i[l] = s.torque_i;
  lanes.torque_j[l] = s.torque_j;
  lanes.energy[l] = s.energy;
  LoadMeasures<double> loads = load_measures_2d(s.ex, s.ey, s.force_x, s.force_y, s.torque_i, s.torque_j);
  const StressSection section{lanes.area[l], lanes.inertia[l], lanes.torsion[l], lanes.fiber[l]};
  const BondStrength strength{lanes.tensile[l], lanes.shear[l]};
  const double measure = failure_measure_of(stress_of(loads, section), ScaledStrength{strength, lanes.factor[l]});
  lanes.failure[l] = lanes.breakable[l] ? measure : 0.0;
}

[[gnu::always_inline]] inline void chunk_2d(const BeamBondArrays2D& bonds, std::size_t first, std::size_t end,
                                            BeamLanes2D& lanes) {
  const int count = static_cast<int>(end - first < std::size_t(kLanes2D) ? end - first : kLanes2D);
  // Lanes past the range repeat its first bond (results discarded): every lane runs the same code.
  for (int l = 0; l < kLanes2D; ++l) {
    const std::size_t k = l < count ? first + l : first;
    const std::int32_t i = bonds.i[k], j = bonds.j[k];
    lanes.dx[l] = bonds.position[j][0] - bonds.position[i][0];
    lanes.dy[l] = bonds.position[j][1] - bonds.position[i][1];
    lanes.theta_i[l] = bonds.orientation[i];
    lanes.theta_j[l] = bonds.orientation[j];
    const BondFrame<2>& frame = bonds.frames[bonds.frame_index[k]];
    lanes.arm_angle_i[l] = frame.arm_angle_i;
    lanes.arm_angle_j[l] = frame.arm_angle_j;
    lanes.rest_length[l] = bonds.rest_length[k];
  }
  if (bonds.per_bond_law)
    for (int l = 0; l < kLanes2D; ++l) {
      const Beam& law = bonds.per_bond_law[l < count ? first + l : first];
      lanes.k_n[l] = law.k_n;
      lanes.k_bend[l] = law.k_bend;
      lanes.k_bend_cross[l] = law.k_bend_cross;
    }
  if (bonds.strength_factor)
    for (int l = 0; l < kLanes2D; ++l) lanes.factor[l] = bonds.strength_factor[l < count ? first + l : first];
#pragma omp simd
  for (int l = 0; l < kLanes2D; ++l) evaluate_lane(lanes, l);
  for (int l = 0; l < count; ++l) {
    const std::size_t k = first + l;
    const bool live = bonds.alive[k] != 0;
    BondLoad<2>& out = bonds.load[k];
    out.force_j[0] = live ? lanes.force_x[l] : 0.0;
    out.force_j[1] = live ? lanes.force_y[l] : 0.0;
    out.torque_i = live ? lanes.torque_i[l] : 0.0;
    out.torque_j = live ? lanes.torque_j[l] : 0.0;
    bonds.energy[k] = live ? lanes.energy[l] : 0.0;
    if (bonds.failure) bonds.failure[k] = live ? lanes.failure[l] : 0.0;
  }
}

}  // namespace

// One clone per instruction set (kernels/beam_lanes.cpp); compiled with -ffp-contract=off (CMakeLists.txt),
// so the clones differ in vector width only and give the same bits as each other and the reference.
#if defined(__x86_64__) && defined(__GNUC__)
#define NUMFRAC_CLONES __attribute__((target_clones("default", "arch=x86-64-v3", "arch=x86-64-v4")))
#else
#define NUMFRAC_CLONES
#endif
NUMFRAC_CLONES
void evaluate_beam_chunk_2d(const BeamBondArrays2D& bonds, std::size_t first, std::size_t end, BeamLanes2D& lanes) {
  chunk_2d(bonds, first, end, lanes);
}
#undef NUMFRAC_CLONES

}  // namespace numfrac

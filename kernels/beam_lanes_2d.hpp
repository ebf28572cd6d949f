// The 2D co-rotational beam law evaluated on kLanes2D bonds at once, laid out as structure-of-arrays lanes so
// that the compiler turns every operation into one vector instruction (`#pragma omp simd` over a fixed trip
// count, as kernels/beam_lanes.hpp does for 3D: a bond's result does not depend on its lane or on the bonds
// beside it). Each lane runs the law's one definition, beam_law_2d (physics/beam_law_2d.hpp), which has no
// range to leave (its chord angle covers the whole circle), and the failure measure of the elliptical
// criterion by the reference's own functions (physics/fracture.hpp, with the section's and strengths'
// divisions, not reciprocals). The file is compiled without FMA contraction, so every lane gives the bits of
// the reference Beam::evaluate and failure measure, on every instruction set the loader may pick
// (tests/kernels/test_bond_kernels.cpp asserts it).
#pragma once

#include <cstddef>
#include <cstdint>

#include "model/bonds.hpp"
#include "physics/beam.hpp"

namespace numfrac {

inline constexpr int kLanes2D = 8;

struct BeamLanes2D {
  // Inputs per lane (the k_* and failure lanes are set by the caller, but for per-bond laws and factors).
  alignas(64) double dx[kLanes2D], dy[kLanes2D];  // m, x_j - x_i
  alignas(64) double theta_i[kLanes2D], theta_j[kLanes2D], arm_angle_i[kLanes2D], arm_angle_j[kLanes2D];
  alignas(64) double rest_length[kLanes2D];
  alignas(64) double k_n[kLanes2D], k_bend[kLanes2D], k_bend_cross[kLanes2D];
  // The failure measure's section (StressSection) and strengths (BondStrength, times the strength factor).
  alignas(64) double area[kLanes2D], inertia[kLanes2D], torsion[kLanes2D], fiber[kLanes2D];
  alignas(64) double tensile[kLanes2D], shear[kLanes2D], factor[kLanes2D];
  alignas(64) std::int64_t breakable[kLanes2D];  // 0: the measure is 0 (both strengths infinite)
  // Outputs per lane.
  alignas(64) double force_x[kLanes2D], force_y[kLanes2D], torque_i[kLanes2D], torque_j[kLanes2D];
  alignas(64) double energy[kLanes2D], failure[kLanes2D];
};

// The bond and particle arrays one pass reads and writes (2D; kernels/bond_forces.hpp fills it).
struct BeamBondArrays2D {
  const Vec2* position;
  const double* orientation;
  const std::int32_t* i;
  const std::int32_t* j;
  const BondFrame<2>* frames;        // the distinct frames
  const std::uint32_t* frame_index;  // per bond
  const double* rest_length;
  const std::uint8_t* alive;
  const Beam* per_bond_law;       // null: the lanes' k_* hold the range's law
  const double* strength_factor;  // per bond, or null: the factor lanes hold 1
  BondLoad<2>* load;              // out, per bond
  double* energy;                 // out, per bond
  double* failure;                // out, per bond; null: not wanted
};

// Bonds [first, min(first + kLanes2D, end)): gathers them into the lanes, evaluates, and writes loads, energy
// and failure (zero for broken bonds). kernels/beam_lanes_2d.cpp builds it for baseline x86-64, AVX2 and
// AVX-512 and the loader picks the best the CPU runs (GCC target_clones); all give the same bits.
void evaluate_beam_chunk_2d(const BeamBondArrays2D& bonds, std::size_t first, std::size_t end, BeamLanes2D& lanes);

}  // namespace numfrac

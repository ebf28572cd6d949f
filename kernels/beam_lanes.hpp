// The 3D co-rotational beam law evaluated on kLanes bonds at once, laid out as structure-of-arrays lanes so
// that the compiler turns every operation into one vector instruction (`#pragma omp simd` over a fixed trip
// count: no remainder loop, so every lane runs the same instructions and a bond's result does not depend on
// its position in the list: the determinism contract holds across ranks and threads). Each lane runs the
// law's one definition, beam_law_3d (physics/beam_law.hpp), as the reference Beam::evaluate does, but with
// the angles' branches made selects (SeriesAngles): the three angles (two bends and the twist) take their
// small-angle series, valid when the cosine is positive and |sin| < 0.05 cos (every elastic bond); a lane
// outside that range is flagged and the caller evaluates that bond with the reference law. The failure
// measure of the elliptical criterion (physics/fracture.hpp, the same source as the reference's) is computed
// in the same pass. The gather into the lanes and the write-back of the results move rows of four doubles and
// transpose them with shuffles (beam_lanes.cpp). tests/kernels/test_bond_kernels.cpp compares the lanes with
// Beam::evaluate on random inputs.
#pragma once

#include <cstddef>
#include <cstdint>

#include "model/bonds.hpp"
#include "physics/beam.hpp"

namespace numfrac {

inline constexpr int kLanes = 8;

struct BeamLanes {
  // Inputs per lane.
  alignas(64) double d[3][kLanes];                                                              // m, x_j - x_i
  alignas(64) double qi[4][kLanes], qj[4][kLanes];                                              // w, x, y, z
  alignas(64) double arm_i[3][kLanes], arm_j[3][kLanes], perp_i[3][kLanes], perp_j[3][kLanes];  // body frames
  alignas(64) double rest_length[kLanes];
  alignas(64) double k_n[kLanes], k_bend[kLanes], k_twist[kLanes], k_bend_cross[kLanes];
  // Section and strengths for the failure measure, as reciprocals (physics/fracture.hpp SectionFactors,
  // StrengthFactors): c/I and c/J are 0 where I or J is; infinite strengths give inverse 0 (measure 0).
  alignas(64) double inv_area[kLanes], bend_modulus[kLanes], twist_modulus[kLanes];
  alignas(64) double inv_tensile[kLanes], inv_shear[kLanes];
  // The strengths before a bond's strength factor, Pa (set with the inv_* lanes): where the arrays carry
  // per-bond factors, the gather takes inv_tensile = 1 / (factor tensile) from them, vector for vector.
  alignas(64) double tensile_strength[kLanes], shear_strength[kLanes];
  // Outputs per lane.
  alignas(64) double force_j[3][kLanes], torque_i[3][kLanes], torque_j[3][kLanes];
  alignas(64) double energy[kLanes], failure[kLanes];
  // 1: an angle is outside the series' range, use the reference law. As wide as a double: with a narrower
  // flag the 512-bit vectorisation would need 16 iterations (16 ints fill a vector), so GCC fell back to
  // 256-bit vectors, two per value, and spilled (docs/performance.md).
  alignas(64) std::int64_t outside_series[kLanes];
};

// The bond and particle arrays one pass reads and writes (3D; kernels/bond_forces.hpp fills it).
struct BeamBondArrays {
  const Vec3* position;
  const Quat* orientation;
  const std::int32_t* i;
  const std::int32_t* j;
  const BondFrame<3>* frames;        // the distinct frames
  const std::uint32_t* frame_index;  // per bond
  const double* rest_length;
  const std::uint8_t* alive;
  const Beam* per_bond_law;  // null: the lanes' k_* hold the range's law
  // Per bond (strength disorder), or null: the lanes' inv_tensile and inv_shear hold the bonds' strengths.
  const double* strength_factor;
  BondLoad<3>* load;  // out, per bond
  double* energy;     // out, per bond
  double* failure;    // out, per bond; null: not wanted
};

// Bonds [first, min(first + kLanes, end)): gathers them into the lanes (the k_* and failure lanes are set by
// the caller, but for per_bond_law and strength_factor), evaluates, and writes loads, energy and failure
// (zero for broken bonds).
// Returns a bit mask of the lanes whose bond is outside the series: the caller evaluates those with the
// reference law. kernels/beam_lanes.cpp builds it for baseline x86-64, AVX2+FMA and AVX-512 and the loader
// picks the best the CPU runs (GCC target_clones).
unsigned evaluate_beam_chunk(const BeamBondArrays& bonds, std::size_t first, std::size_t end, BeamLanes& lanes);

// The bonds bond_of[0..kLanes) (any bonds, repeats allowed), for the listed passes (kernels/bond_listed.hpp):
// gathers and evaluates them and leaves the results in the lanes' outputs (load, energy and failure arrays
// are not used; broken bonds are not zeroed). The arithmetic is evaluate_beam_chunk's, so a bond's result is
// the same bits by either call. Returns the bit mask of the lanes outside the series.
unsigned evaluate_beam_lanes(const BeamBondArrays& bonds, const std::size_t* bond_of, BeamLanes& lanes);

}  // namespace numfrac

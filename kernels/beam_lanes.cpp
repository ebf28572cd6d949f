#include "kernels/beam_lanes.hpp"

#include <cstdint>
#include <cstring>

#include "physics/fracture.hpp"

namespace numfrac {

namespace {
// The gather and write-back move each bond's values as rows of four doubles and transpose eight rows into
// four lanes arrays (and back) with shuffles, instead of one scalar load and store per value. GCC's vector
// extensions, so that every clone compiles them (the AVX-512 clone as one 512-bit shuffle per step, the
// baseline as pairs of SSE2 operations). Copies and subtractions: the same bits as scalar code.
// The helpers below pass vectors by value; they are always inlined, so the warning about the ABI of such
// calls between objects built for different instruction sets does not apply.
#pragma GCC diagnostic ignored "-Wpsabi"
typedef double Row4 __attribute__((vector_size(32)));
typedef double Lane8 __attribute__((vector_size(64)));
typedef std::int64_t Mask8 __attribute__((vector_size(64)));
static_assert(kLanes == 8, "the transposes are written for eight lanes");
static_assert(sizeof(Vec3) == 3 * sizeof(double) && sizeof(Quat) == 4 * sizeof(double));
static_assert(sizeof(BondFrame<3>) == 12 * sizeof(double), "a frame is read as three rows of four doubles");
static_assert(sizeof(BondLoad<3>) == 9 * sizeof(double), "eight loads are written as 72 consecutive doubles");

[[gnu::always_inline]] inline Row4 load_row(const double* p) {
  Row4 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
[[gnu::always_inline]] inline Row4 load_vec3(const Vec3& v) { return Row4{v[0], v[1], v[2], 0.0}; }
[[gnu::always_inline]] inline Lane8 load_lanes(const double* p) {
  Lane8 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
[[gnu::always_inline]] inline void store_lanes(double* p, Lane8 v) { std::memcpy(p, &v, sizeof v); }
[[gnu::always_inline]] inline void store_row(double* p, Row4 v) { std::memcpy(p, &v, sizeof v); }

// Row l's element c into column c's lane l.
[[gnu::always_inline]] inline void rows_to_columns(const Row4 (&row)[kLanes], Lane8 (&column)[4]) {
  const Lane8 z0 = __builtin_shufflevector(row[0], row[4], 0, 1, 2, 3, 4, 5, 6, 7);
  const Lane8 z1 = __builtin_shufflevector(row[1], row[5], 0, 1, 2, 3, 4, 5, 6, 7);
  const Lane8 z2 = __builtin_shufflevector(row[2], row[6], 0, 1, 2, 3, 4, 5, 6, 7);
  const Lane8 z3 = __builtin_shufflevector(row[3], row[7], 0, 1, 2, 3, 4, 5, 6, 7);
  const Lane8 t0 = __builtin_shufflevector(z0, z1, 0, 8, 2, 10, 4, 12, 6, 14);
  const Lane8 t1 = __builtin_shufflevector(z0, z1, 1, 9, 3, 11, 5, 13, 7, 15);
  const Lane8 t2 = __builtin_shufflevector(z2, z3, 0, 8, 2, 10, 4, 12, 6, 14);
  const Lane8 t3 = __builtin_shufflevector(z2, z3, 1, 9, 3, 11, 5, 13, 7, 15);
  column[0] = __builtin_shufflevector(t0, t2, 0, 1, 8, 9, 4, 5, 12, 13);
  column[1] = __builtin_shufflevector(t1, t3, 0, 1, 8, 9, 4, 5, 12, 13);
  column[2] = __builtin_shufflevector(t0, t2, 2, 3, 10, 11, 6, 7, 14, 15);
  column[3] = __builtin_shufflevector(t1, t3, 2, 3, 10, 11, 6, 7, 14, 15);
}
// The inverse: column c's lane l into row l's element c.
[[gnu::always_inline]] inline void columns_to_rows(const Lane8 (&column)[4], Row4 (&row)[kLanes]) {
  const Lane8 t0 = __builtin_shufflevector(column[0], column[2], 0, 1, 8, 9, 4, 5, 12, 13);
  const Lane8 t2 = __builtin_shufflevector(column[0], column[2], 2, 3, 10, 11, 6, 7, 14, 15);
  const Lane8 t1 = __builtin_shufflevector(column[1], column[3], 0, 1, 8, 9, 4, 5, 12, 13);
  const Lane8 t3 = __builtin_shufflevector(column[1], column[3], 2, 3, 10, 11, 6, 7, 14, 15);
  const Lane8 z0 = __builtin_shufflevector(t0, t1, 0, 8, 2, 10, 4, 12, 6, 14);
  const Lane8 z1 = __builtin_shufflevector(t0, t1, 1, 9, 3, 11, 5, 13, 7, 15);
  const Lane8 z2 = __builtin_shufflevector(t2, t3, 0, 8, 2, 10, 4, 12, 6, 14);
  const Lane8 z3 = __builtin_shufflevector(t2, t3, 1, 9, 3, 11, 5, 13, 7, 15);
  row[0] = __builtin_shufflevector(z0, z0, 0, 1, 2, 3);
  row[4] = __builtin_shufflevector(z0, z0, 4, 5, 6, 7);
  row[1] = __builtin_shufflevector(z1, z1, 0, 1, 2, 3);
  row[5] = __builtin_shufflevector(z1, z1, 4, 5, 6, 7);
  row[2] = __builtin_shufflevector(z2, z2, 0, 1, 2, 3);
  row[6] = __builtin_shufflevector(z2, z2, 4, 5, 6, 7);
  row[3] = __builtin_shufflevector(z3, z3, 0, 1, 2, 3);
  row[7] = __builtin_shufflevector(z3, z3, 4, 5, 6, 7);
}
[[gnu::always_inline]] inline Lane8 masked(Lane8 v, Mask8 keep) {
  return reinterpret_cast<Lane8>(reinterpret_cast<Mask8>(v) & keep);
}

// Lane l: the law (physics/beam_law.hpp) and the failure measure (physics/fracture.hpp), the reference's
// source with the series' angles (SeriesAngles) and the section's reciprocals. A function of its own, called
// from the `omp simd` loop, so that its aggregates are the function's locals: the loop's own locals would be
// privatised per lane into arrays of structures before inlining, which the vectoriser cannot use.
[[gnu::always_inline]] inline void evaluate_lane(BeamLanes& lanes, int l) {
  const BeamBond3<double> bond{{lanes.d[0][l], lanes.d[1][l], lanes.d[2][l]},
                               {lanes.qi[0][l], lanes.qi[1][l], lanes.qi[2][l], lanes.qi[3][l]},
                               {lanes.qj[0][l], lanes.qj[1][l], lanes.qj[2][l], lanes.qj[3][l]},
                               {lanes.arm_i[0][l], lanes.arm_i[1][l], lanes.arm_i[2][l]},
                               {lanes.arm_j[0][l], lanes.arm_j[1][l], lanes.arm_j[2][l]},
                               {lanes.perp_i[0][l], lanes.perp_i[1][l], lanes.perp_i[2][l]},
                               {lanes.perp_j[0][l], lanes.perp_j[1][l], lanes.perp_j[2][l]},
                               lanes.rest_length[l],
                               lanes.k_n[l],
                               lanes.k_bend[l],
                               lanes.k_twist[l],
                               lanes.k_bend_cross[l]};
  BeamState3<double> s = beam_law_3d<SeriesAngles>(bond);
  lanes.force_j[0][l] = s.force_j.x;
  lanes.force_j[1][l] = s.force_j.y;
  lanes.force_j[2][l] = s.force_j.z;
  lanes.torque_i[0][l] = s.torque_i.x;
  lanes.torque_i[1][l] = s.torque_i.y;
  lanes.torque_i[2][l] = s.torque_i.z;
  lanes.torque_j[0][l] = s.torque_j.x;
  lanes.torque_j[1][l] = s.torque_j.y;
  lanes.torque_j[2][l] = s.torque_j.z;
  lanes.energy[l] = s.energy;
  lanes.outside_series[l] = s.in_series ? 0 : 1;
  // In the same pass, so the fracture test needs no second sweep over the bonds.
  LoadMeasures<double> loads = load_measures(s.e, s.force_j, s.torque_i, s.torque_j);
  const SectionFactors<double> section{lanes.inv_area[l], lanes.bend_modulus[l], lanes.twist_modulus[l]};
  const StrengthFactors<double> strength{lanes.inv_tensile[l], lanes.inv_shear[l]};
  lanes.failure[l] = failure_measure_of(stress_of(loads, section), strength);
}

[[gnu::always_inline]] inline void evaluate_lanes(BeamLanes& lanes) {
#pragma omp simd
  for (int l = 0; l < kLanes; ++l) evaluate_lane(lanes, l);
}

// Gathers the bonds bond_of[0..kLanes) into the lanes (the k_* lanes too when the bonds have laws of their own).
[[gnu::always_inline]] inline void gather_lanes(const BeamBondArrays& bonds, const std::size_t* bond_of,
                                                BeamLanes& lanes) {
  alignas(64) std::int32_t end_i[kLanes], end_j[kLanes];
  for (int l = 0; l < kLanes; ++l) {
    end_i[l] = bonds.i[bond_of[l]];
    end_j[l] = bonds.j[bond_of[l]];
  }
  Row4 row[kLanes];
  Lane8 column[4];
  for (int l = 0; l < kLanes; ++l) row[l] = load_vec3(bonds.position[end_j[l]]) - load_vec3(bonds.position[end_i[l]]);
  rows_to_columns(row, column);
  for (int a = 0; a < 3; ++a) store_lanes(lanes.d[a], column[a]);
  for (int l = 0; l < kLanes; ++l) row[l] = load_row(&bonds.orientation[end_i[l]].w);
  rows_to_columns(row, column);
  for (int a = 0; a < 4; ++a) store_lanes(lanes.qi[a], column[a]);
  for (int l = 0; l < kLanes; ++l) row[l] = load_row(&bonds.orientation[end_j[l]].w);
  rows_to_columns(row, column);
  for (int a = 0; a < 4; ++a) store_lanes(lanes.qj[a], column[a]);
  // A frame's 12 doubles (arm_i, arm_j, perp_i, perp_j) as three rows of four.
  const double* frame[kLanes];
  for (int l = 0; l < kLanes; ++l) frame[l] = bonds.frames[bonds.frame_index[bond_of[l]]].arm_i.c.data();
  double* const frame_lanes[12] = {lanes.arm_i[0],  lanes.arm_i[1],  lanes.arm_i[2],  lanes.arm_j[0],
                                   lanes.arm_j[1],  lanes.arm_j[2],  lanes.perp_i[0], lanes.perp_i[1],
                                   lanes.perp_i[2], lanes.perp_j[0], lanes.perp_j[1], lanes.perp_j[2]};
  for (int part = 0; part < 3; ++part) {
    for (int l = 0; l < kLanes; ++l) row[l] = load_row(frame[l] + 4 * part);
    rows_to_columns(row, column);
    for (int a = 0; a < 4; ++a) store_lanes(frame_lanes[4 * part + a], column[a]);
  }
  for (int l = 0; l < kLanes; ++l) lanes.rest_length[l] = bonds.rest_length[bond_of[l]];
  if (bonds.strength_factor) {
    // The division of set_failure_lane (bond_forces.hpp) with the same operands in the same order, so the
    // same bits, as one vector division per array instead of a scalar one per lane.
    alignas(64) double factor[kLanes];
    for (int l = 0; l < kLanes; ++l) factor[l] = bonds.strength_factor[bond_of[l]];
#pragma omp simd
    for (int l = 0; l < kLanes; ++l) {
      lanes.inv_tensile[l] = 1.0 / (factor[l] * lanes.tensile_strength[l]);
      lanes.inv_shear[l] = 1.0 / (factor[l] * lanes.shear_strength[l]);
    }
  }
  if (bonds.per_bond_law)
    for (int l = 0; l < kLanes; ++l) {
      const Beam& law = bonds.per_bond_law[bond_of[l]];
      lanes.k_n[l] = law.k_n;
      lanes.k_bend[l] = law.k_bend;
      lanes.k_twist[l] = law.k_twist;
      lanes.k_bend_cross[l] = law.k_bend_cross;
    }
}

[[gnu::always_inline]] inline unsigned beam_lanes(const BeamBondArrays& bonds, const std::size_t* bond_of,
                                                  BeamLanes& lanes) {
  gather_lanes(bonds, bond_of, lanes);
  evaluate_lanes(lanes);
  unsigned outside = 0;
  for (int l = 0; l < kLanes; ++l)
    if (lanes.outside_series[l]) outside |= 1u << l;
  return outside;
}

[[gnu::always_inline]] inline unsigned beam_chunk(const BeamBondArrays& bonds, std::size_t first, std::size_t end,
                                                  BeamLanes& lanes) {
  alignas(64) std::size_t bond_of[kLanes];
  // Lanes past the range repeat its first bond (results discarded): every lane runs the same code.
  for (int l = 0; l < kLanes; ++l) bond_of[l] = first + l < end ? first + l : first;
  gather_lanes(bonds, bond_of, lanes);
  evaluate_lanes(lanes);
  unsigned fallback = 0;
  const int count = static_cast<int>(end - first < std::size_t(kLanes) ? end - first : kLanes);
  if (count == kLanes) {
    // Eight consecutive bonds: their loads are 72 consecutive doubles, written as two rows of four per bond
    // and the ninth value; broken bonds get zeros.
    Mask8 keep;
    for (int l = 0; l < kLanes; ++l) {
      const bool live = bonds.alive[first + l] != 0;
      keep[l] = live ? -1 : 0;
      if (live && lanes.outside_series[l]) fallback |= 1u << l;
    }
    const Lane8 front[4] = {masked(load_lanes(lanes.force_j[0]), keep), masked(load_lanes(lanes.force_j[1]), keep),
                            masked(load_lanes(lanes.force_j[2]), keep), masked(load_lanes(lanes.torque_i[0]), keep)};
    const Lane8 back[4] = {masked(load_lanes(lanes.torque_i[1]), keep), masked(load_lanes(lanes.torque_i[2]), keep),
                           masked(load_lanes(lanes.torque_j[0]), keep), masked(load_lanes(lanes.torque_j[1]), keep)};
    const Lane8 last = masked(load_lanes(lanes.torque_j[2]), keep);
    Row4 front_row[kLanes], back_row[kLanes];
    columns_to_rows(front, front_row);
    columns_to_rows(back, back_row);
    double* const out = reinterpret_cast<double*>(bonds.load + first);
    for (int l = 0; l < kLanes; ++l) {
      store_row(out + 9 * l, front_row[l]);
      store_row(out + 9 * l + 4, back_row[l]);
      out[9 * l + 8] = last[l];
    }
    store_lanes(bonds.energy + first, masked(load_lanes(lanes.energy), keep));
    if (bonds.failure) store_lanes(bonds.failure + first, masked(load_lanes(lanes.failure), keep));
    return fallback;
  }
  for (int l = 0; l < count; ++l) {
    const std::size_t k = first + l;
    const bool live = bonds.alive[k] != 0;
    if (live && lanes.outside_series[l]) fallback |= 1u << l;
    BondLoad<3>& out = bonds.load[k];
    for (int a = 0; a < 3; ++a) {
      out.force_j[a] = live ? lanes.force_j[a][l] : 0.0;
      out.torque_i[a] = live ? lanes.torque_i[a][l] : 0.0;
      out.torque_j[a] = live ? lanes.torque_j[a][l] : 0.0;
    }
    bonds.energy[k] = live ? lanes.energy[l] : 0.0;
    if (bonds.failure) bonds.failure[k] = live ? lanes.failure[l] : 0.0;
  }
  return fallback;
}

}  // namespace

// One clone per instruction set; x86-64 only (elsewhere the compiler's default target). The clones differ
// only in vector width and FMA contraction, so results may differ in the last bits between machines of
// different kinds, never between ranks or threads on one kind (docs/performance.md).
#if defined(__x86_64__) && defined(__GNUC__)
#define NUMFRAC_CLONES __attribute__((target_clones("default", "arch=x86-64-v3", "arch=x86-64-v4")))
#else
#define NUMFRAC_CLONES
#endif
NUMFRAC_CLONES
unsigned evaluate_beam_chunk(const BeamBondArrays& bonds, std::size_t first, std::size_t end, BeamLanes& lanes) {
  return beam_chunk(bonds, first, end, lanes);
}
NUMFRAC_CLONES
unsigned evaluate_beam_lanes(const BeamBondArrays& bonds, const std::size_t* bond_of, BeamLanes& lanes) {
  return beam_lanes(bonds, bond_of, lanes);
}
#undef NUMFRAC_CLONES

}  // namespace numfrac

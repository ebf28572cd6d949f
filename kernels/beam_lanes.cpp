#include "kernels/beam_lanes.hpp"

#include <cmath>
#include <cstdint>
#include <cstring>

namespace numfrac {

namespace {
// atan(t) / t as a series in t^2, for |t| < 0.05 (bond_angle's series).
template <class T>
[[gnu::always_inline]] inline T atan_ratio(T t2) {
  return T(1) - t2 * (T(1.0 / 3.0) - t2 * (T(1.0 / 5.0) - t2 * (T(1.0 / 7.0) - t2 * (T(1.0 / 9.0) - t2 * T(1.0 / 11.0)))));
}
// Body-frame vector into space: v' = v + w t + u x t, t = 2 u x v (vec.hpp rotate). Always inlined: a call
// inside the lanes loop would keep it scalar.
template <class T>
[[gnu::always_inline]] inline void rotate(T qw, T qx, T qy, T qz, T vx, T vy, T vz, T& ox, T& oy, T& oz) {
  const T tx = T(2) * (qy * vz - qz * vy), ty = T(2) * (qz * vx - qx * vz), tz = T(2) * (qx * vy - qy * vx);
  ox = vx + qw * tx + (qy * tz - qz * ty);
  oy = vy + qw * ty + (qz * tx - qx * tz);
  oz = vz + qw * tz + (qx * ty - qy * tx);
}
}  // namespace

namespace {
// The gather and write-back move each bond's values as rows of four doubles and transpose eight rows into
// four lanes arrays (and back) with shuffles, instead of one scalar load and store per value. GCC's vector
// extensions, so that every clone compiles them
// (the AVX-512 clone as one 512-bit shuffle per step, the baseline as pairs of SSE2 operations). Copies,
// subtractions and roundings as static_cast's: the same bits as scalar code.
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
[[gnu::always_inline]] inline Lane8 masked(Lane8 v, Mask8 keep) { return reinterpret_cast<Lane8>(reinterpret_cast<Mask8>(v) & keep); }

[[gnu::always_inline]] inline void evaluate_lanes(BeamLanes& lanes) {
  using T = double;
  auto& [d, qi, qj, arm_i, arm_j, perp_i, perp_j, rest_length, k_n, k_bend, k_twist, k_bend_cross, inv_area,
         bend_modulus, twist_modulus, inv_tensile, inv_shear, tensile_strength, shear_strength, force_j, torque_i,
         torque_j, energy, failure, outside_series] = lanes;
  auto max_of = [](T a, T b) { return a > b ? a : b; };  // a select, unlike fmax's NaN rules
#pragma omp simd
  for (int l = 0; l < kLanes; ++l) {
    const T dx = d[0][l], dy = d[1][l], dz = d[2][l];
    const T r = std::sqrt(dx * dx + dy * dy + dz * dz);
    const T inv_r = T(1.0) / r;
    const T ex = inv_r * dx, ey = inv_r * dy, ez = inv_r * dz;
    const T stretch = r - rest_length[l];
    const T axial_force = -k_n[l] * stretch;
    T fx = axial_force * ex, fy = axial_force * ey, fz = axial_force * ez;

    T aix, aiy, aiz, ajx, ajy, ajz, pix, piy, piz, pjx, pjy, pjz;
    rotate(qi[0][l], qi[1][l], qi[2][l], qi[3][l], arm_i[0][l], arm_i[1][l], arm_i[2][l], aix, aiy, aiz);
    rotate(qj[0][l], qj[1][l], qj[2][l], qj[3][l], arm_j[0][l], arm_j[1][l], arm_j[2][l], ajx, ajy, ajz);
    rotate(qi[0][l], qi[1][l], qi[2][l], qi[3][l], perp_i[0][l], perp_i[1][l], perp_i[2][l], pix, piy, piz);
    rotate(qj[0][l], qj[1][l], qj[2][l], qj[3][l], perp_j[0][l], perp_j[1][l], perp_j[2][l], pjx, pjy, pjz);

    // Bending: w_i = e x A_i, w_j = A_j x e; psi = f(|w|) w.
    const T wix = ey * aiz - ez * aiy, wiy = ez * aix - ex * aiz, wiz = ex * aiy - ey * aix;
    const T wjx = ajy * ez - ajz * ey, wjy = ajz * ex - ajx * ez, wjz = ajx * ey - ajy * ex;
    const T si = std::sqrt(wix * wix + wiy * wiy + wiz * wiz), ci = ex * aix + ey * aiy + ez * aiz;
    const T sj = std::sqrt(wjx * wjx + wjy * wjy + wjz * wjz), cj = -(ex * ajx + ey * ajy + ez * ajz);
    // Bitwise & and selects only: short-circuit operators would be branches, which do not vectorise.
    const bool series_i = (ci > T(0.0)) & (si < T(0.05) * ci), series_j = (cj > T(0.0)) & (sj < T(0.05) * cj);
    const T inv_ci = T(1.0) / (series_i ? ci : T(1.0)), inv_cj = T(1.0) / (series_j ? cj : T(1.0));
    // angle = t atan_ratio(t^2) with t = s/c, so angle/s = atan_ratio/c: no division by s.
    const T ti = si * inv_ci, tj = sj * inv_cj;
    const T ratio_i = atan_ratio(ti * ti), ratio_j = atan_ratio(tj * tj);
    const T angle_i = ti * ratio_i, angle_j = tj * ratio_j;
    const bool tiny_i = si < T(1e-4), tiny_j = sj < T(1e-4);
    const T si_safe = tiny_i ? T(1.0) : si, sj_safe = tiny_j ? T(1.0) : sj;
    const T f_big_i = ratio_i * inv_ci, f_big_j = ratio_j * inv_cj;
    // Both arms computed, then selected: a division inside a conditional arm would stay a branch. s^2 (1/6)
    // instead of the reference's s^2 / 6: at most an ulp of s^2/6 < 2e-9, which the sum with 1 rounds away.
    const T f_tiny_i = T(1.0) + si * si * T(1.0 / 6.0), f_tiny_j = T(1.0) + sj * sj * T(1.0 / 6.0);
    const T h_tiny_i = T(1.0) / T(3.0) + T(0.3) * si * si, h_tiny_j = T(1.0) / T(3.0) + T(0.3) * sj * sj;
    // Beam::evaluate's arithmetic, so that the lanes match the reference law to round-off. (The series
    // divided through, h = (1 - atan_ratio) / t^2 / c^3, has fewer divisions but a longer chain of dependent
    // operations, and measured 15 % slower: docs/performance.md.)
    const T h_big_i = (inv_ci - f_big_i) / (si_safe * si_safe);
    const T h_big_j = (inv_cj - f_big_j) / (sj_safe * sj_safe);
    const T f_i = tiny_i ? f_tiny_i : f_big_i, f_j = tiny_j ? f_tiny_j : f_big_j;
    const T h_i = tiny_i ? h_tiny_i : h_big_i, h_j = tiny_j ? h_tiny_j : h_big_j;
    const T psix_i = f_i * wix, psiy_i = f_i * wiy, psiz_i = f_i * wiz;
    const T psix_j = f_j * wjx, psiy_j = f_j * wjy, psiz_j = f_j * wjz;
    const T kb = k_bend[l], kc = k_bend_cross[l];
    const T gix = kb * psix_i + kc * psix_j, giy = kb * psiy_i + kc * psiy_j, giz = kb * psiz_i + kc * psiz_j;
    const T gjx = kb * psix_j + kc * psix_i, gjy = kb * psiy_j + kc * psiy_i, gjz = kb * psiz_j + kc * psiz_i;
    const T hgi = h_i * (gix * wix + giy * wiy + giz * wiz), hgj = h_j * (gjx * wjx + gjy * wjy + gjz * wjz);
    const T Gix = f_i * gix + hgi * wix, Giy = f_i * giy + hgi * wiy, Giz = f_i * giz + hgi * wiz;
    const T Gjx = f_j * gjx + hgj * wjx, Gjy = f_j * gjy + hgj * wjy, Gjz = f_j * gjz + hgj * wjz;
    // dU/de = A_i x G_i - A_j x G_j.
    T dex = (aiy * Giz - aiz * Giy) - (ajy * Gjz - ajz * Gjy);
    T dey = (aiz * Gix - aix * Giz) - (ajz * Gjx - ajx * Gjz);
    T dez = (aix * Giy - aiy * Gix) - (ajx * Gjy - ajy * Gjx);
    // torque_i = -A_i x (G_i x e), torque_j = A_j x (G_j x e).
    const T cix = Giy * ez - Giz * ey, ciy = Giz * ex - Gix * ez, ciz = Gix * ey - Giy * ex;
    const T cjx = Gjy * ez - Gjz * ey, cjy = Gjz * ex - Gjx * ez, cjz = Gjx * ey - Gjy * ex;
    T tix = -(aiy * ciz - aiz * ciy), tiy = -(aiz * cix - aix * ciz), tiz = -(aix * ciy - aiy * cix);
    T tjx = ajy * cjz - ajz * cjy, tjy = ajz * cjx - ajx * cjz, tjz = ajx * cjy - ajy * cjx;

    // Twist: signed angle between the perpendicular markers projected on the plane normal to e.
    const T e_pi = ex * pix + ey * piy + ez * piz, e_pj = ex * pjx + ey * pjy + ez * pjz;
    const T pijx = piy * pjz - piz * pjy, pijy = piz * pjx - pix * pjz, pijz = pix * pjy - piy * pjx;
    const T y = ex * pijx + ey * pijy + ez * pijz;
    const T x = (pix * pjx + piy * pjy + piz * pjz) - e_pi * e_pj;
    const bool series_twist = (x > T(0.0)) & (std::fabs(y) < T(0.05) * x);
    const T tw = y / (series_twist ? x : T(1.0));
    const T twist = tw * atan_ratio(tw * tw);
    const T scale = k_twist[l] * twist / (x * x + y * y);
    const T gex = x * pijx + y * (e_pj * pix + e_pi * pjx);
    const T gey = x * pijy + y * (e_pj * piy + e_pi * pjy);
    const T gez = x * pijz + y * (e_pj * piz + e_pi * pjz);
    // grad_pi = x (P_j x e) - y (P_j - e_pj e); grad_pj = x (e x P_i) - y (P_i - e_pi e).
    const T gpix = x * (pjy * ez - pjz * ey) - y * (pjx - e_pj * ex);
    const T gpiy = x * (pjz * ex - pjx * ez) - y * (pjy - e_pj * ey);
    const T gpiz = x * (pjx * ey - pjy * ex) - y * (pjz - e_pj * ez);
    const T gpjx = x * (ey * piz - ez * piy) - y * (pix - e_pi * ex);
    const T gpjy = x * (ez * pix - ex * piz) - y * (piy - e_pi * ey);
    const T gpjz = x * (ex * piy - ey * pix) - y * (piz - e_pi * ez);
    tix -= scale * (piy * gpiz - piz * gpiy);
    tiy -= scale * (piz * gpix - pix * gpiz);
    tiz -= scale * (pix * gpiy - piy * gpix);
    tjx -= scale * (pjy * gpjz - pjz * gpjy);
    tjy -= scale * (pjz * gpjx - pjx * gpjz);
    tjz -= scale * (pjx * gpjy - pjy * gpjx);

    dex += scale * gex;
    dey += scale * gey;
    dez += scale * gez;
    const T de_e = dex * ex + dey * ey + dez * ez;
    fx -= inv_r * (dex - de_e * ex);
    fy -= inv_r * (dey - de_e * ey);
    fz -= inv_r * (dez - de_e * ez);

    force_j[0][l] = fx;
    force_j[1][l] = fy;
    force_j[2][l] = fz;
    torque_i[0][l] = tix;
    torque_i[1][l] = tiy;
    torque_i[2][l] = tiz;
    torque_j[0][l] = tjx;
    torque_j[1][l] = tjy;
    torque_j[2][l] = tjz;
    energy[l] = T(0.5) * k_n[l] * stretch * stretch + T(0.5) * kb * (angle_i * angle_i + angle_j * angle_j) +
                kc * (psix_i * psix_j + psiy_i * psiy_j + psiz_i * psiz_j) + T(0.5) * k_twist[l] * twist * twist;
    outside_series[l] = (series_i & series_j & series_twist) ? 0 : 1;

    // Failure measure (fracture.hpp bond_stress and failure_measure).
    const T axial = -(fx * ex + fy * ey + fz * ez);
    const T vx = fx + axial * ex, vy = fy + axial * ey, vz = fz + axial * ez;
    const T transverse = std::sqrt(vx * vx + vy * vy + vz * vz);
    const T ti_e = tix * ex + tiy * ey + tiz * ez, tj_e = tjx * ex + tjy * ey + tjz * ez;
    const T bix = tix - ti_e * ex, biy = tiy - ti_e * ey, biz = tiz - ti_e * ez;
    const T bjx = tjx - tj_e * ex, bjy = tjy - tj_e * ey, bjz = tjz - tj_e * ez;
    // max(sqrt a, sqrt b) = sqrt(max(a, b)) bit for bit (sqrt is correctly rounded and monotonic), one sqrt.
    const T bend_moment = std::sqrt(max_of(bix * bix + biy * biy + biz * biz, bjx * bjx + bjy * bjy + bjz * bjz));
    const T twist_moment = max_of(std::fabs(ti_e), std::fabs(tj_e));
    const T normal = axial * inv_area[l] + bend_moment * bend_modulus[l];
    const T shear_stress = transverse * inv_area[l] + twist_moment * twist_modulus[l];
    const T tension = max_of(normal, T(0.0)) * inv_tensile[l];
    const T shear_ratio = shear_stress * inv_shear[l];
    failure[l] = tension * tension + shear_ratio * shear_ratio;
  }
}


// Gathers the bonds bond_of[0..kLanes) into the lanes (the k_* lanes too when the bonds have laws of their own).
[[gnu::always_inline]] inline void gather_lanes(const BeamBondArrays& bonds, const std::size_t* bond_of, BeamLanes& lanes) {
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
  double* const frame_lanes[12] = {lanes.arm_i[0], lanes.arm_i[1], lanes.arm_i[2], lanes.arm_j[0],
                              lanes.arm_j[1], lanes.arm_j[2], lanes.perp_i[0], lanes.perp_i[1],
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

[[gnu::always_inline]] inline unsigned beam_lanes(const BeamBondArrays& bonds, const std::size_t* bond_of, BeamLanes& lanes) {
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

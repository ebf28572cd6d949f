// Every optimised bond kernel against its plain reference twin (kernels/bond_forces.hpp) on random inputs:
// random positions, orientations and bond frames, bonds in the elastic range (the vector lanes' series),
// bonds far outside it (the lanes' fallback to the reference law), bonds with s < 1e-4 (the tiny-angle
// series), broken bonds, infinite strengths, and per-bond laws, sections and strength factors.
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "kernels/bond_forces.hpp"
#include "kernels/bond_stream.hpp"
#include "model/hash_random.hpp"
#include "physics/beam.hpp"

namespace {

using namespace numfrac;

struct RandomBonds {
  Particles<3> particles;
  Bonds<3> bonds;
  std::vector<BondType> types;
  std::vector<Beam> per_bond_law;
  std::vector<StressSection> per_bond_section;
  std::vector<BondStrength> per_bond_strength;
  BondLawTable laws() const { return {types, per_bond_law, per_bond_section, per_bond_strength}; }
};

double uniform(std::uint64_t key) { return hashed_uniform(key); }  // in [-1, 1)

Vec3 random_vector(std::uint64_t key, double scale) {
  return {{scale * uniform(key), scale * uniform(key + 1), scale * uniform(key + 2)}};
}

// n_bonds bonds between 2 n_bonds particles spaced 0.01 m; bond k's ends are turned by angle_of(k) rad about
// random axes after the frames were made, and moved by 1e-4 m at random (or, sideways = false, by up to
// 1e-5 m along the bond).
template <class AngleOf>
RandomBonds make_bonds(std::size_t n_bonds, AngleOf angle_of, bool per_bond, bool sideways = true) {
  RandomBonds r;
  Particles<3>& p = r.particles;
  p.resize(2 * n_bonds);
  p.n_owned = 2 * n_bonds;
  BondType type;
  type.beam = Beam{2.0e7, 40.0, 30.0, 10.0};
  type.stress_section = StressSection{7.85e-5, 4.9e-10, 9.8e-10, 0.005};
  type.strength = BondStrength{3.0e6, 6.0e6};
  r.types = {type};
  for (std::size_t k = 0; k < n_bonds; ++k) {
    const std::size_t i = 2 * k, j = 2 * k + 1;
    const std::uint64_t key = 1000 * k;
    p.position[i] = random_vector(key, 1.0);
    Vec3 axis = random_vector(key + 3, 1.0);
    axis *= 0.01 / norm(axis);
    p.position[j] = p.position[i] + axis;
    p.orientation[i] = quat_from_rotation_vector(random_vector(key + 6, 3.0));
    p.orientation[j] = quat_from_rotation_vector(random_vector(key + 9, 3.0));
    p.global_id[i] = static_cast<std::int64_t>(i);
    p.global_id[j] = static_cast<std::int64_t>(j);
    r.bonds.add(static_cast<std::int32_t>(i), static_cast<std::int32_t>(j), 0, 0.01,
                make_bond_frame(p.position[i], p.position[j], p.orientation[i], p.orientation[j]));
    // Deform: move, turn each end, break one bond in 13.
    // Moved 1e-4 m every way (which also tilts the bond by up to 1e-2 rad), or along the bond by 1e-5 m only
    // (the ends' turns are then the bond's only angles).
    if (sideways) p.position[j] += random_vector(key + 12, 1e-4);
    else p.position[j] += (1e-3 * uniform(key + 12)) * axis;
    const double angle = angle_of(k);
    for (const std::size_t a : {i, j}) {
      Vec3 turn = random_vector(key + 15 + 3 * a, 1.0);
      turn *= angle * std::fabs(uniform(key + 40 + a)) / norm(turn);
      p.orientation[a] = normalized(quat_from_rotation_vector(turn) * p.orientation[a]);
    }
    if (k % 13 == 5) r.bonds.alive[k] = 0;
  }
  if (per_bond) {
    for (std::size_t k = 0; k < n_bonds; ++k) {
      const double factor = 1.0 + 0.5 * uniform(1000 * k + 50);
      r.per_bond_law.push_back(Beam{2.0e7 * factor, 40.0 / factor, 30.0 * factor, k % 2 ? 0.0 : 10.0});
      StressSection s = type.stress_section;
      if (k % 7 == 3) s.torsion = 0.0;
      if (k % 11 == 4) s.inertia = 0.0;
      r.per_bond_section.push_back(s);
      BondStrength strength = type.strength;
      if (k % 5 == 2) strength = BondStrength{};  // unbreakable
      if (k % 9 == 1) strength.shear = std::numeric_limits<double>::infinity();
      r.per_bond_strength.push_back(strength);
      r.bonds.strength_factor.push_back(1.0 + 0.3 * uniform(1000 * k + 51));
    }
  }
  return r;
}

// Largest difference between the two kernels' results, per component kind, over the bonds, relative to
// that kind's largest magnitude. Returns the largest of those relative differences.
double expect_kernels_agree(const RandomBonds& r, double tolerance) {
  const std::vector<BondTypeRange> ranges = bond_type_ranges(r.bonds);
  BondWork<3> reference, lanes;
  BondPassOptions options;
  options.failure = true;
  options.kernel = BondKernel::reference;
  evaluate_bonds(r.particles, r.bonds, r.laws(), ranges, reference, options);
  options.kernel = BondKernel::lanes;
  evaluate_bonds(r.particles, r.bonds, r.laws(), ranges, lanes, options);
  double f_scale = 0.0, t_scale = 0.0, e_scale = 0.0, m_scale = 0.0;
  for (std::size_t k = 0; k < r.bonds.size(); ++k) {
    f_scale = std::max(f_scale, norm(reference.load[k].force_j));
    t_scale = std::max({t_scale, norm(reference.load[k].torque_i), norm(reference.load[k].torque_j)});
    e_scale = std::max(e_scale, reference.energy[k]);
    m_scale = std::max(m_scale, reference.failure[k]);
  }
  EXPECT_GT(f_scale, 0.0);
  EXPECT_GT(t_scale, 0.0);
  EXPECT_GT(m_scale, 0.0);
  double worst = 0.0;
  for (std::size_t k = 0; k < r.bonds.size(); ++k) {
    SCOPED_TRACE(k);
    worst = std::max({worst, norm(lanes.load[k].force_j - reference.load[k].force_j) / f_scale,
                      norm(lanes.load[k].torque_i - reference.load[k].torque_i) / t_scale,
                      norm(lanes.load[k].torque_j - reference.load[k].torque_j) / t_scale,
                      std::fabs(lanes.energy[k] - reference.energy[k]) / e_scale,
                      std::fabs(lanes.failure[k] - reference.failure[k]) / m_scale});
    EXPECT_LE(norm(lanes.load[k].force_j - reference.load[k].force_j), tolerance * f_scale);
    EXPECT_LE(norm(lanes.load[k].torque_i - reference.load[k].torque_i), tolerance * t_scale);
    EXPECT_LE(norm(lanes.load[k].torque_j - reference.load[k].torque_j), tolerance * t_scale);
    EXPECT_LE(std::fabs(lanes.energy[k] - reference.energy[k]), tolerance * e_scale);
    EXPECT_LE(std::fabs(lanes.failure[k] - reference.failure[k]), tolerance * m_scale);
    if (!r.bonds.alive[k]) {
      EXPECT_EQ(lanes.energy[k], 0.0);
      EXPECT_EQ(lanes.failure[k], 0.0);
    }
  }
  return worst;
}

// 1003 bonds: not a multiple of the lane count, so the last pass has idle lanes.
TEST(BondKernelTwins, Lanes3DMatchReferenceInTheElasticRange) {
  const double worst = expect_kernels_agree(make_bonds(
                                                1003, [](std::size_t) { return 0.02; }, false),
                                            1e-12);
  std::printf("float64 lanes against the reference law, elastic range: largest relative difference %.2e\n", worst);
}

// The comparisons above cannot tell a lanes result from the reference law's: a bond the lanes flag as outside
// the series is evaluated by the reference law instead. A gather that scrambled the lanes' inputs would make
// every bond look outside the series and pass them. So in the elastic range and at tiny angles, where every
// bond is inside, the lanes must flag none: each chunk's fallback mask (full and partial chunks,
// evaluate_beam_chunk and evaluate_beam_lanes) is zero.
void expect_lanes_evaluate_every_bond(const RandomBonds& r) {
  BondWork<3> work;
  work.resize(r.bonds.size(), true);
  BeamBondArrays arrays = detail::beam_arrays_of(r.particles, r.bonds, r.laws(), true);
  arrays.load = work.load.data();
  arrays.energy = work.energy.data();
  arrays.failure = work.failure.data();
  BeamLanes lanes;
  detail::set_lanes_of_type(lanes, r.laws(), 0, true);
  const std::size_t n = r.bonds.size();
  for (std::size_t first = 0; first < n; first += kLanes) {
    SCOPED_TRACE(first);
    EXPECT_EQ(evaluate_beam_chunk(arrays, first, std::min(n, first + kLanes), lanes), 0u);
    std::size_t bond_of[kLanes];
    for (int l = 0; l < kLanes; ++l) bond_of[l] = (first + 3 * static_cast<std::size_t>(l)) % n;
    EXPECT_EQ(evaluate_beam_lanes(arrays, bond_of, lanes), 0u);
  }
  // And the lanes' own results are the reference law's (1e-12, as above).
  BondWork<3> reference;
  BondPassOptions options;
  options.failure = true;
  options.kernel = BondKernel::reference;
  evaluate_bonds(r.particles, r.bonds, r.laws(), bond_type_ranges(r.bonds), reference, options);
  double f_scale = 0.0;
  for (std::size_t k = 0; k < n; ++k) f_scale = std::max(f_scale, norm(reference.load[k].force_j));
  for (std::size_t k = 0; k < n; ++k)
    EXPECT_LE(norm(work.load[k].force_j - reference.load[k].force_j), 1e-12 * f_scale) << k;
}

TEST(BondKernelTwins, LanesEvaluateElasticAndTinyAngleBondsThemselves) {
  const RandomBonds elastic = make_bonds(
      1003, [](std::size_t) { return 0.02; }, false);
  const RandomBonds tiny = make_bonds(
      1003, [](std::size_t k) { return k % 2 ? 1e-5 : 1e-6; }, false, false);
  expect_lanes_evaluate_every_bond(elastic);
  expect_lanes_evaluate_every_bond(tiny);
}

TEST(BondKernelTwins, Lanes3DMatchReferenceWithTinyAndLargeRotations) {
  // Every third bond turned by up to 2 rad (outside the series: the lanes fall back), every third by at most
  // 1e-5 rad (the s < 1e-4 branch).
  const double worst =
      expect_kernels_agree(make_bonds(
                               1003, [](std::size_t k) { return k % 3 == 0   ? 2.0
                                                                : k % 3 == 1 ? 1e-5
                                                                             : 0.03; }, false),
                           1e-12);
  std::printf(
      "float64 lanes against the reference law, tiny and large rotations: largest relative difference "
      "%.2e\n",
      worst);
}

TEST(BondKernelTwins, Lanes3DMatchReferenceWithPerBondParameters) {
  expect_kernels_agree(make_bonds(
                           517, [](std::size_t k) { return k % 4 == 0 ? 1.5 : 0.02; }, true),
                       1e-12);
}

// A bond's lanes result does not depend on the lane it runs in or on the other bonds of its pass (the
// determinism contract across ranks): the same bonds evaluated from two different starting offsets agree
// bit for bit.
TEST(BondKernelTwins, Lanes3DResultIndependentOfPosition) {
  const RandomBonds r = make_bonds(
      203, [](std::size_t) { return 0.02; }, false);
  BondWork<3> whole, shifted;
  BondPassOptions options;
  options.failure = true;
  evaluate_bonds(r.particles, r.bonds, r.laws(), {{0, 0, r.bonds.size()}}, whole, options);
  evaluate_bonds(r.particles, r.bonds, r.laws(), {{0, 0, 3}, {0, 3, r.bonds.size()}}, shifted, options);
  for (std::size_t k = 0; k < r.bonds.size(); ++k) {
    for (int a = 0; a < 3; ++a) {
      EXPECT_EQ(whole.load[k].force_j[a], shifted.load[k].force_j[a]);
      EXPECT_EQ(whole.load[k].torque_i[a], shifted.load[k].torque_i[a]);
      EXPECT_EQ(whole.load[k].torque_j[a], shifted.load[k].torque_j[a]);
    }
    EXPECT_EQ(whole.energy[k], shifted.energy[k]);
    EXPECT_EQ(whole.failure[k], shifted.failure[k]);
  }
}

}  // namespace

namespace {

// A grid of particles, each bonded to its neighbours up to the face diagonals (up to 18 bonds each), in three
// bond types: two beams (the second stiffer) and, unless beams_only, Lennard-Jones. The last `ghosts`
// particles stand for another rank's: bonds between two of them are not held. Ends turned and moved at
// random; every 13th bond broken; every 17th turned by 1.5 rad (outside the lanes' series).
RandomBonds make_bonded_grid(int n, std::size_t ghosts, bool per_bond, bool beams_only) {
  RandomBonds r;
  Particles<3>& p = r.particles;
  const std::size_t count = static_cast<std::size_t>(n) * n * n;
  p.resize(count);
  p.n_owned = count - ghosts;
  p.n_ghost = ghosts;
  const double spacing = 0.01;
  for (std::size_t a = 0; a < count; ++a) {
    const int x = static_cast<int>(a) % n, y = static_cast<int>(a) / n % n, z = static_cast<int>(a) / (n * n);
    p.position[a] = Vec3{{spacing * x, spacing * y, spacing * z}};
    p.orientation[a] = quat_from_rotation_vector(random_vector(7000 + 10 * a, 3.0));
    p.global_id[a] = static_cast<std::int64_t>(a);
  }
  BondType soft, stiff, lj;
  soft.beam = Beam{2.0e7, 40.0, 30.0, 10.0};
  soft.stress_section = StressSection{7.85e-5, 4.9e-10, 9.8e-10, 0.005};
  soft.strength = BondStrength{3.0e6, 6.0e6};
  stiff = soft;
  stiff.beam = Beam{5.0e7, 90.0, 70.0, 0.0};
  stiff.strength = BondStrength{5.0e6, 8.0e6};
  lj.kind = BondLawKind::lennard_jones;
  lj.lj = LennardJones{1e-3};
  r.types = beams_only ? std::vector<BondType>{soft, stiff} : std::vector<BondType>{soft, stiff, lj};
  for (std::uint16_t type = 0; type < r.types.size(); ++type)
    for (std::size_t a = 0; a < count; ++a)
      for (std::size_t q = a + 1; q < count; ++q) {
        const double d = norm(p.position[q] - p.position[a]);
        if (d > 1.5 * spacing || (a >= p.n_owned && q >= p.n_owned)) continue;
        if ((a + q) % r.types.size() != type) continue;
        // Half the bonds to a ghost have the ghost as end i, as on a rank whose neighbour holds end i.
        const bool ghost_first = q >= p.n_owned && (a + q / 3) % 2 == 0;
        const std::size_t end_i = ghost_first ? q : a, end_j = ghost_first ? a : q;
        r.bonds.add(static_cast<std::int32_t>(end_i), static_cast<std::int32_t>(end_j), type, d,
                    make_bond_frame(p.position[end_i], p.position[end_j], p.orientation[end_i], p.orientation[end_j]));
      }
  for (std::size_t a = 0; a < count; ++a) {
    p.position[a] += random_vector(9000 + 10 * a, 5e-5);
    const double angle = a % 17 == 3 ? 1.5 : 0.02;
    Vec3 turn = random_vector(9500 + 10 * a, 1.0);
    turn *= angle / norm(turn);
    p.orientation[a] = normalized(quat_from_rotation_vector(turn) * p.orientation[a]);
  }
  for (std::size_t k = 0; k < r.bonds.size(); ++k) {
    if (k % 13 == 5) r.bonds.alive[k] = 0;
    if (!per_bond) continue;
    const double factor = 1.0 + 0.5 * uniform(1000 * k + 50);
    const Beam& law = r.types[r.bonds.type[k]].beam;
    r.per_bond_law.push_back(Beam{law.k_n * factor, law.k_bend / factor, law.k_twist * factor, law.k_bend_cross});
    r.per_bond_section.push_back(r.types[r.bonds.type[k]].stress_section);
    r.per_bond_strength.push_back(k % 5 == 2 ? BondStrength{} : r.types[r.bonds.type[k]].strength);
    r.bonds.strength_factor.push_back(1.0 + 0.3 * uniform(1000 * k + 51));
  }
  return r;
}

// The streamed pass against evaluate_bonds + gather_bond_forces: the same bits for every owned particle's
// force and torque and every bond's energy and failure measure.
void expect_streamed_pass_matches(const RandomBonds& r, BondKernel kernel) {
  const std::vector<BondTypeRange> ranges = bond_type_ranges(r.bonds);
  BondAdjacency adjacency;
  adjacency.build(r.particles, r.bonds);
  BondPassOptions options;
  options.failure = true;
  options.kernel = kernel;
  Particles<3> stored = r.particles, streamed = r.particles;
  BondWork<3> stored_work, streamed_work;
  evaluate_bonds(stored, r.bonds, r.laws(), ranges, stored_work, options);
  gather_bond_forces(stored, adjacency, stored_work, stored.n_owned);
  for (std::size_t a = 0; a < streamed.n_owned; ++a) {
    streamed.force[a] = Vec3{{1.0, 1.0, 1.0}};  // overwritten
    streamed.torque[a] = AngularVector<3>{{1.0, 1.0, 1.0}};
  }
  evaluate_bond_forces_streamed(streamed, r.bonds, adjacency, r.laws(), ranges, streamed.n_owned, streamed_work,
                                options);
  EXPECT_TRUE(streamed_work.load.empty());
  double largest_force = 0.0;
  std::size_t differing = 0;
  for (std::size_t a = 0; a < streamed.n_owned; ++a) {
    largest_force = std::max(largest_force, norm(stored.force[a]));
    for (int c = 0; c < 3; ++c)
      differing += (streamed.force[a][c] != stored.force[a][c]) + (streamed.torque[a][c] != stored.torque[a][c]);
  }
  EXPECT_GT(largest_force, 0.0);
  for (std::size_t k = 0; k < r.bonds.size(); ++k)
    differing +=
        (streamed_work.energy[k] != stored_work.energy[k]) + (streamed_work.failure[k] != stored_work.failure[k]);
  EXPECT_EQ(differing, 0u);

  // Without per-bond energies: the same forces, no energy kept, and bond_energy_sum gives the stored energies'
  // deterministic sum over the bonds with end i owned, bit for bit.
  Particles<3> lean = r.particles;
  BondWork<3> lean_work;
  BondPassOptions no_energy = options;
  no_energy.energy = false;
  evaluate_bond_forces_streamed(lean, r.bonds, adjacency, r.laws(), ranges, lean.n_owned, lean_work, no_energy);
  EXPECT_TRUE(lean_work.energy.empty());
  std::size_t lean_differing = 0;
  for (std::size_t a = 0; a < lean.n_owned; ++a)
    for (int c = 0; c < 3; ++c)
      lean_differing += (lean.force[a][c] != stored.force[a][c]) + (lean.torque[a][c] != stored.torque[a][c]);
  for (std::size_t k = 0; k < r.bonds.size(); ++k) lean_differing += lean_work.failure[k] != stored_work.failure[k];
  EXPECT_EQ(lean_differing, 0u);
  std::size_t ghost_first = 0;
  for (std::size_t k = 0; k < r.bonds.size(); ++k)
    ghost_first += static_cast<std::size_t>(r.bonds.i[k]) >= stored.n_owned;
  if (stored.n_ghost > 0) {
    EXPECT_GT(ghost_first, 0u);
  }
  const double stored_sum =
      deterministic_sum<1>(stored_work.energy.size(), [&](std::size_t k, std::array<double, 1>& acc) {
        if (static_cast<std::size_t>(r.bonds.i[k]) < stored.n_owned) acc[0] += stored_work.energy[k];
      })[0];
  const double evaluated_sum = bond_energy_sum(r.particles, r.bonds, r.laws(), r.particles.n_owned, no_energy);
  EXPECT_GT(stored_sum, 0.0);
  EXPECT_EQ(std::memcmp(&stored_sum, &evaluated_sum, sizeof(double)), 0) << stored_sum << " against " << evaluated_sum;
}

// The streamed pass (each bond once, partner shares parked in a ring) on one, two and three threads: the
// thread ranges' boundaries cut bonds, which the later range evaluates again without writing them.
TEST(BondStreamedPass, MatchesComputeOnceThenGatherBitForBit) {
  for (const int threads : {1, 2, 3}) {
    omp_set_num_threads(threads);
    for (const bool per_bond : {false, true})
      for (const bool beams_only : {true, false}) {
        SCOPED_TRACE(std::to_string(threads) + " threads, " + (per_bond ? "per-bond parameters" : "type parameters") +
                     (beams_only ? ", beams" : ", beams and Lennard-Jones"));
        const RandomBonds r = make_bonded_grid(9, 40, per_bond, beams_only);
        expect_streamed_pass_matches(r, BondKernel::lanes);
        expect_streamed_pass_matches(r, BondKernel::reference);
      }
  }
  omp_set_num_threads(2);
}

// One bond type, one law: the lanes' law set once per thread (ListedLanesPlan::single_law).
TEST(BondStreamedPass, MatchesWithOneBondType) {
  RandomBonds r = make_bonded_grid(7, 0, false, true);
  r.types.resize(1);
  for (std::uint16_t& t : r.bonds.type) t = 0;
  expect_streamed_pass_matches(r, BondKernel::lanes);
}

}  // namespace

// The 2D beam lanes (kernels/beam_lanes_2d.hpp) against the reference Beam::evaluate: both instantiate
// beam_law_2d, and the lanes' file is compiled without FMA contraction, as this file is in the baseline build,
// so every result is the same bits. (A build for the host CPU, NUMFRAC_NATIVE, may contract the reference's
// products into FMAs: the comparison then allows round-off.)
namespace {

using namespace numfrac;

#if defined(__FMA__)
constexpr double kLanes2DTolerance = 1e-12;  // relative to each quantity's largest magnitude
#else
constexpr double kLanes2DTolerance = 0.0;  // the same bits
#endif

struct RandomBonds2D {
  Particles<2> particles;
  Bonds<2> bonds;
  std::vector<BondType> types;
  std::vector<Beam> per_bond_law;
  std::vector<StressSection> per_bond_section;
  std::vector<BondStrength> per_bond_strength;
  BondLawTable laws() const { return {types, per_bond_law, per_bond_section, per_bond_strength}; }
};

// n_bonds bonds of 0.01 m in every direction between ends turned by up to 60 rad (many turns) before the frames
// are made; then end j moved by 1e-4 m and both ends turned by up to angle_of(k) rad; one bond in 13 broken.
template <class AngleOf>
RandomBonds2D make_bonds_2d(std::size_t n_bonds, AngleOf angle_of, bool per_bond) {
  RandomBonds2D r;
  Particles<2>& p = r.particles;
  p.resize(2 * n_bonds);
  p.n_owned = 2 * n_bonds;
  BondType type;
  type.beam = Beam{2.0e7, 40.0, 0.0, 10.0};
  type.stress_section = StressSection{1e-4, 8.3e-10, 0.0, 0.005};
  type.strength = BondStrength{3.0e6, 6.0e6};
  r.types = {type};
  for (std::size_t k = 0; k < n_bonds; ++k) {
    const std::size_t i = 2 * k, j = 2 * k + 1;
    const std::uint64_t key = 1000 * k + 7;
    const double direction = M_PI * uniform(key);
    p.position[i] = Vec2{{uniform(key + 1), uniform(key + 2)}};
    p.position[j] = p.position[i] + Vec2{{0.01 * std::cos(direction), 0.01 * std::sin(direction)}};
    p.orientation[i] = 60.0 * uniform(key + 3);
    p.orientation[j] = 60.0 * uniform(key + 4);
    p.global_id[i] = static_cast<std::int64_t>(i);
    p.global_id[j] = static_cast<std::int64_t>(j);
    r.bonds.add(static_cast<std::int32_t>(i), static_cast<std::int32_t>(j), 0, 0.01,
                make_bond_frame(p.position[i], p.position[j], p.orientation[i], p.orientation[j]));
    p.position[j] += Vec2{{1e-4 * uniform(key + 5), 1e-4 * uniform(key + 6)}};
    p.orientation[i] += angle_of(k) * uniform(key + 8);
    p.orientation[j] += angle_of(k) * uniform(key + 9);
    if (k % 13 == 5) r.bonds.alive[k] = 0;
  }
  if (per_bond)
    for (std::size_t k = 0; k < n_bonds; ++k) {
      const double factor = 1.0 + 0.5 * uniform(1000 * k + 50);
      r.per_bond_law.push_back(Beam{2.0e7 * factor, 40.0 / factor, 0.0, k % 2 ? 0.0 : 10.0});
      StressSection s = type.stress_section;
      if (k % 11 == 4) s.inertia = 0.0;
      r.per_bond_section.push_back(s);
      BondStrength strength = type.strength;
      if (k % 5 == 2) strength = BondStrength{};  // unbreakable
      if (k % 9 == 1) strength.shear = std::numeric_limits<double>::infinity();
      r.per_bond_strength.push_back(strength);
      r.bonds.strength_factor.push_back(1.0 + 0.3 * uniform(1000 * k + 51));
    }
  return r;
}

struct Work2D {
  std::vector<BondLoad<2>> load;
  std::vector<double> energy, failure;
};

Work2D evaluated_2d(const RandomBonds2D& r, BondKernel kernel, const std::vector<BondTypeRange>& ranges) {
  BondWork<2> work;
  BondPassOptions options;
  options.failure = true;
  options.kernel = kernel;
  evaluate_bonds(r.particles, r.bonds, r.laws(), ranges, work, options);
  return {work.load, work.energy, work.failure};
}

// Every component of a and b within kLanes2DTolerance of its kind's largest magnitude (0: equal); returns the
// number of bonds whose forces are non-zero.
std::size_t expect_same_2d(const Work2D& a, const Work2D& b) {
  double f = 0.0, t = 0.0, e = 0.0, m = 0.0;
  std::size_t loaded = 0;
  for (std::size_t k = 0; k < a.load.size(); ++k) {
    f = std::max(f, norm(a.load[k].force_j));
    t = std::max({t, std::fabs(a.load[k].torque_i), std::fabs(a.load[k].torque_j)});
    e = std::max(e, a.energy[k]);
    m = std::max(m, a.failure[k]);
    loaded += norm(a.load[k].force_j) > 0.0;
  }
  EXPECT_GT(t, 0.0);
  EXPECT_GT(m, 0.0);
  EXPECT_EQ(a.load.size(), b.load.size());
  for (std::size_t k = 0; k < a.load.size() && k < b.load.size(); ++k) {
    SCOPED_TRACE(k);
    for (int c = 0; c < 2; ++c)
      EXPECT_LE(std::fabs(a.load[k].force_j[c] - b.load[k].force_j[c]), kLanes2DTolerance * f);
    EXPECT_LE(std::fabs(a.load[k].torque_i - b.load[k].torque_i), kLanes2DTolerance * t);
    EXPECT_LE(std::fabs(a.load[k].torque_j - b.load[k].torque_j), kLanes2DTolerance * t);
    EXPECT_LE(std::fabs(a.energy[k] - b.energy[k]), kLanes2DTolerance * e);
    EXPECT_LE(std::fabs(a.failure[k] - b.failure[k]), kLanes2DTolerance * m);
  }
  return loaded;
}

// 1003 bonds (the last pass has idle lanes); end turns in the elastic range, of 1 rad, and of up to 4 rad (arm
// angles beyond pi, where the reduction wraps).
TEST(BondKernelTwins, Lanes2DGiveTheReferenceBits) {
  for (const bool per_bond : {false, true}) {
    SCOPED_TRACE(per_bond);
    const RandomBonds2D r = make_bonds_2d(
        1003, [](std::size_t k) { return k % 3 == 0   ? 0.02
                                         : k % 3 == 1 ? 1.0
                                                      : 4.0; }, per_bond);
    const std::vector<BondTypeRange> ranges = bond_type_ranges(r.bonds);
    const std::size_t loaded =
        expect_same_2d(evaluated_2d(r, BondKernel::reference, ranges), evaluated_2d(r, BondKernel::lanes, ranges));
    EXPECT_GT(loaded, 900u);
  }
}

// The lanes evaluate the bonds themselves: evaluate_beam_chunk_2d called directly, chunk by chunk (full and
// partial chunks, ranges starting at any offset), gives the reference's results; a broken bond gives zeros.
TEST(BondKernelTwins, Lanes2DEvaluateEveryBondThemselves) {
  const RandomBonds2D r = make_bonds_2d(
      203, [](std::size_t) { return 0.02; }, false);
  const std::size_t n = r.bonds.size();
  const Work2D reference = evaluated_2d(r, BondKernel::reference, bond_type_ranges(r.bonds));
  for (const std::size_t start : {std::size_t(0), std::size_t(3)}) {
    SCOPED_TRACE(start);
    BondWork<2> work;
    work.resize(n, true);
    const BondType& t = r.types[0];
    BeamLanes2D lanes;
    for (int l = 0; l < kLanes2D; ++l) {
      lanes.k_n[l] = t.beam.k_n;
      lanes.k_bend[l] = t.beam.k_bend;
      lanes.k_bend_cross[l] = t.beam.k_bend_cross;
      detail::set_failure_lane_2d(lanes, l, t.stress_section, t.strength);
    }
    const BeamBondArrays2D arrays{r.particles.position.data(),
                                  r.particles.orientation.data(),
                                  r.bonds.i.data(),
                                  r.bonds.j.data(),
                                  r.bonds.frames.data(),
                                  r.bonds.frame_index.data(),
                                  r.bonds.rest_length.data(),
                                  r.bonds.alive.data(),
                                  nullptr,
                                  nullptr,
                                  work.load.data(),
                                  work.energy.data(),
                                  work.failure.data()};
    evaluate_beam_chunk_2d(arrays, 0, start, lanes);
    for (std::size_t first = start; first < n; first += kLanes2D)
      evaluate_beam_chunk_2d(arrays, first, std::min(n, first + kLanes2D), lanes);
    EXPECT_EQ(expect_same_2d(reference, {work.load, work.energy, work.failure}), n - (n + 7) / 13);
    EXPECT_EQ(work.energy[5], 0.0);
    EXPECT_EQ(work.load[5].torque_i, 0.0);
  }
}

// The 2D law's chord angle and angle reduction against libm's atan2 and remainder, and the law against its
// earlier form that called them (atan2 of the chord, remainder of each arm angle): equal to round-off over
// the whole circle and over many turns.
TEST(BeamLaw2D, ChordAngleAndReductionAgreeWithLibm) {
  double worst_angle = 0.0;
  for (std::uint64_t k = 0; k < 20000; ++k) {
    const double direction = M_PI * uniform(3 * k);
    const double length = std::exp(5.0 * uniform(3 * k + 1));
    double y = length * std::sin(direction), x = length * std::cos(direction);
    if (k % 101 == 0) y = 0.0;  // on the axes
    if (k % 103 == 0) x = 0.0;
    if (k % 107 == 0) x = -x, y = -0.0;
    if (x == 0.0 && y == 0.0) continue;
    const double expected = std::atan2(y, x);
    const double ulp = std::nextafter(std::fabs(expected), 10.0) - std::fabs(expected);
    EXPECT_LE(std::fabs(chord_angle(y, x) - expected), 2.0 * ulp) << y << " " << x;
    EXPECT_EQ(std::signbit(chord_angle(y, x)), std::signbit(expected)) << y << " " << x;
    worst_angle = std::max(worst_angle, std::fabs(chord_angle(y, x) - expected) / ulp);
    const double turns = 1000.0 * uniform(3 * k + 2);
    const double angle = 3.1 * uniform(3 * k + 3) + 2.0 * M_PI * std::nearbyint(turns);
    // remainder reduces by the double nearest 2 pi, 2.4e-16 off: n of those apart.
    EXPECT_LE(std::fabs(angle_reduced(angle) - std::remainder(angle, 2.0 * M_PI)), 4e-16 * (8.0 + std::fabs(turns)))
        << angle;
  }
  std::printf("chord_angle against atan2: largest difference %.2f ulp\n", worst_angle);
  const RandomBonds2D r = make_bonds_2d(
      1003, [](std::size_t k) { return k % 2 ? 0.02 : 2.0; }, false);
  const Beam& law = r.types[0].beam;
  double worst = 0.0, scale = 0.0;
  for (std::size_t k = 0; k < r.bonds.size(); ++k) {
    const Particles<2>& p = r.particles;
    const std::size_t i = r.bonds.i[k], j = r.bonds.j[k];
    const BondFrame<2>& frame = r.bonds.frame_of(k);
    const Vec2 d = p.position[j] - p.position[i];
    const double alpha = std::atan2(d[1], d[0]);
    const double psi_i = std::remainder(p.orientation[i] + frame.arm_angle_i - alpha, 2.0 * M_PI);
    const double psi_j = std::remainder(p.orientation[j] + frame.arm_angle_j - alpha, 2.0 * M_PI);
    const double moment_i = law.k_bend * psi_i + law.k_bend_cross * psi_j;
    const BondResult<2> now =
        law.evaluate(p.position[i], p.position[j], p.orientation[i], p.orientation[j], frame, 0.01);
    scale = std::max(scale, std::fabs(moment_i));
    worst = std::max(worst, std::fabs(now.torque_i + moment_i));
  }
  EXPECT_LE(worst, 1e-12 * scale);
}

}  // namespace

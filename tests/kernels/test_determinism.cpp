// Determinism (docs/architecture.md, Contracts): 1 and 2 threads give bit-identical states; the optimised bond
// gather matches a plain reference loop.
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "integrate/leapfrog.hpp"
#include "kernels/reduce.hpp"
#include "model/hash_random.hpp"
#include "partition/reproducible_sum.hpp"
#include "support/scenes.hpp"

using namespace numfrac;
using namespace numfrac::testing;

namespace {

template <int D>
Particles<D> run_with_threads(const std::string& toml, int threads, int steps) {
  omp_set_num_threads(threads);
  TestRun<D> run(toml);
  run.sim.set_dt(0.5 * run.sim.step_bound(true).lanczos);
  shake(run.sim.particles(), 1e-2, 1.0);
  for (int n = 0; n < steps; ++n) run.sim.step(n % 10 == 0);
  omp_set_num_threads(2);
  return run.sim.particles();
}

template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

TEST(Determinism, ThreadsOneAndTwoBitIdentical3D) {
  // Large enough for several reduction blocks and a real split between threads.
  const std::string toml = block_3d(true, 10.0);
  const std::vector<std::string> big = {"geometry.shape.max=[0.3, 0.1, 0.1]", "gravity=[0.0, -9.81, 0.0]"};
  omp_set_num_threads(1);
  TestRun<3> one(toml, big);
  omp_set_num_threads(2);
  TestRun<3> two(toml, big);
  ASSERT_GT(one.sim.particles().n_owned, 4000u);
  for (TestRun<3>* r : {&one, &two}) {
    omp_set_num_threads(r == &one ? 1 : 2);
    r->sim.set_dt(0.5 * r->sim.step_bound(true).lanczos);
    shake(r->sim.particles(), 1e-2, 1.0);
    for (int n = 0; n < 200; ++n) r->sim.step(n % 10 == 0);
  }
  omp_set_num_threads(2);
  const auto& a = one.sim.particles();
  const auto& b = two.sim.particles();
  EXPECT_TRUE(same_bits(a.position, b.position));
  EXPECT_TRUE(same_bits(a.velocity, b.velocity));
  EXPECT_TRUE(same_bits(a.orientation, b.orientation));
  EXPECT_TRUE(same_bits(a.angular_velocity, b.angular_velocity));
  EXPECT_EQ(one.sim.ledger().elastic, two.sim.ledger().elastic);
  EXPECT_EQ(one.sim.ledger().damping_dissipated, two.sim.ledger().damping_dissipated);
}

TEST(Determinism, ThreadsOneAndTwoBitIdentical2D) {
  const auto a = run_with_threads<2>(plate_2d(true, 5.0), 1, 300);
  const auto b = run_with_threads<2>(plate_2d(true, 5.0), 2, 300);
  EXPECT_TRUE(same_bits(a.position, b.position));
  EXPECT_TRUE(same_bits(a.velocity, b.velocity));
  EXPECT_TRUE(same_bits(a.orientation, b.orientation));
}

// Reference twin of evaluate_bonds + gather_bond_forces: one plain loop over bonds accumulating into both ends.
TEST(BondKernel, MatchesPlainReferenceLoop) {
  TestRun<3> run(block_3d(false));
  Particles<3>& p = run.sim.particles();
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    for (int c = 0; c < 3; ++c) p.position[a][c] += 1e-4 * hashed_uniform(31 * a + c);
    p.orientation[a] = quat_from_rotation_vector(
        0.02 * Vec3{{hashed_uniform(31 * a + 5), hashed_uniform(31 * a + 6), hashed_uniform(31 * a + 7)}});
  }
  const double energy = run.sim.compute_bond_forces(true);
  std::vector<Vec3> f(p.n_owned), t(p.n_owned);
  double reference_energy = 0.0;
  const Bonds<3>& b = run.sim.bonds();
  for (std::size_t k = 0; k < b.size(); ++k) {
    const auto r = run.sim.body().bond_types[b.type[k]].beam.evaluate(p.position[b.i[k]], p.position[b.j[k]],
                                                                      p.orientation[b.i[k]], p.orientation[b.j[k]],
                                                                      b.frame_of(k), b.rest_length[k]);
    f[b.i[k]] -= r.force_j;
    f[b.j[k]] += r.force_j;
    t[b.i[k]] += r.torque_i;
    t[b.j[k]] += r.torque_j;
    reference_energy += r.energy;
  }
  double f_scale = 0.0, t_scale = 0.0;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    f_scale = std::max(f_scale, norm(f[a]));
    t_scale = std::max(t_scale, norm(t[a]));
  }
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    EXPECT_LT(norm(p.force[a] - f[a]), 1e-12 * f_scale);
    EXPECT_LT(norm(p.torque[a] - t[a]), 1e-12 * t_scale);
  }
  EXPECT_NEAR(energy, reference_energy, 1e-12 * reference_energy);
}

}  // namespace

namespace {

// The sum as first written (ldexp for every scaling), kept as the plain twin of the optimised one.
double reproducible_sum_reference(const std::vector<double>& terms) {
  double largest = 0.0;
  for (const double t : terms) largest = std::max(largest, std::fabs(t));
  if (!(largest > 0.0)) return largest == 0.0 ? 0.0 : largest;
  int exponent = 0;
  std::frexp(largest, &exponent);
  const int shift = 96 - exponent;
  __int128 total = 0;
  for (const double t : terms) {
    const double scaled = std::ldexp(t, shift);
    const double high = std::trunc(std::ldexp(scaled, -48));
    const double rest = scaled - std::ldexp(high, 48);
    total += static_cast<__int128>(static_cast<std::int64_t>(high)) * (static_cast<__int128>(1) << 48) +
             static_cast<__int128>(std::llround(rest));
  }
  const bool negative = total < 0;
  const unsigned __int128 magnitude =
      negative ? static_cast<unsigned __int128>(-total) : static_cast<unsigned __int128>(total);
  const double value = std::ldexp(static_cast<double>(static_cast<std::uint64_t>(magnitude >> 64)), 64) +
                       static_cast<double>(static_cast<std::uint64_t>(magnitude));
  return std::ldexp(negative ? -value : value, -shift);
}

}  // namespace

// The fast scaling (a multiply by 2^shift) gives the reference's bits over magnitudes from subnormal to near
// overflow, in any term order; the sum is the exact one to within the grid (2^-96 of the largest term) and
// its own rounding, and a term and its negative cancel exactly.
TEST(ReproducibleSum, MatchesLdexpReferenceBitForBitInAnyOrder) {
  std::uint64_t seed = 12345;
  auto uniform = [&seed] {
    seed = seed * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(seed >> 11) * 0x1p-53;
  };
  for (const int magnitude : {-1070, -1030, -600, -40, 0, 30, 500, 1000, 1020}) {
    for (int trial = 0; trial < 4; ++trial) {
      std::vector<double> terms(1000 + 37 * trial);
      for (double& t : terms) t = std::ldexp(2.0 * uniform() - 1.0, magnitude - static_cast<int>(60.0 * uniform()));
      const double fast = reproducible_sum_local(terms);
      const double reference = reproducible_sum_reference(terms);
      EXPECT_EQ(std::memcmp(&fast, &reference, sizeof(double)), 0)
          << "magnitude 2^" << magnitude << ": " << fast << " against " << reference;
      std::vector<double> reversed(terms.rbegin(), terms.rend());
      const double backwards = reproducible_sum_local(reversed);
      EXPECT_EQ(std::memcmp(&fast, &backwards, sizeof(double)), 0) << "magnitude 2^" << magnitude;
      // Against a plain sum in long double (64-bit significand, no overflow): measured within 3e-17 of the sum
      // of magnitudes over these cases.
      long double plain = 0.0L, magnitudes = 0.0L;
      for (const double t : terms) {
        plain += t;
        magnitudes += std::fabs(t);
      }
      EXPECT_LE(std::fabs(fast - plain), 1e-15L * magnitudes) << "magnitude 2^" << magnitude << ": " << fast;
      // With their negatives added the terms cancel exactly, to the last unit of the grid: a rounding that is not
      // symmetric about zero leaves one unit per term that falls on a tie.
      std::vector<double> cancelling = terms;
      for (const double t : terms) cancelling.push_back(-t);
      EXPECT_EQ(reproducible_sum_local(cancelling), 0.0) << "magnitude 2^" << magnitude;
    }
  }
  // Long enough for the threaded path: 1 and 3 threads, the reference's bits.
  std::vector<double> many(200003);
  for (double& t : many) t = std::ldexp(2.0 * uniform() - 1.0, -static_cast<int>(80.0 * uniform()));
  const double reference = reproducible_sum_reference(many);
  const int saved_threads = omp_get_max_threads();
  for (const int threads : {1, 3}) {
    omp_set_num_threads(threads);
    const double threaded = reproducible_sum_local(many);
    EXPECT_EQ(std::memcmp(&threaded, &reference, sizeof(double)), 0) << threads << " threads: " << threaded;
  }
  omp_set_num_threads(saved_threads);
  // Exact where a plain sum is not: 1 + 2^-60 - 1 keeps the 2^-60.
  EXPECT_EQ(reproducible_sum_local({1.0, 0x1p-60, -1.0}), 0x1p-60);
  EXPECT_EQ(reproducible_sum_local({}), 0.0);
}

// A non-finite term makes the sum NaN, wherever it stands: an infinity is not placed on a grid (whose shift
// would be garbage), and a NaN is not dropped by the maximum. A batch keeps its finite quantities exact.
TEST(ReproducibleSum, NonFiniteTermGivesNaN) {
  const double inf = std::numeric_limits<double>::infinity();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const std::vector<double>& terms :
       {std::vector<double>{1.0, inf, 2.0}, std::vector<double>{-inf, 1.0}, std::vector<double>{nan, 3.0},
        std::vector<double>{3.0, nan}, std::vector<double>{0.0, nan}})
    EXPECT_TRUE(std::isnan(reproducible_sum_local(terms))) << terms[0] << ", " << terms[1];
  std::vector<double> many(70001, 0.5);
  many[40000] = nan;
  EXPECT_TRUE(std::isnan(reproducible_sum_local(many)));
  std::vector<double> sums;
  reproducible_sums({{1.0, 2.0}, {inf}, {nan, 1.0}, {}, {0x1p-60, 1.0, -1.0}}, nullptr, sums);
  ASSERT_EQ(sums.size(), 5U);
  EXPECT_EQ(sums[0], 3.0);
  EXPECT_TRUE(std::isnan(sums[1]));
  EXPECT_TRUE(std::isnan(sums[2]));
  EXPECT_EQ(sums[3], 0.0);
  EXPECT_EQ(sums[4], 0x1p-60);
}

// The batch form gives each quantity the bits of its own sum: quantities of different sizes and magnitudes,
// an empty one, one of zeros, one long enough for the threaded path.
TEST(ReproducibleSum, BatchGivesEachQuantityItsOwnSumsBits) {
  std::uint64_t seed = 777;
  auto uniform = [&seed] {
    seed = seed * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(seed >> 11) * 0x1p-53;
  };
  std::vector<std::vector<double>> terms;
  for (const int magnitude : {-1060, -30, 0, 40, 1015}) {
    std::vector<double> q(1 + static_cast<std::size_t>(50.0 * uniform()));
    for (double& t : q) t = std::ldexp(2.0 * uniform() - 1.0, magnitude - static_cast<int>(40.0 * uniform()));
    terms.push_back(q);
  }
  terms.push_back({});
  terms.push_back({0.0, -0.0, 0.0});
  std::vector<double> many(70001);
  for (double& t : many) t = 2.0 * uniform() - 1.0;
  terms.push_back(many);
  std::vector<double> sums;
  reproducible_sums(terms, nullptr, sums);
  ASSERT_EQ(sums.size(), terms.size());
  for (std::size_t k = 0; k < terms.size(); ++k) {
    const double one = reproducible_sum_local(terms[k]);
    EXPECT_EQ(std::memcmp(&sums[k], &one, sizeof(double)), 0)
        << "quantity " << k << ": " << sums[k] << " against " << one;
  }
  EXPECT_EQ(sums[5], 0.0);
  reproducible_sums({}, nullptr, sums);
  EXPECT_TRUE(sums.empty());
}

// The leapfrog's vector lanes (integrate/leapfrog_lanes.hpp) against its scalar loop: the same bits for every
// particle's state and every ledger sum, with and without the measure, with free, prescribed and controlled
// particles mixed (runs of eight free ones take the lanes, the rest the loop), contact and field forces,
// two materials, a tail shorter than the lanes, and some particles turned by more than the series' 0.05 rad.
namespace {

template <int D>
Particles<D> random_particles(std::size_t n) {
  Particles<D> p;
  p.resize(n);
  p.n_owned = n;
  for (std::size_t a = 0; a < n; ++a) {
    auto u = [a](std::uint64_t k) { return hashed_uniform(100 * a + k); };
    for (int c = 0; c < D; ++c) {
      p.position[a][c] = u(c);
      p.velocity[a][c] = u(3 + c);
      p.force[a][c] = 10.0 * u(6 + c);
    }
    if constexpr (D == 3) {
      p.orientation[a] = quat_from_rotation_vector(Vec3{{u(9), u(10), u(11)}});
      const double spin = a % 29 == 4 ? 2e3 : 20.0;  // 2e3 rad/s x 1e-4 s: beyond the series
      p.angular_velocity[a] = Vec3{{spin * u(12), spin * u(13), spin * u(14)}};
      p.torque[a] = Vec3{{u(15), u(16), u(17)}};
    } else {
      p.orientation[a] = 3.0 * u(9);
      p.angular_velocity[a] = 20.0 * u(12);
      p.torque[a] = u(15);
    }
    p.mass[a] = 1.0 + 0.5 * u(20);
    p.inertia[a] = 1e-3 * (1.0 + 0.5 * u(21));
    p.radius[a] = 0.01 * (1.0 + 0.2 * u(22));
    p.material[a] = a % 3 == 0 ? 1 : 0;
    p.group_set[a] = 0;
  }
  return p;
}

template <int D>
void expect_leapfrog_lanes_match(bool measure) {
  const std::size_t n = 2 * kReductionBlock + 203;
  Particles<D> lanes = random_particles<D>(n);
  std::vector<Vec<D>> contact_force(n), field_force(n);
  std::vector<AngularVector<D>> contact_torque(n);
  std::vector<std::uint32_t> rule(n, kFreeParticle);
  for (std::size_t a = 0; a < n; ++a) {
    for (int c = 0; c < D; ++c) {
      contact_force[a][c] = hashed_uniform(7 * a + 1);
      field_force[a][c] = 0.1 * hashed_uniform(7 * a + 2);
    }
    if constexpr (D == 3) contact_torque[a] = Vec3{{0.01, -0.02, 0.03}};
    else contact_torque[a] = 0.01;
    if (a % 37 == 11) rule[a] = 0;  // prescribed
    if (a % 53 == 7) rule[a] = 1;   // controlled: the loop's controlled branch
  }
  const std::vector<double> damping{2.0, 0.5};
  std::vector<Vec<D>> prescribed(1);
  prescribed[0][0] = 0.3;
  std::vector<ControlledMotion<D>> controlled(1);
  controlled[0].translation[0] = ComponentRule::velocity;
  controlled[0].translation_value[0] = -0.2;
  const AppliedLoads<D> applied;
  LeapfrogInputs<D> in;
  in.dt = 1e-4;
  in.damping_of_material = &damping;
  in.motion_rule = &rule;
  in.prescribed_velocity = &prescribed;
  in.controlled = &controlled;
  in.first_controlled = 1;
  in.gravity[D - 1] = -9.81;
  in.applied = &applied;
  in.field_force = &field_force;
  in.contact_force = &contact_force;
  in.contact_torque = &contact_torque;
  in.measure = measure;
  Particles<D> scalar = lanes;
  LeapfrogInputs<D> scalar_in = in;
  scalar_in.lanes = false;
  for (int step = 0; step < 3; ++step) {
    const LeapfrogSums a = leapfrog_step(lanes, in);
    const LeapfrogSums b = leapfrog_step(scalar, scalar_in);
    EXPECT_EQ(std::memcmp(&a, &b, sizeof a), 0) << "step " << step;
    EXPECT_GT(std::fabs(a.damping_power), 0.0);
    if (measure) {
      EXPECT_GT(a.kinetic_translation, 0.0);
    }
  }
  EXPECT_TRUE(same_bits(lanes.position, scalar.position));
  EXPECT_TRUE(same_bits(lanes.velocity, scalar.velocity));
  EXPECT_TRUE(same_bits(lanes.orientation, scalar.orientation));
  EXPECT_TRUE(same_bits(lanes.angular_velocity, scalar.angular_velocity));
  // The lanes moved the particles (a twin that did nothing would also agree with a loop that did nothing).
  const Particles<D> start = random_particles<D>(n);
  EXPECT_NE(lanes.position[0][0], start.position[0][0]);
  EXPECT_NE(std::memcmp(&lanes.orientation[8], &start.orientation[8], sizeof start.orientation[8]), 0);
}

TEST(LeapfrogLanes, SameBitsAsTheScalarLoop3D) {
  expect_leapfrog_lanes_match<3>(false);
  expect_leapfrog_lanes_match<3>(true);
}

TEST(LeapfrogLanes, SameBitsAsTheScalarLoop2D) {
  expect_leapfrog_lanes_match<2>(false);
  expect_leapfrog_lanes_match<2>(true);
}

// The implicit drag along a surface (basal friction): a free particle's step solves
//   (1 + g dt/2) v_new + x P v_new = (1 - g dt/2) v_old + dt F / m,   x = dt c / m,  P = I - n n^T,
// which the test solves by Gaussian elimination (partial pivoting) and compares with the step's closed form; the
// drag force -c P v_new is written back and booked in the external power; particles with drag leave the lanes
// (the lanes and the loop keep the same bits).
template <int D>
Vec<D> solve_implicit_drag_step(const Vec<D>& v_old, const Vec<D>& force, const Vec<D>& n, double m, double g, double c,
                                double dt) {
  const double h = 0.5 * g * dt, x = dt * c / m;
  std::array<std::array<double, D + 1>, D> a{};
  for (int i = 0; i < D; ++i) {
    for (int j = 0; j < D; ++j) a[i][j] = (i == j ? 1.0 + h + x : 0.0) - x * n[i] * n[j];
    a[i][D] = (1.0 - h) * v_old[i] + dt * force[i] / m;
  }
  for (int col = 0; col < D; ++col) {
    int pivot = col;
    for (int r = col + 1; r < D; ++r)
      if (std::fabs(a[r][col]) > std::fabs(a[pivot][col])) pivot = r;
    std::swap(a[col], a[pivot]);
    for (int r = col + 1; r < D; ++r) {
      const double f = a[r][col] / a[col][col];
      for (int k = col; k <= D; ++k) a[r][k] -= f * a[col][k];
    }
  }
  Vec<D> v{};
  for (int i = D - 1; i >= 0; --i) {
    double s = a[i][D];
    for (int k = i + 1; k < D; ++k) s -= a[i][k] * v[k];
    v[i] = s / a[i][i];
  }
  return v;
}

template <int D>
void expect_implicit_drag_step() {
  const std::size_t n = 3 * kLeapfrogLanes + 5;
  Particles<D> p = random_particles<D>(n);
  std::vector<double> coefficient(n, 0.0);
  std::vector<Vec<D>> normal(n), drag(n);
  std::vector<std::uint32_t> rule(n, kFreeParticle);
  Vec<D> tilted{};
  tilted[0] = 0.3;
  tilted[D - 1] = 1.0;
  tilted = (1.0 / norm(tilted)) * tilted;
  // Coefficients from x = 1e-3 to x = 1e9 (a real bed's beta on a small particle), in one run of lanes too.
  for (std::size_t a = 0; a < n; ++a) {
    normal[a] = tilted;
    if (a % 3 != 1) coefficient[a] = std::pow(10.0, static_cast<double>(a % 13)) * p.mass[a] / 1e-4 * 1e-3;
  }
  const std::vector<double> damping{2.0, 0.5};
  const std::vector<Vec<D>> prescribed(1);
  const AppliedLoads<D> applied;
  LeapfrogInputs<D> in;
  in.dt = 1e-4;
  in.damping_of_material = &damping;
  in.motion_rule = &rule;
  in.prescribed_velocity = &prescribed;
  in.gravity[D - 1] = -9.81;
  in.applied = &applied;
  in.drag_coefficient = &coefficient;
  in.drag_normal = &normal;
  in.drag_force = &drag;
  const Particles<D> start = p;
  Particles<D> scalar = p;
  std::vector<Vec<D>> scalar_drag(n);
  LeapfrogInputs<D> scalar_in = in;
  scalar_in.lanes = false;
  scalar_in.drag_force = &scalar_drag;
  const LeapfrogSums sums = leapfrog_step(p, in);
  const LeapfrogSums scalar_sums = leapfrog_step(scalar, scalar_in);
  EXPECT_EQ(std::memcmp(&sums, &scalar_sums, sizeof sums), 0);
  EXPECT_TRUE(same_bits(p.velocity, scalar.velocity));
  EXPECT_TRUE(same_bits(drag, scalar_drag));
  double worst = 0.0, worst_force = 0.0, external_power = 0.0;
  for (std::size_t a = 0; a < n; ++a) {
    const double m = start.mass[a], g = damping[start.material[a]];
    const Vec<D> force = start.force[a] + m * in.gravity;
    const Vec<D> exact = solve_implicit_drag_step<D>(start.velocity[a], force, normal[a], m, g, coefficient[a], in.dt);
    // The system's condition number is about 1 + x (up to 1e9 here): the elimination's own error is eps (1 + x).
    const double x = in.dt * coefficient[a] / m;
    worst = std::max(worst, norm(p.velocity[a] - exact) / (norm(exact) * (1.0 + x)));
    const Vec<D> tangential = exact - dot(exact, normal[a]) * normal[a];
    const Vec<D> expected_drag = -coefficient[a] * tangential;
    // The velocity's round-off eps |v| times c: the force's conditioning at large x.
    worst_force =
        std::max(worst_force, norm(drag[a] - expected_drag) / (norm(force) + coefficient[a] * norm(start.velocity[a])));
    external_power += dot(m * in.gravity + expected_drag, 0.5 * (start.velocity[a] + exact));
    if (coefficient[a] == 0.0) {
      EXPECT_EQ(norm(drag[a]), 0.0);
    }
  }
  std::printf("implicit drag step (%dD): v_new against the linear system's solution %.1e (1 + x), drag force %.1e\n", D,
              worst, worst_force);
  EXPECT_LT(worst, 1e-15);
  EXPECT_LT(worst_force, 1e-13);
  double drag_scale = 0.0;
  for (std::size_t a = 0; a < n; ++a) drag_scale += coefficient[a] * norm(start.velocity[a]) * norm(start.velocity[a]);
  EXPECT_NEAR(sums.external_power, external_power, 1e-13 * drag_scale);
}

TEST(ImplicitDrag, StepSolvesTheLinearSystem3D) { expect_implicit_drag_step<3>(); }
TEST(ImplicitDrag, StepSolvesTheLinearSystem2D) { expect_implicit_drag_step<2>(); }

// Many steps of one particle sliding on a tilted surface under a tangential load F_t, against the exact solution
// of m du/dt = F_t - (c + g m) u: u = u_inf + (u_0 - u_inf) exp(-(g + c/m) t) with u_inf = F_t / (c + g m), at
// x = dt c/m = 0.01 and x = 1e6 (the explicit bound is x < 2). The drag at v(t + dt/2) is backward Euler, first
// order: the velocity decays by 1/(1 + x) a step against exp(-x), the largest error x/(2e) of the change (at
// t = m/c), asserted below x/4; at x = 1e6 the particle is steady, u_inf to round-off (eps x: the correction
// removes all but 1/x of the kick), from the first step.
TEST(ImplicitDrag, SlidingParticleFollowsTheLinearOde) {
  for (const double x : {0.01, 1e6}) {
    Particles<3> p;
    p.resize(1);
    p.n_owned = 1;
    p.mass[0] = 2.0;
    p.inertia[0] = 1.0;
    p.radius[0] = 0.1;
    p.material[0] = 0;
    p.group_set[0] = 0;
    const double dt = 1e-3, g = 0.5, m = 2.0, c = x * m / dt, load = 3.0, u0 = 0.7;
    p.velocity[0] = Vec3{{u0, 0.0, 0.0}};
    p.force[0] = Vec3{{load, 0.0, -5.0}};  // pressed on the surface: no normal motion from the drag
    const std::vector<double> damping{g}, coefficient{c};
    const std::vector<Vec3> normal{Vec3{{0.0, 0.0, 1.0}}}, prescribed(1);
    std::vector<Vec3> drag(1);
    const std::vector<std::uint32_t> rule{kFreeParticle};
    const AppliedLoads<3> applied;
    LeapfrogInputs<3> in;
    in.dt = dt;
    in.damping_of_material = &damping;
    in.motion_rule = &rule;
    in.prescribed_velocity = &prescribed;
    in.applied = &applied;
    in.drag_coefficient = &coefficient;
    in.drag_normal = &normal;
    in.drag_force = &drag;
    const double rate = g + c / m, u_inf = load / (c + g * m);
    double worst = 0.0;
    for (int step = 1; step <= 400; ++step) {
      leapfrog_step(p, in);
      // v(t + dt/2) after the step from t = (step - 1) dt, the start v(-dt/2) = u0.
      const double exact = u_inf + (u0 - u_inf) * std::exp(-rate * step * dt);
      worst = std::max(worst, std::fabs(p.velocity[0][0] - exact) / std::fabs(u0 - u_inf));
      ASSERT_TRUE(std::isfinite(p.velocity[0][0]));
    }
    std::printf(
        "implicit drag, x = %g: u against the ODE's exact solution, worst %.2e of the change; end u / "
        "u_inf - 1 = %.1e\n",
        x, worst, p.velocity[0][0] / u_inf - 1.0);
    if (x < 1.0) {
      EXPECT_LT(worst, 0.25 * x);
    } else {
      EXPECT_NEAR(p.velocity[0][0] / u_inf, 1.0, 1e-15 * x);  // the correction cancels all but 1/x of v*
    }
    EXPECT_NEAR(drag[0][0], -c * p.velocity[0][0], 1e-12 * c * std::fabs(p.velocity[0][0]));
  }
}

}  // namespace

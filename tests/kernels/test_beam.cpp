// Co-rotational beam law: its linearisation at rest is exactly the Euler-Bernoulli stiffness matrix of the
// NUMFRAC paper's Eq. 2 (2D, 6x6) and its 12x12 extension (3D), Timoshenko's with Phi; forces and torques are
// the energy gradient with the node-coupling term on; large rigid rotations create no force.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <random>

#include "physics/beam.hpp"
#include "support/energy_gradient.hpp"

using namespace numfrac;
using namespace numfrac::testing;

namespace {

constexpr double E = 2.0e11, L = 0.01, EA = E * 3.0e-5, EI = E * 7.0e-11, GJ = 0.4 * E * 1.2e-10;

Beam euler_bernoulli() { return Beam{EA / L, 4.0 * EI / L, GJ / L, 2.0 * EI / L}; }
Beam timoshenko(double phi) {
  return Beam{EA / L, (4.0 + phi) * EI / (L * (1.0 + phi)), GJ / L, (2.0 - phi) * EI / (L * (1.0 + phi))};
}

// Generalised force vector (f_xi, f_yi, m_i, f_xj, f_yj, m_j) of a 2D bond along x with DOFs q added to rest.
std::array<double, 6> loads_2d(const Beam& law, const std::array<double, 6>& q) {
  const Vec2 xi0{{0, 0}}, xj0{{L, 0}};
  const auto frame = make_bond_frame(xi0, xj0, 0.0, 0.0);
  const auto r = law.evaluate(Vec2{{q[0], q[1]}}, Vec2{{L + q[3], q[4]}}, q[2], q[5], frame, L);
  return {-r.force_j[0], -r.force_j[1], r.torque_i, r.force_j[0], r.force_j[1], r.torque_j};
}

// K_ab = -d load_a / d q_b by central differences.
template <std::size_t N, class F>
std::array<std::array<double, N>, N> jacobian(F&& loads, double h_translation, double h_rotation,
                                              const std::array<bool, N>& is_rotation) {
  std::array<std::array<double, N>, N> K{};
  for (std::size_t b = 0; b < N; ++b) {
    std::array<double, N> q{};
    const double h = is_rotation[b] ? h_rotation : h_translation;
    q[b] = h;
    const auto up = loads(q);
    q[b] = -h;
    const auto down = loads(q);
    for (std::size_t a = 0; a < N; ++a) K[a][b] = -(up[a] - down[a]) / (2.0 * h);
  }
  return K;
}

TEST(Beam2D, LinearisationIsEq2) {
  const auto K = jacobian<6>([](const auto& q) { return loads_2d(euler_bernoulli(), q); }, 1e-9 * L, 1e-9,
                             {false, false, true, false, false, true});
  const double a = EA / L, b = 12 * EI / (L * L * L), c = 6 * EI / (L * L), d = 4 * EI / L, e = 2 * EI / L;
  const double eq2[6][6] = {{a, 0, 0, -a, 0, 0}, {0, b, c, 0, -b, c},   {0, c, d, 0, -c, e},
                            {-a, 0, 0, a, 0, 0}, {0, -b, -c, 0, b, -c}, {0, c, e, 0, -c, d}};
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) {
      // Units differ by row/column (N/m, N, N m): compare each entry against its own natural scale.
      const double scale = std::sqrt(std::fabs(eq2[i][i] * eq2[j][j]));
      EXPECT_NEAR(K[i][j], eq2[i][j], 1e-6 * scale) << "K[" << i << "][" << j << "]";
    }
}

TEST(Beam2D, TimoshenkoLinearisation) {
  const double phi = 0.7;
  const auto K = jacobian<6>([&](const auto& q) { return loads_2d(timoshenko(phi), q); }, 1e-9 * L, 1e-9,
                             {false, false, true, false, false, true});
  const double f = 1.0 / (1.0 + phi);
  EXPECT_NEAR(K[1][1], 12 * EI / (L * L * L) * f, 1e-6 * 12 * EI / (L * L * L));
  EXPECT_NEAR(K[1][2], 6 * EI / (L * L) * f, 1e-6 * 6 * EI / (L * L));
  EXPECT_NEAR(K[2][2], (4 + phi) * EI / L * f, 1e-6 * 4 * EI / L);
  EXPECT_NEAR(K[2][5], (2 - phi) * EI / L * f, 1e-6 * 4 * EI / L);
}

// 3D: DOFs (u_i, v_i, w_i, rx_i, ry_i, rz_i, u_j, ...), bond along x; rotations are small rotation vectors.
std::array<double, 12> loads_3d(const Beam& law, const std::array<double, 12>& q) {
  const Vec3 xi0{{0, 0, 0}}, xj0{{L, 0, 0}};
  const auto frame = make_bond_frame(xi0, xj0, Quat{}, Quat{});
  const Vec3 xi{{q[0], q[1], q[2]}}, xj{{L + q[6], q[7], q[8]}};
  const Quat qi = quat_from_rotation_vector(Vec3{{q[3], q[4], q[5]}});
  const Quat qj = quat_from_rotation_vector(Vec3{{q[9], q[10], q[11]}});
  const auto r = law.evaluate(xi, xj, qi, qj, frame, L);
  std::array<double, 12> out{};
  for (int k = 0; k < 3; ++k) {
    out[k] = -r.force_j[k];
    out[3 + k] = r.torque_i[k];
    out[6 + k] = r.force_j[k];
    out[9 + k] = r.torque_j[k];
  }
  return out;
}

TEST(Beam3D, LinearisationIsThe12x12BeamMatrix) {
  std::array<bool, 12> rot{};
  for (int k : {3, 4, 5, 9, 10, 11}) rot[k] = true;
  const auto K = jacobian<12>([](const auto& q) { return loads_3d(euler_bernoulli(), q); }, 1e-9 * L, 1e-9, rot);
  const double a = EA / L, t = GJ / L, b = 12 * EI / (L * L * L), c = 6 * EI / (L * L), d = 4 * EI / L, e = 2 * EI / L;
  double ref[12][12] = {};
  auto sym = [&](int i, int j, double v) { ref[i][j] = ref[j][i] = v; };
  sym(0, 0, a), sym(6, 6, a), sym(0, 6, -a);
  sym(3, 3, t), sym(9, 9, t), sym(3, 9, -t);
  // Bending in x-y (v, rz) and in x-z (w, ry; opposite sign of the coupling).
  sym(1, 1, b), sym(7, 7, b), sym(1, 7, -b), sym(1, 5, c), sym(1, 11, c), sym(5, 7, -c), sym(7, 11, -c);
  sym(5, 5, d), sym(11, 11, d), sym(5, 11, e);
  sym(2, 2, b), sym(8, 8, b), sym(2, 8, -b), sym(2, 4, -c), sym(2, 10, -c), sym(4, 8, c), sym(8, 10, c);
  sym(4, 4, d), sym(10, 10, d), sym(4, 10, e);
  for (int i = 0; i < 12; ++i)
    for (int j = 0; j < 12; ++j) {
      const double scale = std::sqrt(std::fabs(ref[i][i] * ref[j][j]));
      EXPECT_NEAR(K[i][j], ref[i][j], 1e-6 * scale) << "K[" << i << "][" << j << "]";
    }
}

TEST(Beam3D, ForcesAreEnergyGradientWithCoupling) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Beam law = timoshenko(0.4);
  const Vec3 xi0{{0.0, 0.1, 0.2}}, xj0{{0.3 * L, 0.9 * L, -0.3 * L}};
  const auto frame = make_bond_frame(xi0, xj0, Quat{}, Quat{});
  const double L0 = norm(xj0 - xi0);
  for (int trial = 0; trial < 20; ++trial) {
    const Vec3 xj = xj0 + 0.2 * L * Vec3{{u(rng), u(rng), u(rng)}};
    const Quat qi = quat_from_rotation_vector(0.5 * Vec3{{u(rng), u(rng), u(rng)}});
    const Quat qj = quat_from_rotation_vector(0.5 * Vec3{{u(rng), u(rng), u(rng)}});
    const auto r = law.evaluate(xi0, xj, qi, qj, frame, L0);
    const EnergyGradient3D g = energy_gradient_3d(law, xi0, xj, qi, qj, frame, L0, 1e-7 * L, 1e-7);
    const double fs = norm(r.force_j), ts = norm(r.torque_i) + norm(r.torque_j);
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(r.force_j[c], g.force_j[c], 1e-6 * fs);
      EXPECT_NEAR(r.torque_i[c], g.torque_i[c], 1e-6 * ts);
      EXPECT_NEAR(r.torque_j[c], g.torque_j[c], 1e-6 * ts);
    }
  }
}

TEST(Beam2D, ForcesAreEnergyGradientWithCoupling) {
  at_random_2d_states(euler_bernoulli(), L, 9, [](const auto& r, const EnergyGradient2D& g) {
    for (int c = 0; c < 2; ++c) EXPECT_NEAR(r.force_j[c], g.force_j[c], 1e-6 * norm(r.force_j));
    const double ts = std::fabs(r.torque_i) + std::fabs(r.torque_j);
    EXPECT_NEAR(r.torque_i, g.torque_i, 1e-6 * ts);
    EXPECT_NEAR(r.torque_j, g.torque_j, 1e-6 * ts);
  });
}

// Rigid rotation of a deformed bond: same energy, rotated loads.
TEST(Beam3D, ObjectiveUnderLargeRotation) {
  const Beam law = timoshenko(0.3);
  const Vec3 xi{{0, 0, 0}}, xj0{{L, 0, 0}};
  const auto frame = make_bond_frame(xi, xj0, Quat{}, Quat{});
  const Vec3 xj{{1.001 * L, 0.02 * L, -0.01 * L}};
  const Quat qi = quat_from_rotation_vector(Vec3{{0.01, -0.02, 0.03}});
  const Quat qj = quat_from_rotation_vector(Vec3{{-0.02, 0.01, 0.015}});
  const auto before = law.evaluate(xi, xj, qi, qj, frame, L);
  for (const double degrees : {90.0, 179.0}) {
    const Quat R = quat_from_axis_angle(Vec3{{1, -2, 0.5}}, degrees * M_PI / 180.0);
    const auto after = law.evaluate(rotate(R, xi), rotate(R, xj), R * qi, R * qj, frame, L);
    EXPECT_NEAR(after.energy, before.energy, 1e-10 * before.energy);
    EXPECT_LT(norm(after.force_j - rotate(R, before.force_j)), 1e-10 * norm(before.force_j));
    EXPECT_LT(norm(after.torque_i - rotate(R, before.torque_i)), 1e-10 * norm(before.torque_i));
    EXPECT_LT(norm(after.torque_j - rotate(R, before.torque_j)), 1e-10 * norm(before.torque_j));
  }
}

}  // namespace

// The arithmetic of the vector kernels' law (beam_law_3d with SeriesAngles, kernels/beam_lanes.cpp) counted
// by instantiating it with a type that counts its operations: + and - (binary), *, /, sqrt, one each (an FMA
// counts as two, as in the peak; sign flips and selects are not counted). docs/performance.md reports these
// counts; the divisions and square roots are the law's slowest operations, so their number is asserted.
namespace {

struct OperationCounts {
  int additions = 0, multiplications = 0, divisions = 0, square_roots = 0;
  int total() const { return additions + multiplications + divisions + square_roots; }
};
OperationCounts counted_operations;

struct Counted {
  double v = 0.0;
  Counted() = default;
  Counted(double x) : v(x) {}  // NOLINT: the law writes its constants as T(1.0)
  friend Counted operator+(Counted a, Counted b) { return ++counted_operations.additions, Counted(a.v + b.v); }
  friend Counted operator-(Counted a, Counted b) { return ++counted_operations.additions, Counted(a.v - b.v); }
  friend Counted operator*(Counted a, Counted b) { return ++counted_operations.multiplications, Counted(a.v * b.v); }
  friend Counted operator/(Counted a, Counted b) { return ++counted_operations.divisions, Counted(a.v / b.v); }
  friend Counted operator-(Counted a) { return Counted(-a.v); }
  friend bool operator<(Counted a, Counted b) { return a.v < b.v; }
  friend bool operator>(Counted a, Counted b) { return a.v > b.v; }
  friend Counted sqrt(Counted a) { return ++counted_operations.square_roots, Counted(std::sqrt(a.v)); }
  friend Counted fabs(Counted a) { return Counted(std::fabs(a.v)); }
};

}  // namespace

TEST(Beam3D, OperationCountOfTheKernelsLaw) {
  // A bond in the elastic range (every angle in the series), in the kernel's arithmetic and as doubles.
  const Vec3 xi{{0.0, 0.1, 0.2}}, xj0{{0.3 * L, 0.9 * L, -0.3 * L}};
  const BondFrame<3> frame = make_bond_frame(xi, xj0, Quat{}, Quat{});
  const Vec3 d = xj0 - xi + Vec3{{1e-4 * L, -2e-4 * L, 3e-4 * L}};
  const Quat qi = quat_from_rotation_vector(Vec3{{0.01, -0.02, 0.005}});
  const Quat qj = quat_from_rotation_vector(Vec3{{-0.015, 0.01, 0.02}});
  const Beam law = timoshenko(0.4);
  auto vec = [](const Vec3& v) { return Vec3Of<Counted>{v[0], v[1], v[2]}; };
  const BeamBond3<Counted> bond{vec(d),
                                {qi.w, qi.x, qi.y, qi.z},
                                {qj.w, qj.x, qj.y, qj.z},
                                vec(frame.arm_i),
                                vec(frame.arm_j),
                                vec(frame.perp_i),
                                vec(frame.perp_j),
                                norm(xj0 - xi),
                                law.k_n,
                                law.k_bend,
                                law.k_twist,
                                law.k_bend_cross};
  counted_operations = {};
  const BeamState3<Counted> s = beam_law_3d<SeriesAngles>(bond);
  const OperationCounts c = counted_operations;
  std::printf(
      "3D beam law (kernels' form), per bond: %d additions, %d multiplications, %d divisions, %d square "
      "roots: %d operations\n",
      c.additions, c.multiplications, c.divisions, c.square_roots, c.total());
  EXPECT_TRUE(s.in_series);
  // The counted evaluation is the law's: the same loads as the reference, to round-off.
  const BondResult<3> r = law.evaluate(xi, xi + d, qi, qj, frame, norm(xj0 - xi));
  const Vec3 force{{s.force_j.x.v, s.force_j.y.v, s.force_j.z.v}};
  EXPECT_LE(norm(force - r.force_j), 1e-12 * norm(r.force_j));
  EXPECT_EQ(c.divisions, 2);
  EXPECT_EQ(c.square_roots, 1);
  EXPECT_EQ(c.total(), 520);
}

// Determinism (ARCHITECTURE.md, Contracts): 1 and 2 threads give bit-identical states; the optimised bond
// gather matches a plain reference loop.
#include <gtest/gtest.h>
#include <omp.h>

#include <cstring>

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
    p.orientation[a] = quat_from_rotation_vector(0.02 * Vec3{{hashed_uniform(31 * a + 5), hashed_uniform(31 * a + 6),
                                                              hashed_uniform(31 * a + 7)}});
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

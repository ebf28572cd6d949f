// The step's extension points (docs/architecture.md, "Adding a part"): a force field added to a Simulation
// acts like the built-in body forces, in the integrator and in the ledger.
#include <gtest/gtest.h>

#include <memory>

#include "support/scenes.hpp"

namespace numfrac {
namespace {

using testing::TestRun;

// m g on every owned particle: the same force as the scene's gravity, computed the same way.
template <int D>
class UniformField : public ForceField<D> {
 public:
  explicit UniformField(const Vec<D>& g) : g_(g) {}
  const char* name() const override { return "uniform"; }
  void add(const Particles<D>& p, double, std::vector<Vec<D>>& force) const override {
    for (std::size_t a = 0; a < p.n_owned; ++a) force[a] += p.mass[a] * g_;
  }

 private:
  Vec<D> g_;
};

// A clamped damped body sagging under gravity, once by the scene's gravity and once by a force field with
// gravity off: the same bits in every position and in the ledger (x + 0 = x for the field's term, and the
// integrator books both as external work).
template <int D>
void field_reproduces_gravity(const std::string& toml, const Vec<D>& g, const std::string& gravity_key) {
  TestRun<D> by_gravity(toml, {"gravity=" + gravity_key});
  TestRun<D> by_field(toml);
  by_field.sim.add_force_field(std::make_unique<UniformField<D>>(g));
  const double dt = 0.5 * by_gravity.sim.step_bound(true).lanczos;
  by_gravity.sim.set_dt(dt);
  by_field.sim.set_dt(dt);
  for (int n = 0; n < 300; ++n) {
    by_gravity.sim.step(n % 50 == 0);
    by_field.sim.step(n % 50 == 0);
  }
  const Particles<D>& a = by_gravity.sim.particles();
  const Particles<D>& b = by_field.sim.particles();
  double sag = 0.0;
  for (std::size_t k = 0; k < a.n_owned; ++k) {
    for (int c = 0; c < D; ++c) ASSERT_EQ(a.position[k][c], b.position[k][c]) << "particle " << k << " component " << c;
    sag = std::max(sag, std::fabs(a.position[k][D - 1] - a.initial_position[k][D - 1]));
  }
  EXPECT_GT(sag, 0.0);  // the force moved the body
  EXPECT_EQ(by_gravity.sim.ledger().external_work, by_field.sim.ledger().external_work);
  EXPECT_GT(by_field.sim.ledger().external_work, 0.0);
  EXPECT_LT(by_field.sim.ledger().relative_imbalance(), 1e-6);
}

TEST(Parts, ForceFieldActsLikeGravity2D) {
  Vec<2> g;
  g[1] = -9.81;
  field_reproduces_gravity<2>(testing::plate_2d(true, 2000.0), g, "[0.0, -9.81]");
}

TEST(Parts, ForceFieldActsLikeGravity3D) {
  Vec<3> g;
  g[2] = -9.81;
  field_reproduces_gravity<3>(testing::block_3d(true, 2000.0), g, "[0.0, 0.0, -9.81]");
}

}  // namespace
}  // namespace numfrac

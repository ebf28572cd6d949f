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

// An intact solid's contact list is empty, so Contacts holds no per-particle gather of contact loads (48 bytes a
// particle in 3D) and the integrator reads none; the body steps with the bits of the same body whose gather is
// held (a wall that never touches keeps it), and the gather comes back once broken bonds put pairs in the list.
TEST(Parts, ContactsHoldNoLoadGatherWhileNothingCanTouch) {
  const std::string intact = testing::block_3d(true, 0.0, "[contacts]\n");
  const std::string walled = intact + "[walls.far]\npoint = [0.0, 0.0, -1.0]\nnormal = [0.0, 0.0, 1.0]\n";
  TestRun<3> bare(intact);
  TestRun<3> held(walled);
  const double dt = 0.5 * bare.sim.step_bound(true).lanczos;
  bare.sim.set_dt(dt);
  held.sim.set_dt(dt);
  testing::shake(bare.sim.particles(), 1e-3, 1e-1);
  testing::shake(held.sim.particles(), 1e-3, 1e-1);
  for (int n = 0; n < 200; ++n) {
    bare.sim.step(n % 50 == 0);
    held.sim.step(n % 50 == 0);
  }
  const std::size_t n_owned = bare.sim.particles().n_owned;
  ASSERT_EQ(bare.sim.contacts().list().size(), 0u);
  EXPECT_TRUE(bare.sim.contacts().work().force.empty());
  EXPECT_TRUE(bare.sim.contacts().work().torque.empty());
  EXPECT_EQ(held.sim.contacts().work().force.size(), n_owned);
  // What the list holds for an intact body: its positions at the build (24 bytes) and offsets (8) per particle,
  // a mark per bond (1); less than the 48 bytes per particle of the gather alone.
  EXPECT_LT(bare.sim.contact_bytes(), 48.0 * static_cast<double>(n_owned));
  const Particles<3>& a = bare.sim.particles();
  const Particles<3>& b = held.sim.particles();
  for (std::size_t k = 0; k < n_owned; ++k)
    for (int c = 0; c < 3; ++c) {
      ASSERT_EQ(a.position[k][c], b.position[k][c]) << "particle " << k << " component " << c;
      ASSERT_EQ(a.angular_velocity[k][c], b.angular_velocity[k][c]) << "particle " << k << " component " << c;
    }
  EXPECT_EQ(bare.sim.ledger().kinetic_translation, held.sim.ledger().kinetic_translation);
  for (std::size_t k = 0; k < bare.sim.bonds().size(); ++k) bare.sim.break_bond(k);
  bare.sim.step(true);
  EXPECT_GT(bare.sim.contacts().list().size(), 0u);
  EXPECT_EQ(bare.sim.contacts().work().force.size(), n_owned);
}

}  // namespace
}  // namespace numfrac

// Probes ([probes.NAME], src/run/parts/probes.hpp) on states whose answers are known: a rigid translation and
// rotation (means exact), a uniformly strained plate (the mean particle stress of its interior is the lattice's
// stress), a free bar pulled by end forces at static equilibrium (the force across a plane is the end force);
// and snapshots limited to a region and to fields.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "io/snapshot_writer.hpp"
#include "run/distributed.hpp"
#include "support/scenes.hpp"

namespace numfrac {
namespace {

using testing::TestRun;

// Column `name` of a probes row.
double value(const Probes<2>& probes, const std::vector<double>& row, const std::string& name) {
  const std::vector<std::string> columns = probes.columns();
  for (std::size_t c = 0; c < columns.size(); ++c)
    if (columns[c] == name) return row.at(c);
  ADD_FAILURE() << "no column " << name;
  return 0.0;
}

// One step with the state set by the caller: the probes measure that state (the step's start).
template <int D>
std::vector<double> measured_row(TestRun<D>& run) {
  run.sim.set_dt(1e-12);
  run.sim.step(false);
  const std::vector<std::vector<double>> rows = run.sim.probes().take_rows();
  EXPECT_EQ(rows.size(), 1u);
  return rows.empty() ? std::vector<double>{} : rows.front();
}

const std::string kWholePlate =
    "[probes.all]\nregion = { type = \"box\", min = [-1.0, -1.0], max = [2.0, 2.0] }\n"
    "every = 1\n";

TEST(Probes, RigidTranslationAndRotationGiveExactMeans) {
  TestRun<2> run(testing::plate_2d(false, 0.0, 0.2, kWholePlate));
  Particles<2>& p = run.sim.particles();
  // Dyadic values: n copies sum exactly, so the mean is the value itself.
  const Vec2 u{{0x1p-10, -0x1p-11}}, v{{0x1p-3, 0x1p-4}};
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    p.position[a] = p.initial_position[a] + u;
    p.velocity[a] = v;
    p.orientation[a] = 0x1p-6;
  }
  const std::vector<double> row = measured_row(run);
  const Probes<2>& probes = run.sim.probes();
  EXPECT_EQ(value(probes, row, "step"), 0.0);
  EXPECT_EQ(value(probes, row, "all.particles"), static_cast<double>(p.n_owned));
  EXPECT_EQ(value(probes, row, "all.displacement_x"), u[0]);
  EXPECT_EQ(value(probes, row, "all.displacement_y"), u[1]);
  EXPECT_EQ(value(probes, row, "all.velocity_x"), v[0]);
  EXPECT_EQ(value(probes, row, "all.velocity_y"), v[1]);
  EXPECT_EQ(value(probes, row, "all.rotation"), 0x1p-6);
}

TEST(Probes, RotationIn3DIsTheMeanRotationVector) {
  TestRun<3> run(testing::block_3d(
      false, 0.0,
      "[probes.all]\nregion = { type = \"sphere\", center = [0.04, 0.02, 0.02], radius = 0.02 }\nevery = 1\n"));
  Particles<3>& p = run.sim.particles();
  const Vec3 phi{{0.3, -0.2, 0.1}};
  std::size_t inside = 0;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    p.orientation[a] = quat_from_rotation_vector(phi);
    inside += norm(p.initial_position[a] - Vec3{{0.04, 0.02, 0.02}}) <= 0.02 + 1e-11;
  }
  const std::vector<double> row = measured_row(run);
  ASSERT_EQ(row.size(), 2u + 1 + 3 + 3 + 3 + 9);
  EXPECT_EQ(row[2], static_cast<double>(inside));
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(row[9 + static_cast<std::size_t>(c)], phi[c], 1e-15);
}

// A uniform strain eps = diag(e, -nu e) of the plate (uniaxial stress): its interior particles, every bond
// present, carry sigma_xx = E e and no other stress, E and nu the lattice's (the calibration's affine values).
TEST(Probes, UniformStrainGivesTheLatticeStressInTheInterior) {
  const std::string probe =
      "[probes.inner]\nregion = { type = \"box\", min = [0.25, 0.15], max = [0.95, 0.55] }\n"
      "every = 1\n";
  TestRun<2> run(testing::plate_2d(false, 0.0, 0.2, probe));
  const BondCalibration& c = run.sim.body().calibration[0];
  const double e = 1e-7;
  Particles<2>& p = run.sim.particles();
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    p.position[a][0] = p.initial_position[a][0] * (1.0 + e);
    p.position[a][1] = p.initial_position[a][1] * (1.0 - c.predicted_poisson * e);
  }
  const std::vector<double> row = measured_row(run);
  const Probes<2>& probes = run.sim.probes();
  const double sigma = c.predicted_young * e;
  EXPECT_GT(value(probes, row, "inner.particles"), 10.0);
  // Bond forces are linear in the strain to O(e): 1e-6 of sigma covers e = 1e-7 and the round-off.
  EXPECT_NEAR(value(probes, row, "inner.stress_xx"), sigma, 1e-6 * sigma);
  EXPECT_NEAR(value(probes, row, "inner.stress_yy"), 0.0, 1e-6 * sigma);
  EXPECT_NEAR(value(probes, row, "inner.stress_xy"), 0.0, 1e-6 * sigma);
  EXPECT_NEAR(value(probes, row, "inner.stress_yx"), 0.0, 1e-6 * sigma);
}

// A free bar pulled by +-F on its end columns, damped to rest: the bonds crossing a plane between the ends carry
// F (the left part is in equilibrium under -F and their forces).
TEST(Probes, PlaneForceOfABarAtRestIsTheEndForce) {
  const double force = 1000.0;
  const std::string scene = "dimension = 2\n" + testing::ice("1.0e9", "0.2", "damping = 3000.0\n") +
                            testing::lattice_table("triangular", "0.1") +
                            testing::box_geometry("0.0, 0.0", "1.001, 0.35") +
                            "[groups.left]\nregion = { type = \"box\", min = [-1.0, -1.0], max = [0.075, 1.0] }\n"
                            "force = [-1000.0, 0.0]\n"
                            "[groups.right]\nregion = { type = \"box\", min = [0.925, -1.0], max = [2.0, 1.0] }\n"
                            "force = [1000.0, 0.0]\n" +
                            testing::auto_steps(1) + testing::no_snapshots() +
                            "[probes.cut]\nregion = { type = \"box\", min = [-1.0, -1.0], max = [2.0, 2.0] }\n"
                            "every = 1000\nplane_point = [0.525, 0.0]\nplane_normal = [2.0, 0.0]\n";
  TestRun<2> run(scene);
  run.sim.set_dt(0.5 * run.sim.step_bound(true).lanczos);
  std::vector<std::vector<double>> rows;
  for (int n = 0; n <= 20000; ++n) {
    run.sim.step(false);
    for (auto& row : run.sim.probes().take_rows()) rows.push_back(std::move(row));
  }
  ASSERT_EQ(rows.size(), 21u);
  const Probes<2>& probes = run.sim.probes();
  EXPECT_NEAR(value(probes, rows.back(), "cut.plane_force_x"), force, 1e-10 * force);
  EXPECT_NEAR(value(probes, rows.back(), "cut.plane_force_y"), 0.0, 1e-10 * force);
  // Early on the bar is still accelerating: the plane carries less.
  EXPECT_LT(value(probes, rows.front(), "cut.plane_force_x"), 0.5 * force);
}

TEST(Probes, ScenesWithoutProbesMeasureNothing) {
  TestRun<2> run(testing::plate_2d(false));
  EXPECT_FALSE(run.sim.probes().any());
  EXPECT_FALSE(run.sim.probes().due(0));
  run.sim.set_dt(1e-9);
  run.sim.step(false);
  EXPECT_TRUE(run.sim.probes().take_rows().empty());
}

// [output] snapshot_fields and snapshot_region: the file holds those columns (and global_id, position) of the
// region's particles, and the live bonds between them.
TEST(Snapshots, LimitedToARegionAndToFields) {
  TestRun<2> run(testing::plate_2d(false),
                 {"output.snapshot_fields=[\"velocity\", \"broken_bonds\"]",
                  "output.snapshot_region={ type = \"box\", min = [0.0, 0.0], max = [0.45, 0.3] }"});
  const Particles<2>& p = run.sim.particles();
  const SnapshotData s = make_snapshot(p, run.sim.bonds(), 0, 0.0, snapshot_selection(run.scene, p));
  std::size_t inside = 0;
  for (std::size_t a = 0; a < p.n_owned; ++a)
    inside += p.initial_position[a][0] <= 0.45 + 1e-10 && p.initial_position[a][1] <= 0.3 + 1e-10;
  ASSERT_GT(inside, 3u);
  EXPECT_EQ(s.global_id().size(), inside);
  EXPECT_EQ(s.position().size(), 3 * inside);
  EXPECT_EQ(s.real("velocity").size(), 3 * inside);
  EXPECT_EQ(s.int32("broken_bonds").size(), inside);
  EXPECT_TRUE(s.real("displacement").empty());
  EXPECT_TRUE(s.real("mass").empty());
  EXPECT_TRUE(s.bonds.empty());  // "bonds" not listed
  EXPECT_EQ(s.omitted, (std::vector<std::string>{"displacement", "orientation", "mass"}));

  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("numfrac_limited_snapshot_" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  {
    SnapshotWriter writer(dir.string());
    writer.write(s);
  }
  const SnapshotData back = read_snapshot((dir / "snapshots.h5").string(), 0);
  EXPECT_EQ(back.omitted, s.omitted);
  EXPECT_EQ(back.global_id(), s.global_id());
  EXPECT_EQ(back.real("velocity"), s.real("velocity"));
  EXPECT_EQ(back.int32("broken_bonds"), s.int32("broken_bonds"));
  std::filesystem::remove_all(dir);

  // With "bonds" listed, the live bonds whose both ends are in the region, as rows of the snapshot.
  TestRun<2> with_bonds(testing::plate_2d(false),
                        {"output.snapshot_fields=[\"bonds\"]",
                         "output.snapshot_region={ type = \"box\", min = [0.0, 0.0], max = [0.45, 0.3] }"});
  const SnapshotData b = make_snapshot(with_bonds.sim.particles(), with_bonds.sim.bonds(), 0, 0.0,
                                       snapshot_selection(with_bonds.scene, with_bonds.sim.particles()));
  ASSERT_FALSE(b.bonds.empty());
  for (const std::int64_t row : b.bonds) EXPECT_LT(row, static_cast<std::int64_t>(inside));
}

}  // namespace
}  // namespace numfrac

// Good scenes: every field of Scene gets the value the file (or a --set override, or the default) gives.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "io/scene_reader.hpp"
#include "support/scene_text.hpp"

namespace numfrac {
namespace {

void expect_vec(const Vec3& v, double x, double y, double z) {
  EXPECT_DOUBLE_EQ(v[0], x);
  EXPECT_DOUBLE_EQ(v[1], y);
  EXPECT_DOUBLE_EQ(v[2], z);
}

const MaterialSpec* material(const Scene& s, const std::string& name) {
  for (const auto& m : s.materials)
    if (m.name == name) return &m;
  return nullptr;
}
const GroupSpec* group(const Scene& s, const std::string& name) {
  for (const auto& g : s.groups)
    if (g.name == name) return &g;
  return nullptr;
}

// Every key the reader knows, set to a value other than its default.
const std::string full_3d = R"(
dimension = 3
gravity = [0.5, -1.0, -9.81]
[materials.rock]
density = 2500.0
young = 3.0e10
poisson = 0.25
damping = 4.0
[materials.glue]
density = 1200      # an integer-valued float and an integer elsewhere: both are numbers
young = 2000000000
poisson = -0.2
[lattice]
type = "simple_cubic"
spacing = 0.01
material = "glue"
[geometry]
shape = { type = "box", min = [0.0, -0.1, 0.0], max = [0.2, 0.1, 0.05] }
subtract = [ { type = "sphere", center = [0.1, 0.05, 0.025], radius = 0.02 },
             { type = "cylinder", from = [0.0, 0.0, 0.0], to = [0.0, 0.0, 0.05], radius = 0.01 } ]
[bonding]
cutoff = 1.3
law = "shear_beam"
[groups.clamp]
region = { type = "box", min = [-1.0, -1.0, -1.0], max = [0.001, 1.0, 1.0] }
fixed = true
[groups.pull]
region = { type = "sphere", center = [0.2, 0.0, 0.0], radius = 0.01 }
velocity = [0.1, 0.0, -0.2]
[groups.shake]
region = { type = "box", min = [0.15, -1.0, -1.0], max = [0.16, 1.0, 1.0] }
velocity = [0.0, 0.0, 0.001]
velocity_amplitude = [0.0, 0.0, 0.01]
frequency = 50.0
phase = 1.5
[groups.load]
region = { type = "cylinder", from = [0.1, 0.0, 0.05], to = [0.1, 0.0, 0.06], radius = 0.02 }
force = [0.0, 0.0, -100.0]
[time]
dt = 1.0e-6
safety = 0.8
end_time = 0.002
[output]
snapshot_every = 50
diagnostics_every = 5
snapshots = false
progress_seconds = 10.0
)";

// Only the required keys: everything else takes its default.
const std::string minimal_2d = "\ndimension = 2\n" + testing::ice() + testing::lattice_table("triangular", "0.1") +
                               testing::box_geometry("0.0, 0.0", "1.0, 0.5") + testing::auto_steps(100);

// full_3d with an FCC lattice, so that overriding the type to simple_cubic changes something.
std::string full_3d_fcc() {
  std::string text = full_3d;
  text.replace(text.find("\"simple_cubic\""), 14, "\"fcc\"");
  return text;
}

TEST(SceneReader, FullSceneGivesEveryField) {
  const Scene s = read_scene_text(full_3d, "full.toml");
  EXPECT_EQ(s.file, "full.toml");
  EXPECT_EQ(s.dimension, 3);
  expect_vec(s.gravity, 0.5, -1.0, -9.81);

  ASSERT_EQ(s.materials.size(), 2u);
  const MaterialSpec* rock = material(s, "rock");
  const MaterialSpec* glue = material(s, "glue");
  ASSERT_TRUE(rock && glue);
  EXPECT_DOUBLE_EQ(rock->density, 2500.0);
  EXPECT_DOUBLE_EQ(rock->young, 3.0e10);
  EXPECT_DOUBLE_EQ(rock->poisson, 0.25);
  EXPECT_DOUBLE_EQ(rock->damping, 4.0);
  EXPECT_DOUBLE_EQ(glue->density, 1200.0);
  EXPECT_DOUBLE_EQ(glue->young, 2.0e9);
  EXPECT_DOUBLE_EQ(glue->poisson, -0.2);
  EXPECT_DOUBLE_EQ(glue->damping, 0.0);

  EXPECT_EQ(s.lattice.type, LatticeType::simple_cubic);
  EXPECT_DOUBLE_EQ(s.lattice.spacing, 0.01);
  ASSERT_GE(s.lattice.material, 0);
  ASSERT_LT(s.lattice.material, 2);
  EXPECT_EQ(s.materials[s.lattice.material].name, "glue");

  EXPECT_EQ(s.shape.kind, ShapeSpec::Kind::box);
  expect_vec(s.shape.min, 0.0, -0.1, 0.0);
  expect_vec(s.shape.max, 0.2, 0.1, 0.05);
  ASSERT_EQ(s.subtract.size(), 2u);
  EXPECT_EQ(s.subtract[0].kind, ShapeSpec::Kind::sphere);  // file order: notches are applied in order
  expect_vec(s.subtract[0].center, 0.1, 0.05, 0.025);
  EXPECT_DOUBLE_EQ(s.subtract[0].radius, 0.02);
  EXPECT_EQ(s.subtract[1].kind, ShapeSpec::Kind::cylinder);
  expect_vec(s.subtract[1].axis_from, 0.0, 0.0, 0.0);
  expect_vec(s.subtract[1].axis_to, 0.0, 0.0, 0.05);
  EXPECT_DOUBLE_EQ(s.subtract[1].radius, 0.01);

  EXPECT_DOUBLE_EQ(s.bonding.cutoff, 1.3);
  EXPECT_EQ(s.bonding.law.law, BondLawKind::shear_beam);

  ASSERT_EQ(s.groups.size(), 4u);
  const GroupSpec* clamp = group(s, "clamp");
  const GroupSpec* pull = group(s, "pull");
  const GroupSpec* shake = group(s, "shake");
  const GroupSpec* load = group(s, "load");
  ASSERT_TRUE(clamp && pull && shake && load);

  EXPECT_EQ(clamp->kind, GroupSpec::Kind::fixed);
  EXPECT_EQ(clamp->region.kind, ShapeSpec::Kind::box);
  expect_vec(clamp->region.min, -1.0, -1.0, -1.0);
  expect_vec(clamp->region.max, 0.001, 1.0, 1.0);

  EXPECT_EQ(pull->kind, GroupSpec::Kind::velocity);
  EXPECT_EQ(pull->region.kind, ShapeSpec::Kind::sphere);
  expect_vec(pull->region.center, 0.2, 0.0, 0.0);
  EXPECT_DOUBLE_EQ(pull->region.radius, 0.01);
  expect_vec(pull->velocity, 0.1, 0.0, -0.2);
  expect_vec(pull->velocity_amplitude, 0.0, 0.0, 0.0);  // constant velocity: no sinusoidal part
  EXPECT_DOUBLE_EQ(pull->frequency, 0.0);
  EXPECT_DOUBLE_EQ(pull->phase, 0.0);

  EXPECT_EQ(shake->kind, GroupSpec::Kind::velocity);
  expect_vec(shake->velocity, 0.0, 0.0, 0.001);
  expect_vec(shake->velocity_amplitude, 0.0, 0.0, 0.01);
  EXPECT_DOUBLE_EQ(shake->frequency, 50.0);
  EXPECT_DOUBLE_EQ(shake->phase, 1.5);

  EXPECT_EQ(load->kind, GroupSpec::Kind::force);
  EXPECT_EQ(load->region.kind, ShapeSpec::Kind::cylinder);
  expect_vec(load->region.axis_from, 0.1, 0.0, 0.05);
  expect_vec(load->region.axis_to, 0.1, 0.0, 0.06);
  EXPECT_DOUBLE_EQ(load->region.radius, 0.02);
  expect_vec(load->force, 0.0, 0.0, -100.0);

  ASSERT_TRUE(s.time.dt.has_value());
  EXPECT_DOUBLE_EQ(*s.time.dt, 1.0e-6);
  EXPECT_DOUBLE_EQ(s.time.safety, 0.8);
  ASSERT_TRUE(s.time.end_time.has_value());
  EXPECT_DOUBLE_EQ(*s.time.end_time, 0.002);
  EXPECT_FALSE(s.time.steps.has_value());

  EXPECT_EQ(s.output.snapshot_every, 50);
  EXPECT_EQ(s.output.diagnostics_every, 5);
  EXPECT_FALSE(s.output.snapshots);
  EXPECT_DOUBLE_EQ(s.output.progress_seconds, 10.0);
}

TEST(SceneReader, MinimalSceneTakesTheDefaults) {
  const Scene s = read_scene_text(minimal_2d, "minimal.toml");
  EXPECT_EQ(s.dimension, 2);
  ASSERT_EQ(s.materials.size(), 1u);
  EXPECT_EQ(s.materials[0].name, "ice");
  EXPECT_DOUBLE_EQ(s.materials[0].damping, 0.0);
  EXPECT_EQ(s.lattice.type, LatticeType::triangular);
  EXPECT_EQ(s.lattice.material, 0);  // the only material needs no lattice.material
  EXPECT_DOUBLE_EQ(s.lattice.thickness, s.lattice.spacing);
  EXPECT_TRUE(s.subtract.empty());
  EXPECT_DOUBLE_EQ(s.bonding.cutoff, 1.1);
  EXPECT_EQ(s.bonding.law.law, BondLawKind::shear_beam);
  EXPECT_TRUE(s.groups.empty());
  expect_vec(s.gravity, 0.0, 0.0, 0.0);
  EXPECT_FALSE(s.time.dt.has_value());  // "auto"
  EXPECT_DOUBLE_EQ(s.time.safety, 0.5);
  EXPECT_FALSE(s.time.end_time.has_value());
  ASSERT_TRUE(s.time.steps.has_value());
  EXPECT_EQ(*s.time.steps, 100);
  EXPECT_EQ(s.output.snapshot_every, 0);
  EXPECT_EQ(s.output.diagnostics_every, 0);
  EXPECT_TRUE(s.output.snapshots);
  EXPECT_DOUBLE_EQ(s.output.progress_seconds, 2.0);
}

// In 2D the file gives two components; the third must be exactly zero everywhere.
TEST(SceneReader, TwoDimensionalVectorsHaveZeroZ) {
  const std::string hole = "subtract = [ { type = \"disc\", center = [0.5, 0.25], radius = 0.05 } ]\n";
  const std::string plate = "\ndimension = 2\ngravity = [0.0, -9.81]\n" + testing::ice() +
                            testing::lattice_table("triangular", "0.1") +
                            testing::box_geometry("0.0, 0.0", "1.0, 0.5", hole) + R"([groups.pull]
region = { type = "rectangle", min = [0.9, -1.0], max = [2.0, 2.0] }
velocity = [0.1, 0.2]
velocity_amplitude = [0.3, 0.4]
frequency = 2.0
[groups.push]
region = { type = "circle", center = [0.0, 0.25], radius = 0.1 }
force = [5.0, 6.0]
)" + testing::auto_steps(10);
  const Scene s = read_scene_text(plate, "plate.toml");
  expect_vec(s.gravity, 0.0, -9.81, 0.0);
  expect_vec(s.shape.min, 0.0, 0.0, 0.0);
  expect_vec(s.shape.max, 1.0, 0.5, 0.0);
  ASSERT_EQ(s.subtract.size(), 1u);
  EXPECT_EQ(s.subtract[0].kind, ShapeSpec::Kind::sphere);
  expect_vec(s.subtract[0].center, 0.5, 0.25, 0.0);
  const GroupSpec* pull = group(s, "pull");
  const GroupSpec* push = group(s, "push");
  ASSERT_TRUE(pull && push);
  EXPECT_EQ(pull->region.kind, ShapeSpec::Kind::box);
  expect_vec(pull->region.min, 0.9, -1.0, 0.0);
  expect_vec(pull->region.max, 2.0, 2.0, 0.0);
  expect_vec(pull->velocity, 0.1, 0.2, 0.0);
  expect_vec(pull->velocity_amplitude, 0.3, 0.4, 0.0);
  EXPECT_DOUBLE_EQ(pull->frequency, 2.0);
  EXPECT_EQ(push->region.kind, ShapeSpec::Kind::sphere);
  expect_vec(push->region.center, 0.0, 0.25, 0.0);
  expect_vec(push->force, 5.0, 6.0, 0.0);
}

TEST(SceneReader, ExplicitThicknessAndHexagonalAlias) {
  const Scene s = read_scene_text(minimal_2d, "plate.toml", {"lattice.type=hexagonal", "lattice.thickness=0.02"});
  EXPECT_EQ(s.lattice.type, LatticeType::triangular);
  EXPECT_DOUBLE_EQ(s.lattice.thickness, 0.02);
}

TEST(SceneReader, SimpleCubicAlias) {
  const Scene s = read_scene_text(full_3d, "full.toml", {"lattice.type=sc"});
  EXPECT_EQ(s.lattice.type, LatticeType::simple_cubic);
}

TEST(SceneReader, DefaultSceneFileReads) {
  const Scene s = read_scene_file(std::string(NUMFRAC_SOURCE_DIR) + "/scenes/default.toml");
  EXPECT_EQ(s.dimension, 3);
  ASSERT_EQ(s.materials.size(), 1u);
  EXPECT_EQ(s.materials[0].name, "gel");
  EXPECT_DOUBLE_EQ(s.materials[0].young, 5.0e5);
  EXPECT_EQ(s.lattice.type, LatticeType::fcc);
  expect_vec(s.gravity, 0.0, 0.0, -9.81);
  ASSERT_EQ(s.groups.size(), 1u);
  EXPECT_EQ(s.groups[0].kind, GroupSpec::Kind::fixed);
  EXPECT_EQ(s.output.snapshot_every, 400);
}

// --set: the value is read as TOML, or as a bare string when it is not TOML.
TEST(SceneOverrides, FloatAndIntegerNumbers) {
  EXPECT_DOUBLE_EQ(read_scene_text(minimal_2d, "s.toml", {"materials.ice.young=2e9"}).materials[0].young, 2e9);
  EXPECT_DOUBLE_EQ(read_scene_text(minimal_2d, "s.toml", {"materials.ice.young=5"}).materials[0].young, 5.0);
  EXPECT_EQ(*read_scene_text(minimal_2d, "s.toml", {"time.steps=7"}).time.steps, 7);
}

TEST(SceneOverrides, BareAndQuotedStrings) {
  const Scene bare = read_scene_text(full_3d_fcc(), "s.toml", {"lattice.type=simple_cubic"});
  EXPECT_EQ(bare.lattice.type, LatticeType::simple_cubic);
  const Scene quoted = read_scene_text(full_3d, "s.toml", {"lattice.type=\"fcc\""});
  EXPECT_EQ(quoted.lattice.type, LatticeType::fcc);
  const Scene later = read_scene_text(full_3d, "s.toml", {"lattice.type=\"fcc\"", "lattice.type=simple_cubic"});
  EXPECT_EQ(later.lattice.type, LatticeType::simple_cubic);  // later overrides win
  const Scene s = read_scene_text(full_3d, "s.toml", {"lattice.material=rock"});
  EXPECT_EQ(s.materials[s.lattice.material].name, "rock");
}

TEST(SceneOverrides, ArraysAndBooleans) {
  const Scene s = read_scene_text(full_3d, "s.toml", {"gravity=[0,0,-1]", "output.snapshots=true"});
  expect_vec(s.gravity, 0.0, 0.0, -1.0);
  EXPECT_TRUE(s.output.snapshots);
}

TEST(SceneOverrides, NewKeysAndTables) {
  const Scene s =
      read_scene_text(minimal_2d, "s.toml", {"time.safety=0.25", "bonding.cutoff=1.2", "output.diagnostics_every=3"});
  EXPECT_DOUBLE_EQ(s.time.safety, 0.25);
  EXPECT_DOUBLE_EQ(s.bonding.cutoff, 1.2);
  EXPECT_EQ(s.output.diagnostics_every, 3);
}

TEST(SceneOverrides, ArrayIndexPaths) {
  const Scene s = read_scene_text(full_3d, "s.toml", {"geometry.subtract.0.radius=0.03", "geometry.shape.max.0=0.4"});
  EXPECT_DOUBLE_EQ(s.subtract[0].radius, 0.03);
  EXPECT_DOUBLE_EQ(s.subtract[1].radius, 0.01);
  expect_vec(s.shape.max, 0.4, 0.1, 0.05);
}

TEST(SceneOverrides, TimeStepAutoAndFixed) {
  EXPECT_FALSE(read_scene_text(full_3d, "s.toml", {"time.dt=auto"}).time.dt.has_value());
  EXPECT_FALSE(read_scene_text(full_3d, "s.toml", {"time.dt=\"auto\""}).time.dt.has_value());
  const Scene fixed = read_scene_text(minimal_2d, "s.toml", {"time.dt=2.5e-7"});
  ASSERT_TRUE(fixed.time.dt.has_value());
  EXPECT_DOUBLE_EQ(*fixed.time.dt, 2.5e-7);
}

TEST(SceneOverrides, WholeGroupFromTheCommandLine) {
  const Scene s = read_scene_text(
      minimal_2d, "s.toml",
      {"groups.tip.region={ type = \"disc\", center = [1.0, 0.25], radius = 0.1 }", "groups.tip.force=[0, -10]"});
  ASSERT_EQ(s.groups.size(), 1u);
  EXPECT_EQ(s.groups[0].name, "tip");
  EXPECT_EQ(s.groups[0].kind, GroupSpec::Kind::force);
  expect_vec(s.groups[0].force, 0.0, -10.0, 0.0);
}

}  // namespace
}  // namespace numfrac

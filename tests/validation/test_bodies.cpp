// Several bodies in one scene ([bodies.NAME]): each body builds as its own single-body scene would, no bond
// joins two bodies, the initial rigid motion is v0 + omega x (x - x0), and a ball thrown at a free block
// pushes it within the momentum and energy bounds of a collision while the energy ledger closes.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "support/scenes.hpp"

using namespace numfrac;
using namespace numfrac::testing;

namespace {

// A disc of radius 0.05 m (spacing 0.01 m) resting on a 0.3 m x 0.1 m block (same spacing): the ball's lowest
// site is 1.05 spacings above the block's top row, closer than the bond cutoff (1.1) but not overlapping.
// `ball_extra` and `more` add lines to the ball's table and to the scene.
std::string ball_and_block(const std::string& ball_extra = "", const std::string& more = "") {
  return "dimension = 2\n" + ice() + material_table("rock", "2600.0", "2.0e10", "0.2") + R"(
[bodies.ball]
lattice = { type = "triangular", spacing = 0.01, material = "rock" }
shape = { type = "disc", center = [0.0, 0.0], radius = 0.05 }
offset = [0.15, 0.15449588707259793]
)" + ball_extra +
         R"(
[bodies.block]
lattice = { type = "triangular", spacing = 0.01, material = "ice" }
shape = { type = "box", min = [0.0, 0.0], max = [0.3, 0.1] }
)" + more +
         auto_steps(10) + no_snapshots();
}

// The same body as a single-body scene: its lattice, shape (translated) and material.
std::string single(const std::string& lattice, const std::string& shape) {
  return "dimension = 2\n" + ice() + material_table("rock", "2600.0", "2.0e10", "0.2") + "[lattice]\n" + lattice +
         "\n[geometry]\nshape = " + shape + "\n" + auto_steps(10) + no_snapshots();
}

}  // namespace

// The ball and the block hold the particles of their single-body scenes, at the same positions, with their
// bonds; global ids run 0 .. N-1, body after body (alphabetical: ball first); no bond joins the two, although
// pairs of them are within the cutoff.
TEST(Bodies, TwoBodiesBuildTheirOwnParticlesAndNoBondCrossesThem) {
  const Scene scene = read_scene_text(ball_and_block(), "bodies.toml");
  const Body<2> body = build_body<2>(scene);
  const Scene ball_scene =
      read_scene_text(single("type = \"triangular\"\nspacing = 0.01\nmaterial = \"rock\"",
                             "{ type = \"disc\", center = [0.15, 0.15449588707259793], radius = 0.05 }"),
                      "ball.toml");
  const Scene block_scene = read_scene_text(single("type = \"triangular\"\nspacing = 0.01\nmaterial = \"ice\"",
                                                   "{ type = \"box\", min = [0.0, 0.0], max = [0.3, 0.1] }"),
                                            "block.toml");
  const Body<2> ball = build_body<2>(ball_scene);
  const Body<2> block = build_body<2>(block_scene);
  const std::size_t n_ball = ball.particles.n_owned, n_block = block.particles.n_owned;
  ASSERT_EQ(body.bodies.size(), 2u);
  EXPECT_EQ(body.particles.n_owned, n_ball + n_block);
  EXPECT_EQ(body.bonds.size(), ball.bonds.size() + block.bonds.size());
  EXPECT_EQ(body.bodies[0].name, "ball");
  EXPECT_EQ(body.bodies[0].particles, n_ball);
  EXPECT_EQ(body.bodies[1].particles, n_block);
  EXPECT_EQ(body.bodies[1].bonds, block.bonds.size());
  for (std::size_t a = 0; a < body.particles.n_owned; ++a) {
    EXPECT_EQ(body.particles.global_id[a], static_cast<std::int64_t>(a));
    const Particles<2>& from = a < n_ball ? ball.particles : block.particles;
    const std::size_t q = a < n_ball ? a : a - n_ball;
    EXPECT_EQ(body.particles.position[a][0], from.position[q][0]);
    EXPECT_EQ(body.particles.position[a][1], from.position[q][1]);
    EXPECT_EQ(body.particles.mass[a], from.mass[q]);
    EXPECT_EQ(body.particles.material[a], a < n_ball ? 1 : 0);
  }
  std::size_t crossing = 0, close_across = 0;
  for (std::size_t k = 0; k < body.bonds.size(); ++k)
    crossing +=
        (static_cast<std::size_t>(body.bonds.i[k]) < n_ball) != (static_cast<std::size_t>(body.bonds.j[k]) < n_ball);
  for (std::size_t a = 0; a < n_ball; ++a)
    for (std::size_t b = n_ball; b < body.particles.n_owned; ++b)
      close_across += norm(body.particles.position[b] - body.particles.position[a]) < 1.1 * 0.01;
  EXPECT_EQ(crossing, 0u);
  EXPECT_GT(close_across, 0u);  // the rule alone would have bonded these
  // Each body's bonds have its own types, calibrated with its material.
  EXPECT_EQ(body.bond_types[0].name, "ball/default");
  EXPECT_EQ(body.bond_types[1].name, "block/default");
  EXPECT_EQ(body.bond_types[0].beam.k_n, ball.bond_types[0].beam.k_n);
  EXPECT_EQ(body.bond_types[1].beam.k_n, block.bond_types[0].beam.k_n);
}

// v = v0 + omega x (x - x0) with x0 the centre of mass, and each particle's own angular velocity omega (2D),
// or about a given point (3D).
TEST(Bodies, InitialRigidMotionIsTranslationPlusRotation) {
  const Scene scene =
      read_scene_text(ball_and_block("velocity = [1.0, -2.0]\nangular_velocity = 30.0\n"), "bodies.toml");
  const Body<2> body = build_body<2>(scene);
  const Particles<2>& p = body.particles;
  const std::size_t n_ball = body.bodies[0].particles;
  Vec<2> centre{};
  double mass = 0.0;
  for (std::size_t a = 0; a < n_ball; ++a) {
    centre += p.mass[a] * p.position[a];
    mass += p.mass[a];
  }
  centre = (1.0 / mass) * centre;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    const bool in_ball = a < n_ball;
    const Vec<2> r = p.position[a] - centre;
    EXPECT_NEAR(p.velocity[a][0], in_ball ? 1.0 - 30.0 * r[1] : 0.0, 1e-12);
    EXPECT_NEAR(p.velocity[a][1], in_ball ? -2.0 + 30.0 * r[0] : 0.0, 1e-12);
    EXPECT_EQ(p.angular_velocity[a], in_ball ? 30.0 : 0.0);
  }

  const std::string three = "dimension = 3\n" + rock() + R"(
[bodies.ball]
lattice = { type = "fcc", spacing = 0.01 }
shape = { type = "sphere", center = [0.0, 0.0, 0.0], radius = 0.03 }
velocity = [0.0, 0.0, -1.0]
angular_velocity = [0.0, 5.0, 10.0]
rotation_center = [0.01, 0.0, 0.0]
)" + auto_steps(10) + no_snapshots();
  const Body<3> ball = build_body<3>(read_scene_text(three, "ball.toml"));
  for (std::size_t a = 0; a < ball.particles.n_owned; ++a) {
    const Vec3 r = ball.particles.position[a] - Vec3{{0.01, 0.0, 0.0}};
    const Vec3 expected{{5.0 * r[2] - 10.0 * r[1], 10.0 * r[0], -1.0 - 5.0 * r[0]}};
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(ball.particles.velocity[a][c], expected[c], 1e-12);
    EXPECT_EQ(ball.particles.angular_velocity[a][1], 5.0);
  }
}

// A group's region may span both bodies; groups.NAME.body keeps one body's particles.
TEST(Bodies, GroupsSelectRegionsOverBodiesOrOneBody) {
  const std::string groups = R"(
[groups.all]
region = { type = "box", min = [-1.0, -1.0], max = [1.0, 1.0] }
fixed = true
[groups.ballonly]
region = { type = "box", min = [-1.0, -1.0], max = [1.0, 1.0] }
body = "ball"
force = [0.0, -1.0]
)";
  const Scene scene = read_scene_text(ball_and_block("", groups), "bodies.toml");
  const Body<2> body = build_body<2>(scene);
  EXPECT_EQ(body.group_size[0], body.particles.n_owned);
  EXPECT_EQ(body.group_size[1], body.bodies[0].particles);
  for (std::size_t a = 0; a < body.particles.n_owned; ++a)
    EXPECT_EQ(body.group_sets.contains(body.particles.group_set[a], 1), a < body.bodies[0].particles);
}

// A rock disc thrown at 4 m/s onto a free ice block (no gravity, no walls): the block is pushed, momentum is
// conserved to round-off, the block's speed after separation lies between the perfectly plastic and the
// elastic bounds m1 v / (m1 + m2) and 2 m1 v / (m1 + m2), and the ledger closes within 1e-5 at every step
// (the contact tests' tolerance).
TEST(Bodies, BallThrownAtABlockPushesItAndTheLedgerCloses) {
  const std::string contacts = "[contacts]\nrestitution = 0.5\nfriction = 0.3\n";
  std::string text = ball_and_block("velocity = [0.0, -4.0]\nangular_velocity = 10.0\n", contacts);
  text.replace(text.find("0.15449588707259793"), 19, "0.16149588707259793");  // a 7 mm gap
  TestRun<2> run(text);
  run.sim.set_dt(0.5 * run.sim.step_bound(true).lanczos);
  const Particles<2>& p = run.sim.particles();
  const std::size_t n_ball = run.sim.body().bodies[0].particles;
  auto momentum_y = [&](std::size_t from, std::size_t to) {
    double m = 0.0;
    for (std::size_t a = from; a < to; ++a) m += p.mass[a] * p.velocity[a][1];
    return m;
  };
  const double m_ball = run.sim.body().bodies[0].mass, m_block = run.sim.body().bodies[1].mass;
  const double p0 = momentum_y(0, p.n_owned);
  double worst = 0.0;
  int touching_steps = 0, steps = 0;
  bool started = false;
  for (; steps < 40000; ++steps) {
    run.sim.step(true);
    worst = std::max(worst, std::fabs(run.sim.ledger().relative_imbalance()));
    if (run.sim.contacts_touching() > 0) {
      started = true;
      ++touching_steps;
    } else if (started) {
      break;
    }
  }
  ASSERT_TRUE(started);
  ASSERT_EQ(run.sim.contacts_touching(), 0u) << "still touching after " << steps << " steps";
  const double v_block = momentum_y(n_ball, p.n_owned) / m_block;
  const double plastic = -m_ball * 4.0 / (m_ball + m_block), elastic = 2.0 * plastic;
  std::printf(
      "ball on block: %d steps (%d touching), block v = %.4f m/s (bounds %.4f, %.4f), momentum drift %.2e, "
      "ledger %.2e\n",
      steps, touching_steps, v_block, plastic, elastic, std::fabs(momentum_y(0, p.n_owned) - p0) / std::fabs(p0),
      worst);
  EXPECT_LT(v_block, plastic);  // moving down, faster than a perfectly plastic impact leaves it
  EXPECT_GT(v_block, elastic);
  EXPECT_NEAR(momentum_y(0, p.n_owned), p0, 1e-12 * std::fabs(p0));
  EXPECT_LT(worst, 1e-5);
}

// Bad input: each message names the key and the bodies.
TEST(Bodies, BadBodiesAreInputErrorsNamingTheBody) {
  auto error_of = [](const std::string& text) {
    try {
      build_body<2>(read_scene_text(text, "bodies.toml"));
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  auto expect_error = [&](const std::string& text, const std::string& part) {
    const std::string message = error_of(text);
    EXPECT_NE(message.find(part), std::string::npos) << message;
  };
  std::string inside = ball_and_block();
  inside.replace(inside.find("0.15449588707259793"), 19, "0.05");
  expect_error(inside, "bodies.toml: key 'bodies.block': overlaps body 'ball' at the start: particles ");
  expect_error(ball_and_block("colour = \"red\"\n"), "bodies.toml:15: key 'bodies.ball.colour': unknown key");
  std::string empty = ball_and_block();
  empty.replace(empty.find("radius = 0.05"), 13, "radius = 0.001");
  empty.replace(empty.find("center = [0.0, 0.0]"), 19, "center = [0.003, 0.003]");
  expect_error(empty, "bodies.toml: key 'bodies.ball.shape': the shape holds no lattice site");
  expect_error(ball_and_block("", "[lattice]\ntype = \"triangular\"\nspacing = 0.01\n"),
               "key 'lattice': a scene with [bodies.NAME] tables gives each body its own lattice or packing");
  expect_error(ball_and_block("", "[geometry]\nraster = { surface = \"s.tif\", bed = \"b.tif\" }\n"),
               "key 'geometry.raster': a raster geometry builds the scene's one body; [bodies.NAME] take box, "
               "sphere or cylinder shapes only");
  expect_error(ball_and_block("",
                              "[groups.g]\nregion = { type = \"disc\", center = [0.0, 0.0], radius = 9.0 }\n"
                              "body = \"bal\"\nfixed = true\n"),
               "key 'groups.g.body': no body named \"bal\" (there are: \"ball\", \"block\")");
  expect_error(ball_and_block("",
                              "[groups.g]\nregion = { type = \"box\", min = [0.0, 0.0], max = [0.3, 0.1] }\n"
                              "body = \"ball\"\nfixed = true\n"),
               "key 'groups.g.region': the region selects no particle of body 'ball'");
  std::string thick = ball_and_block();
  thick.replace(thick.find("material = \"ice\""), 16, "material = \"ice\", thickness = 0.02");
  expect_error(thick, "key 'bodies.block.lattice.thickness': every 2D body must have the same thickness");
  expect_error(plate_2d(false) +
                   "[groups.g]\nregion = { type = \"disc\", center = [0.0, 0.0], radius = 9.0 }\n"
                   "body = \"ball\"\nfixed = true\n",
               "key 'groups.g.body': applies to scenes with [bodies.NAME] tables");
}

// Per-component control of groups and initial rigid motion (docs/models/controls.md, docs/validation.md):
//  - roll-up: a 2D Euler-Bernoulli chain under a pure end moment M = phi EI / L bends into a circular arc,
//    its tip at ((L/phi) sin phi, (L/phi)(1 - cos phi)), and closes to a full circle at M = 2 pi EI / L;
//  - a force-controlled component holds its force at steady state while the other follows its displacement;
//    a displacement table is followed at its knots;
//  - a free 3D disc started in rigid rotation keeps its angular momentum, and its strain energy is the
//    centrifugal stretch's (the plane-stress rotating disc, exact in 3D at nu = 0) and does not grow.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "support/scenes.hpp"

using namespace numfrac;
using namespace numfrac::testing;

namespace {

// ---------------------------------------------------------------------------------------------------------
// Roll-up of a chain under a pure end moment.

constexpr double kSpacing = 0.01;  // m
constexpr int kChain = 10;         // particles; particle 0 is clamped, the tip is the last
constexpr double kSectionSize = 1.0;

// The chain with the moment ramped from 0 to `moment` over `ramp` s and then held; damping g (1/s).
std::string roll_up_scene(double moment, double ramp, double damping) {
  const double h = kSpacing, length = (kChain - 1) * h;
  return "dimension = 2\n[materials.steel]\ndensity = 7800.0\nyoung = 2.0e11\npoisson = 0.2\ndamping = " +
         toml_number(damping) + "\n" + lattice_table("triangular", toml_number(h)) +
         box_geometry("0.0, 0.0", toml_number(length + 0.3 * h) + ", " + toml_number(0.3 * h)) +
         "[bonding]\nlaw = \"euler_bernoulli\"\nsection_size = " + toml_number(kSectionSize) +
         "\n[time]\ndt = \"auto\"\nsteps = 1\n[output]\nsnapshots = false\n" +
         fixed_group("clamp", toml_number(-h) + ", " + toml_number(-h), toml_number(0.3 * h) + ", " + toml_number(h)) +
         "[groups.tip]\nregion = { type = \"box\", min = [" + toml_number(length - 0.3 * h) + ", " + toml_number(-h) +
         "], max = [" + toml_number(length + h) + ", " + toml_number(h) +
         "] }\nrz = { moment = { type = \"ramp\", to = " + toml_number(moment) + ", end = " + toml_number(ramp) +
         " } }\n";
}

struct RollUp {
  double tip_x = 0, tip_y = 0, tip_rotation = 0;  // relative to the clamped particle
  double EI = 0, length = 0;
};

RollUp roll_up(double phi) {
  // E_b I of the calibrated beams (circular section of kSectionSize particle radii).
  TestRun<2> probe(roll_up_scene(0.0, 1.0, 0.0));
  const double r = probe.sim.body().calibration.at(0).section_size * 0.5 * kSpacing;
  RollUp out;
  out.EI = probe.sim.body().calibration.at(0).beam_young * M_PI * r * r * r * r / 4.0;
  out.length = (kChain - 1) * kSpacing;
  // First cantilever frequency of the chain (beta_1 L)^2 sqrt(EI / (mu L^4)); damping 2 omega_1 critically
  // damps it, the moment rises over 20 / omega_1 and is then held for 20 / omega_1.
  const double mu = probe.sim.particles().mass[0] / kSpacing;
  const double omega = 1.8751 * 1.8751 * std::sqrt(out.EI / (mu * std::pow(out.length, 4)));
  const double ramp = 20.0 / omega;
  TestRun<2> run(roll_up_scene(phi * out.EI / out.length, ramp, 2.0 * omega));
  run.sim.set_dt(0.5 * run.sim.step_bound(true).lanczos);
  const long steps = static_cast<long>(std::ceil(2.0 * ramp / run.sim.dt()));
  for (long n = 0; n < steps; ++n) run.sim.step(false);
  const Particles<2>& p = run.sim.particles();
  const std::size_t tip = p.n_owned - 1;
  out.tip_x = p.position[tip][0] - p.position[0][0];
  out.tip_y = p.position[tip][1] - p.position[0][1];
  out.tip_rotation = p.orientation[tip];
  std::printf("roll-up phi = %.4f: %ld steps, tip (%.6f, %.6f) L, rotation %.6f rad\n", phi, steps,
              out.tip_x / out.length, out.tip_y / out.length, out.tip_rotation);
  return out;
}

// The chain is a polygon of n = N - 1 chords of length h, turning by delta = phi / n at each node, each chord
// along the mean of its ends' rotations (a constant moment bends an element symmetrically): its tip lies at
// h sin(phi/2) / sin(delta/2) along the angle phi/2, farther than the arc's 2 (L/phi) sin(phi/2) by the factor
// (delta/2) / sin(delta/2) = 1 + delta^2/24 + ... (the polygon error).
TEST(RollUp, PureEndMomentBendsTheChainIntoAnArc) {
  for (const double phi : {M_PI / 2.0, M_PI}) {
    const RollUp r = roll_up(phi);
    const double L = r.length, n = kChain - 1, delta = phi / n;
    const double arc_x = L / phi * std::sin(phi), arc_y = L / phi * (1.0 - std::cos(phi));
    const double polygon = (0.5 * delta) / std::sin(0.5 * delta);
    const double error = std::hypot(r.tip_x - arc_x, r.tip_y - arc_y) / L;
    const double polygon_error = (polygon - 1.0) * std::hypot(arc_x, arc_y) / L;
    std::printf("  arc tip (%.6f, %.6f) L: distance %.3e L, polygon error %.3e L; against the polygon %.3e L\n",
                arc_x / L, arc_y / L, error, polygon_error,
                std::hypot(r.tip_x - polygon * arc_x, r.tip_y - polygon * arc_y) / L);
    EXPECT_NEAR(r.tip_rotation, phi, 1e-6 * phi);
    EXPECT_LT(error, 1.05 * polygon_error + 1e-6);
    EXPECT_LT(std::hypot(r.tip_x - polygon * arc_x, r.tip_y - polygon * arc_y) / L, 1e-6);
  }
}

TEST(RollUp, ClosesToAFullCircleAtTwoPiEIOverL) {
  const RollUp r = roll_up(2.0 * M_PI);
  EXPECT_NEAR(r.tip_rotation, 2.0 * M_PI, 1e-6);
  EXPECT_LT(std::hypot(r.tip_x, r.tip_y) / r.length, 1e-6);
}

// ---------------------------------------------------------------------------------------------------------
// A platen: force-controlled in y, displacement-controlled in x.

std::string platen_scene(const std::string& x_control, double damping) {
  return "\ndimension = 2\n" + ice("1.0e9", "0.2", "damping = " + toml_number(damping) + "\n") +
         lattice_table("triangular", "0.1") + box_geometry("0.0, 0.0", "1.2, 0.7") +
         "[time]\ndt = 1.0e-6\nsteps = 1\n" + no_snapshots() + fixed_group("base", "-1.0, -1.0", "2.0, 0.001") +
         "[groups.platen]\nregion = { type = \"box\", min = [-1.0, 0.6], max = [2.0, 1.0] }\ny = { force = -2.0e5 "
         "}\nx = " +
         x_control + "\n";
}

TEST(ComponentControl, ForceHeldAtSteadyStateWhileTheOtherComponentFollowsItsDisplacement) {
  TestRun<2> probe(platen_scene("{ displacement = 0.0 }", 0.0));
  const double dt = 0.5 * probe.sim.step_bound(true).lanczos;
  // Damping at about twice the lowest frequency of the clamped plate (~1.2 krad/s for E = 1 GPa, 1 m).
  const double damping = 3000.0, ramp = 2e-3, u = 1e-4;
  TestRun<2> run(platen_scene(
      "{ displacement = { type = \"ramp\", to = " + toml_number(u) + ", end = " + toml_number(ramp) + " } }", damping));
  run.sim.set_dt(dt);
  const long steps = static_cast<long>(std::ceil(0.05 / dt));
  for (long n = 0; n < steps; ++n) run.sim.step(false);
  const auto* state = run.sim.boundaries().controlled_state("platen");
  ASSERT_NE(state, nullptr);
  const double held = state->member_force[1];  // the bonds' pull on the platen balances the -2e5 N applied
  std::printf("platen after %ld steps: member force (%.9g, %.9g) N against 2e5 N\n", steps, state->member_force[0],
              held);
  EXPECT_LT(std::fabs(held - 2.0e5) / 2.0e5, 1e-6);
  const Particles<2>& p = run.sim.particles();
  double worst = 0.0;
  for (std::size_t a = 0; a < p.n_owned; ++a)
    if (p.initial_position[a][1] > 0.6)
      worst = std::max(worst, std::fabs(p.position[a][0] - p.initial_position[a][0] - u));
  EXPECT_LT(worst, 1e-15);
}

TEST(ComponentControl, ADisplacementTableIsFollowedAtItsKnots) {
  const double dt = 1e-6;
  const std::string table = "{ displacement = { type = \"table\", points = [[0.0, 0.0], [" + toml_number(100 * dt) +
                            ", 2.0e-5], [" + toml_number(250 * dt) + ", -1.0e-5], [" + toml_number(400 * dt) +
                            ", 0.5e-5]] } }";
  TestRun<2> run(platen_scene(table, 100.0));
  run.sim.set_dt(dt);
  const Particles<2>& p = run.sim.particles();
  const std::pair<long, double> knots[] = {{100, 2.0e-5}, {250, -1.0e-5}, {400, 0.5e-5}};
  long done = 0;
  for (const auto& [step, value] : knots) {
    for (; done < step; ++done) run.sim.step(false);
    double worst = 0.0;
    for (std::size_t a = 0; a < p.n_owned; ++a)
      if (p.initial_position[a][1] > 0.6)
        worst = std::max(worst, std::fabs(p.position[a][0] - p.initial_position[a][0] - value));
    EXPECT_LT(worst, 1e-15) << "at step " << step;
  }
}

// The same table from a CSV file (t, value per line; a header) is followed at its knots as well; a file whose
// times do not increase is refused naming the file, its line and the key.
TEST(ComponentControl, ADisplacementTableFromAFileIsFollowedAndABadOneRefused) {
  const double dt = 1e-6;
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("numfrac_table_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string good = (dir / "good.csv").string(), bad = (dir / "bad.csv").string();
  std::ofstream(good) << "t,ux\n0.0,0.0\n"
                      << toml_number(100 * dt) << ",2.0e-5\n# a comment\n"
                      << toml_number(250 * dt) << ",-1.0e-5\n";
  std::ofstream(bad) << "t,ux\n0.0,0.0\n2.0e-4,1.0e-5\n1.0e-4,2.0e-5\n";
  TestRun<2> run(platen_scene("{ displacement = { type = \"table\", file = \"" + good + "\" } }", 100.0));
  run.sim.set_dt(dt);
  const Particles<2>& p = run.sim.particles();
  long done = 0;
  for (const auto& [step, value] : {std::pair<long, double>{100, 2.0e-5}, std::pair<long, double>{250, -1.0e-5}}) {
    for (; done < step; ++done) run.sim.step(false);
    double worst = 0.0;
    for (std::size_t a = 0; a < p.n_owned; ++a)
      if (p.initial_position[a][1] > 0.6)
        worst = std::max(worst, std::fabs(p.position[a][0] - p.initial_position[a][0] - value));
    EXPECT_LT(worst, 1e-15) << "at step " << step;
  }
  std::string message;
  try {
    read_scene_text(platen_scene("{ displacement = { type = \"table\", file = \"" + bad + "\" } }", 100.0),
                    "platen.toml");
  } catch (const InputError& e) {
    message = e.what();
  }
  EXPECT_NE(message.find(bad + ":4: the times must increase strictly"), std::string::npos) << message;
  std::filesystem::remove_all(dir);
}

// ---------------------------------------------------------------------------------------------------------
// A symmetry (roller) plane: a free plate with a roller at x = 0, pulled along x at its right edge and falling
// under gravity. The roller's particles keep x and their rotation exactly, and the plane takes no tangential
// force: the plate's mean y displacement is the leapfrog free fall g dt^2 n (n + 1) / 2, to round-off, while
// the pull contracts the roller column (Poisson), so its particles slide along y by different amounts.
TEST(SymmetryPlane, HoldsTheNormalAndTheRotationAndLeavesTheTangentFree) {
  const std::string extra =
      "[groups.mirror]\nregion = { type = \"box\", min = [-1.0, -1.0], max = [0.001, 2.0] }\nsymmetry = \"x\"\n"
      "[groups.pull]\nregion = { type = \"box\", min = [1.15, -1.0], max = [2.0, 2.0] }\nx = { force = 2.0e5 }\n";
  TestRun<2> run(plate_2d(false, 0.0, 0.2, extra), {"gravity=[0.0, -9.81]"});
  const double dt = 0.5 * run.sim.step_bound(true).lanczos;
  run.sim.set_dt(dt);
  const int steps = 400;
  for (int n = 0; n < steps; ++n) run.sim.step(false);
  const Particles<2>& p = run.sim.particles();
  double mean_dy = 0.0, worst_x = 0.0, worst_rotation = 0.0, roller_low = 1e9, roller_high = -1e9;
  std::size_t rollers = 0;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    const double dy = p.position[a][1] - p.initial_position[a][1];
    mean_dy += dy / static_cast<double>(p.n_owned);
    if (p.initial_position[a][0] > 0.001) continue;
    ++rollers;
    worst_x = std::max(worst_x, std::fabs(p.position[a][0] - p.initial_position[a][0]));
    worst_rotation = std::max(worst_rotation, std::fabs(p.orientation[a]));
    roller_low = std::min(roller_low, dy);
    roller_high = std::max(roller_high, dy);
  }
  const double fall = -9.81 * dt * dt * steps * (steps + 1) / 2.0;
  std::printf(
      "symmetry plane: %zu rollers, |dx| <= %.3g m, |rz| <= %.3g rad; mean dy %.12g m (free fall %.12g m); "
      "roller dy from %.4g to %.4g m\n",
      rollers, worst_x, worst_rotation, mean_dy, fall, roller_low, roller_high);
  ASSERT_GE(rollers, 3u);
  EXPECT_EQ(worst_x, 0.0);
  EXPECT_EQ(worst_rotation, 0.0);
  EXPECT_NEAR(mean_dy, fall, 1e-9 * std::fabs(fall));
  EXPECT_GT(roller_high - roller_low, 1e-3 * std::fabs(fall));  // the column deforms: the rollers slide apart
}

// ---------------------------------------------------------------------------------------------------------
// Rigid spin of a free 3D disc.

// A free 3D FCC disc (rock with nu = 0, where the FCC lattice is isotropic and its calibration gives E back
// exactly; radius 0.1 m, spacing d = 0.01 m, 4 (001) layers: 1248 particles) started in rigid rotation about
// its axis z at omega = 100 rad/s, undamped, 10000 steps at half the critical step (about 44 periods of its
// breathing mode). With nu = 0 the plane-stress solution of the spinning disc (Timoshenko & Goodier),
// u_r = rho omega^2 r (3 b^2 - r^2) / (8 E), u_z = 0, is an exact 3D solution at any thickness h: it has no
// strain along z and no shear, so the flat faces are traction-free. Its strain energy is
//   U_s = pi h rho^2 omega^4 7 b^6 / (96 E)
// (the 2D test's formula at nu = 0), with b from the lattice's area per (001) layer, N d^2 / n = pi b^2, and
// h = n d / sqrt(2) for n layers. The lattice's flat faces: each face layer lacks the bonds to the layer beyond,
// and at alpha = 1 (k_s = k_n) a layer's in-plane stiffness comes half from its own bonds and half from those
// to its two neighbouring layers (the 4 in-layer and 8 out-of-layer neighbours each give sum n_x^2 = 2), so
// the disc's in-plane stiffness is that of n - 1/2 layers while its mass is n layers': the expected mean is
// 1.5 U_s n / (n - 1/2) (started unstretched, each mode oscillates about the stretched state: the time mean is
// 1.5 times its energy). Measured: 1.018 x that at 4 layers (1.164 x 1.5 U_s; the face factor is 8/7 = 1.143),
// the rim's boundary layer O(d / b) as in the 2D disc (1.019); asserted to 3 %. Half or twice omega^2 would
// give a quarter or four times the energy. The angular momentum is kept to round-off and the energy does not
// grow.
TEST(RigidSpin, AngularMomentumKeptAndStrainEnergyAtTheCentrifugalStretch) {
  const double omega = 100.0, density = 2500.0, young = 3.0e9, spacing = 0.01;
  const int layers = 4;
  const double layer = spacing / std::sqrt(2.0), thickness = layers * layer;
  // The lattice's layers lie at z = -0.1 m + k d / sqrt(2) (from the shape's bounding box): an axis n layer
  // spacings long holds n of them (asserted below).
  const std::string scene = "\ndimension = 3\n" + material_table("rock", "2500.0", "3.0e9", "0.0") +
                            lattice_table("fcc", toml_number(spacing)) +
                            "[geometry]\nshape = { type = \"cylinder\", from = [0.0, 0.0, 0.0], to = [0.0, 0.0, " +
                            toml_number(thickness) + "], radius = 0.1 }\n" + auto_steps(1) + no_snapshots() +
                            "[groups.spin]\nregion = { type = \"box\", min = [-1.0, -1.0, -1.0], max = [1.0, 1.0, "
                            "1.0] }\ninitial_velocity = [0.0, 0.0, 0.0]\ninitial_angular_velocity = [0.0, 0.0, " +
                            toml_number(omega) + "]\n";
  TestRun<3> run(scene);
  run.sim.set_dt(0.5 * run.sim.step_bound(true).lanczos);
  const Particles<3>& p = run.sim.particles();
  double z_low = 1e9, z_high = -1e9;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    z_low = std::min(z_low, p.position[a][2]);
    z_high = std::max(z_high, p.position[a][2]);
  }
  ASSERT_NEAR((z_high - z_low) / layer, layers - 1.0, 1e-9);
  auto angular_momentum = [&] {
    Vec3 l{};
    for (std::size_t a = 0; a < p.n_owned; ++a)
      l += p.mass[a] * cross(p.position[a], p.velocity[a]) + p.inertia[a] * p.angular_velocity[a];
    return l;
  };
  const double b = std::sqrt(static_cast<double>(p.n_owned) / layers * spacing * spacing / M_PI);
  const double static_energy =
      M_PI * thickness * density * density * std::pow(omega, 4) * 7.0 * std::pow(b, 6) / (96.0 * young);
  const double faces = layers / (layers - 0.5);
  run.sim.step(true);
  const Vec3 l0 = angular_momentum();
  const long steps = 10000;
  double first = 0.0, second = 0.0, drift = 0.0;
  for (long n = 1; n <= steps; ++n) {
    run.sim.step(true);
    (n <= steps / 2 ? first : second) += run.sim.ledger().elastic / (steps / 2);
    if (n % 10 == 0) drift = std::max(drift, norm(angular_momentum() - l0) / norm(l0));
  }
  const double mean = 0.5 * (first + second);
  std::printf(
      "spinning 3D disc: %zu particles, %d layers, b = %.6g m, L drift %.2e, mean U %.5e J (halves %.5e, %.5e) = "
      "%.4f x 1.5 U_s (%.5e J) = %.4f x 1.5 U_s n / (n - 1/2)\n",
      p.n_owned, layers, b, drift, mean, first, second, mean / (1.5 * static_energy), 1.5 * static_energy,
      mean / (1.5 * static_energy * faces));
  EXPECT_LT(drift, 1e-12);
  EXPECT_NEAR(mean / (1.5 * static_energy * faces), 1.0, 0.03);
  EXPECT_NEAR(second / first, 1.0, 0.01);  // it does not grow
  EXPECT_LT(run.sim.ledger().relative_imbalance(), 1e-6);
}

// A free 2D disc (rock, radius b = 0.1 m, spacing 0.01 m: 362 discs) started in rigid rotation at omega = 100
// rad/s, undamped, 10000 steps at half the critical step (about 125 periods of its breathing mode). The plane-stress
// solution of a spinning disc (Timoshenko & Goodier, rotating discs): u(r) = (1 - nu) rho omega^2 r ((3 + nu) b^2 -
// (1 + nu) r^2) / (8 E), whose strain energy, half the work of the centrifugal load rho omega^2 r on it, is
//   U_s = pi t rho^2 omega^4 (1 - nu) (7 + nu) b^6 / (96 E),
// with E, nu the triangular lattice's own (its calibration's: isotropic, plane stress) and b the radius of the
// lattice's area, N (sqrt(3)/2) d^2 = pi b^2. Started unstretched, each mode of the linear problem oscillates
// about its stretched state, U = sum_k U_k (1 - cos w_k t)^2, whose time mean is 1.5 U_s (Coriolis and
// centrifugal-stiffness terms are of order (omega / w)^2 ~ 2e-5 here). Measured 1.019 x 1.5 U_s at d = 0.01 m
// and 1.008 at d = 0.005 m (the lattice's boundary layer, O(d / b)); asserted to 3 %.
TEST(RigidSpin, SpinningDiscHasThePlaneStressCentrifugalEnergy) {
  const double omega = 100.0, density = 2500.0, young = 3.0e9, nu = 0.2, spacing = 0.01;
  const std::string scene = "dimension = 2\n" + rock() + lattice_table("triangular", toml_number(spacing)) +
                            "[geometry]\nshape = { type = \"disc\", center = [0.0, 0.0], radius = 0.1 }\n" +
                            auto_steps(1) + no_snapshots() +
                            "[groups.spin]\nregion = { type = \"box\", min = [-1.0, -1.0], max = [1.0, 1.0] }\n"
                            "initial_velocity = [0.0, 0.0]\ninitial_angular_velocity = " +
                            toml_number(omega) + "\n";
  TestRun<2> run(scene);
  run.sim.set_dt(0.5 * run.sim.step_bound(true).lanczos);
  const Particles<2>& p = run.sim.particles();
  const double t = run.scene.lattice.thickness;
  const double b = std::sqrt(static_cast<double>(p.n_owned) * std::sqrt(3.0) / 2.0 * spacing * spacing / M_PI);
  const double static_energy =
      M_PI * t * density * density * std::pow(omega, 4) * (1.0 - nu) * (7.0 + nu) * std::pow(b, 6) / (96.0 * young);
  const long steps = 10000;
  double first = 0.0, second = 0.0;
  for (long n = 0; n < steps; ++n) {
    run.sim.step(true);
    (n < steps / 2 ? first : second) += run.sim.ledger().elastic / (steps / 2);
  }
  const double mean = 0.5 * (first + second);
  std::printf("spinning disc: %zu discs, b = %.6g m, mean U %.5e J (halves %.5e, %.5e) = %.4f x 1.5 U_s (%.5e J)\n",
              p.n_owned, b, mean, first, second, mean / (1.5 * static_energy), 1.5 * static_energy);
  EXPECT_NEAR(mean / (1.5 * static_energy), 1.0, 0.03);
  EXPECT_NEAR(second / first, 1.0, 0.01);  // it does not grow
  EXPECT_LT(run.sim.ledger().relative_imbalance(), 1e-6);
}

}  // namespace

namespace {

// A component controlled twice: one clear message naming the key or both groups.
void expect_input_error(const std::string& extra, const std::string& words) {
  const std::string text = plate_2d(false, 0.0, 0.2, extra);
  try {
    TestRun<2> run(text);
    ADD_FAILURE() << "accepted: " << extra;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
  }
}

TEST(ComponentControl, AComponentControlledTwiceIsAnError) {
  const std::string region = "region = { type = \"box\", min = [-1.0, -1.0], max = [0.05, 2.0] }\n";
  expect_input_error("[groups.a]\n" + region + "fixed = true\nx = \"fixed\"\n", "component controlled twice");
  expect_input_error("[groups.a]\n" + region + "symmetry = \"x\"\nx = { velocity = 1.0 }\n",
                     "component controlled twice");
  expect_input_error("[groups.a]\n" + region + "x = { velocity = 1.0 }\n[groups.b]\n" + region + "x = \"fixed\"\n",
                     "groups 'a' and 'b' both control component x");
  expect_input_error("[groups.a]\n" + region + "x = { velocity = 1.0 }\n[groups.b]\n" + region + "fixed = true\n",
                     "both control");
  // Different components of a shared particle are fine (a corner of two symmetry planes).
  EXPECT_NO_THROW(TestRun<2>(
      plate_2d(false, 0.0, 0.2,
               "[groups.a]\n" + region + "x = \"fixed\"\n[groups.b]\n" + region + "y = { displacement = 1e-6 }\n")));
}

}  // namespace

// ---------------------------------------------------------------------------------------------------------
// No fixed limit on the number of groups: 100 force groups (thin slabs) and one over the whole strip, so each
// slab particle is in two. After one step from rest, with no bond stretched and no damping, m v(dt/2) / dt of
// each particle is its applied load: each slab's sum gives back its force plus its members' share of the
// whole-strip force, and the strip's sum the sum of all the forces.
TEST(ManyGroups, AHundredForceGroupsEachApplyTheirForce) {
  constexpr int slabs = 100;
  const Scene scene = read_scene_text(force_slabs_scene(slabs), "slabs.toml");
  ASSERT_EQ(scene.groups.size(), static_cast<std::size_t>(slabs + 1));
  Simulation<2> sim(scene, build_body<2>(scene));
  sim.set_dt(0.5 * sim.step_bound(true).lanczos);
  const double dt = sim.dt();
  sim.step(true);
  const Particles<2>& p = sim.particles();
  std::vector<Vec<2>> slab(slabs);
  std::vector<int> members(slabs, 0);
  Vec<2> total{};
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    const Vec<2> load = (p.mass[a] / dt) * p.velocity[a];
    total += load;
    const double x = p.initial_position[a][0];
    const long g = std::lround(x / 0.01);
    if (g < slabs && std::fabs(x - 0.01 * static_cast<double>(g)) < 0.0021) {
      slab[static_cast<std::size_t>(g)] += load;
      ++members[static_cast<std::size_t>(g)];
    }
  }
  const double n = static_cast<double>(p.n_owned);
  const double all[2] = {10.0, 20.0};
  double sum[2] = {all[0], all[1]};
  for (int g = 0; g < slabs; ++g) {
    ASSERT_GT(members[static_cast<std::size_t>(g)], 0) << "slab " << g;
    for (int c = 0; c < 2; ++c) {
      sum[c] += slab_force(g, c);
      const double expected = slab_force(g, c) + members[static_cast<std::size_t>(g)] * all[c] / n;
      EXPECT_NEAR(slab[static_cast<std::size_t>(g)][c], expected, 1e-12 * std::fabs(expected)) << "slab " << g;
    }
  }
  for (int c = 0; c < 2; ++c) EXPECT_NEAR(total[c], sum[c], 1e-12 * std::fabs(sum[c]));
}

// moment_frame: a free 3D rigid group (a rock cube, rotation_about the centroid) spun up about z by a moment of
// 12 N m for the first half of the run, then pushed by a moment of 3 N m about x. Space frame: the moments keep
// their axes, so the angular momentum gains (3 t2, 0, 12 t1). Body frame: they turn with the group, so dL/dt =
// R(t) M(t) with R(t) the group's rotation (measured from three of its particles, exact for a rigid motion):
// the x-moment acts along the body's turned x axis and gives the momentum a y component. Angular momenta from
// the half-step velocities: a step's offset, 1/steps of the total, well within the 1 % asserted.
namespace {
constexpr int kSpinSteps = 3000;
Vec3 rigid_cube_momentum_change(const std::string& frame, double dt, Vec3* predicted_body) {
  // The moments switch between steps 1500 and 1501 (the table is linear between its knots).
  const std::string t1 = toml_number(1500.25 * dt), t2 = toml_number(1500.75 * dt), end = toml_number(1e3);
  const std::string scene = "dimension = 3\n" + rock() + lattice_table("fcc", "0.01") +
                            box_geometry("0.0, 0.0, 0.0", "0.04, 0.04, 0.04") + auto_steps(1) + no_snapshots() +
                            "[groups.cube]\nregion = { type = \"box\", min = [-1.0, -1.0, -1.0], max = [1.0, 1.0, "
                            "1.0] }\nrx = { moment = { type = \"table\", points = [[0.0, 0.0], [" +
                            t1 + ", 0.0], [" + t2 + ", 3.0], [" + end +
                            ", 3.0]] } }\nrz = { moment = { type = \"table\", points = [[0.0, 12.0], [" + t1 +
                            ", 12.0], [" + t2 + ", 0.0], [" + end + ", 0.0]] } }\nmoment_frame = \"" + frame + "\"\n";
  TestRun<3> run(scene);
  run.sim.set_dt(dt);
  const Particles<3>& p = run.sim.particles();
  auto momentum = [&] {
    Vec3 l{};
    for (std::size_t a = 0; a < p.n_owned; ++a)
      l += p.mass[a] * cross(p.position[a], p.velocity[a]) + p.inertia[a] * p.angular_velocity[a];
    return l;
  };
  // Three particles spanning the cube, and the frame they make: e1, e2, e3.
  const std::size_t a0 = 0, a1 = p.n_owned / 2, a2 = p.n_owned - 1;
  auto frame_now = [&] {
    const Vec3 u = p.position[a1] - p.position[a0], w = p.position[a2] - p.position[a0];
    const Vec3 e1 = (1.0 / norm(u)) * u, n = cross(u, w), e3 = (1.0 / norm(n)) * n, e2 = cross(e3, e1);
    return std::array<Vec3, 3>{e1, e2, e3};
  };
  const std::array<Vec3, 3> f0 = frame_now();
  const Vec3 l0 = momentum();  // zero: the group starts at rest
  Vec3 body_sum{};
  for (int n = 0; n < kSpinSteps; ++n) {
    const Vec3 moment = n <= 1500 ? Vec3{0.0, 0.0, 12.0} : Vec3{3.0, 0.0, 0.0};
    // R = F F0^T applied to the body-frame moment: sum_k (f0_k . M) f_k.
    const std::array<Vec3, 3> f = frame_now();
    for (std::size_t k = 0; k < 3; ++k) body_sum += (dot(f0[k], moment) * dt) * f[k];
    run.sim.step(false);
  }
  if (predicted_body) *predicted_body = body_sum;
  std::printf("moment_frame %s: %zu particles, a body vector turned by %.3g rad\n", frame.c_str(), p.n_owned,
              std::acos(std::clamp(dot(frame_now()[0], f0[0]), -1.0, 1.0)));
  return momentum() - l0;
}
}  // namespace

TEST(ComponentControl, MomentFrameSpaceKeepsItsAxesAndBodyTurnsWithTheGroup) {
  const double dt = 0.5 * TestRun<3>("dimension = 3\n" + rock() + lattice_table("fcc", "0.01") +
                                     box_geometry("0.0, 0.0, 0.0", "0.04, 0.04, 0.04") + auto_steps(1) + no_snapshots())
                              .sim.step_bound(true)
                              .lanczos;
  Vec3 predicted{};
  const Vec3 space = rigid_cube_momentum_change("space", dt, nullptr);
  const Vec3 body = rigid_cube_momentum_change("body", dt, &predicted);
  const double t1 = 1501 * dt, t2 = (kSpinSteps - 1501) * dt;
  std::printf(
      "moment_frame: space dL (%.6g, %.6g, %.6g) [expected (%.6g, 0, %.6g)], body dL (%.6g, %.6g, %.6g), "
      "body predicted (%.6g, %.6g, %.6g)\n",
      space[0], space[1], space[2], 3.0 * t2, 12.0 * t1, body[0], body[1], body[2], predicted[0], predicted[1],
      predicted[2]);
  EXPECT_NEAR(space[0], 3.0 * t2, 0.01 * 3.0 * t2);
  EXPECT_NEAR(space[1], 0.0, 1e-9 * norm(space));
  EXPECT_NEAR(space[2], 12.0 * t1, 0.01 * 12.0 * t1);
  EXPECT_LT(norm(body - predicted), 0.01 * norm(predicted));
  EXPECT_GT(std::fabs(body[1]), 0.3 * 3.0 * t2);  // the turned x-moment's y component: order one
}

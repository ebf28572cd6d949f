// Fretting validations (docs/fretting.md): a rigid disc pressed on a 2D lattice flat by a controlled force
// against Hertz's line contact (Johnson, Contact Mechanics, 1985, ch. 4.2: a = sqrt(4 P R / (pi E*)),
// p0 = 2 P / (pi a) for the load P per unit thickness), and then sheared by a tangential force Q < mu P
// against Cattaneo and Mindlin's stick zone, c/a = sqrt(1 - Q / (mu P)) (Johnson 7.2); the Fretting part's cycle
// accounting; bad [fretting] input.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "run/parts/fretting.hpp"
#include "support/scenes.hpp"

using namespace numfrac;
using namespace numfrac::testing;

namespace {

// The flat: a triangular lattice (spacing h = 1 mm, thickness 1 mm), E = 1 GPa, nu = 0.25 (the 2D lattice's
// in-plane moduli: E* = E for a rigid indenter), 1000 kg/m^3, damped at g = 4e4 1/s (about its lowest mode's
// frequency, so that it comes to rest within a millisecond), on a fixed bottom row; width 2 * half_width,
// depth `depth`. A rigid disc of radius R = 0.5 m touches the top row at x = 0 and is pushed down by a force
// ramped to `load` N (per the 1 mm thickness) over 0.4 ms, then held; it has a mass of 1 g (about a thousand
// surface particles) and no friction unless `friction` says.
constexpr double kSpacing = 1.0e-3, kThickness = 1.0e-3, kYoung = 1.0e9, kRadius = 0.5;

double top_row(double depth) {
  const double row = kSpacing * std::sqrt(3.0) / 2.0;
  return std::floor(depth / row + 1e-9) * row;
}

std::string pressed_flat(double half_width, double depth, double load, double friction,
                         const std::string& x_control = "\"fixed\"", const std::string& extra = "") {
  const double center_y = top_row(depth) + 0.5 * kSpacing + kRadius + 1.0e-7;
  return "dimension = 2\n" + material_table("flat", "1000.0", "1.0e9", "0.25", "damping = 4.0e4\n") +
         lattice_table("triangular", toml_number(kSpacing)) +
         box_geometry(toml_number(-half_width) + ", 0.0", toml_number(half_width) + ", " + toml_number(depth)) +
         "[contacts]\nmodel = \"linear\"\nfriction = 0.0\n[indenters.pad]\nshape = \"disc\"\nradius = " +
         toml_number(kRadius) + "\ncenter = [0.0, " + toml_number(center_y) + "]\nfriction = " + toml_number(friction) +
         "\nmass = 0.001\n" + (x_control.empty() ? std::string() : "x = " + x_control + "\n") +
         "y = { force = { type = \"ramp\", to = " + toml_number(-load) + ", end = 4.0e-4 } }\nrz = \"fixed\"\n" +
         fixed_group("base", "-1.0, -1.0", "1.0, 1.0e-4") + auto_steps(10) + no_snapshots() + extra;
}

// Steps the run to time t (measuring every 100 steps).
template <int D>
void run_to(Simulation<D>& sim, double t) {
  while (sim.time() < t) sim.step(sim.step_index() % 100 == 0);
  sim.step(true);
}

}  // namespace

// Hertz's line contact: the load P = 157 N/mm that gives a = 10 spacings on the flat. The contact half-width
// from the pressure's second moment and the peak pressure of the fitted half-ellipse are within 3 % of
// Johnson's a = sqrt(4 P R / (pi E*)) and p0 = 2 P / (pi a), with P the measured contact load.
TEST(Fretting, RigidDiscOnALatticeFlatHasHertzLineContact) {
  const double a_target = 10.0 * kSpacing;
  const double load = M_PI * kYoung * a_target * a_target / (4.0 * kRadius) * kThickness;  // N
  TestRun<2> run(pressed_flat(0.04, 0.04, load, 0.0));
  run.sim.set_dt(0.5 * run.sim.step_bound(true).lanczos);
  run_to(run.sim, 0.8e-3);
  const LineContactFigures f = line_contact_figures(indenter_contacts(run.sim, 0), kSpacing, kThickness);
  const double p_line = f.load / kThickness;  // N/m
  const double a = std::sqrt(4.0 * p_line * kRadius / (M_PI * kYoung)), p0 = 2.0 * p_line / (M_PI * a);
  std::printf(
      "hertz line: %zu contacts, P = %.5g N (applied %.5g, disc %.5g), a = %.5g m (Hertz %.5g, %+.2f %%), "
      "p0 fit %.5g Pa, sample %.5g (Hertz %.5g: %+.2f %%, %+.2f %%), dt %.3g, %lld steps\n",
      f.touching, f.load, load, -run.sim.rigid().forces()[0][1], f.half_width, a, 100.0 * (f.half_width / a - 1.0),
      f.peak_pressure_fit, f.peak_sample, p0, 100.0 * (f.peak_pressure_fit / p0 - 1.0),
      100.0 * (f.peak_sample / p0 - 1.0), run.sim.dt(), static_cast<long long>(run.sim.step_index()));
  EXPECT_NEAR(f.load / load, 1.0, 0.01);  // nearly at rest: the applied force (the disc still rings by 0.7 %)
  EXPECT_NEAR(f.half_width / a, 1.0, 0.03);
  EXPECT_NEAR(f.peak_pressure_fit / p0, 1.0, 0.03);
}

namespace {

// The load that gives a Hertz half-width of `a` (m) on the flat, N per the 1 mm thickness.
double hertz_load(double a) { return M_PI * kYoung * a * a / (4.0 * kRadius) * kThickness; }

}  // namespace

// Cattaneo and Mindlin: pressed without friction, then given mu = 0.5 and a tangential force Q ramped to 0.3 and
// 0.6 of mu P and held. The springs carry Q; the stick zone's half-width c (from the second moment of the
// springs' friction margins) shrinks as Q grows, but on this flat (a = 10 spacings) it stays wider than Cattaneo's
// c/a = sqrt(1 - Q / (mu P)): measured +5.2 % at 0.3 and +23.6 % at 0.6, and no spring reaches its cap
// (docs/fretting.md: the contacts' own tangential compliance, in series with the flat's, spreads the traction).
// Asserted: what this size meets, c/a between Cattaneo's and 1.3 times it, and c(0.6) < c(0.3).
TEST(Fretting, TangentialForceBelowSlidingShrinksTheStickZone) {
  const double mu = 0.5, load = hertz_load(10.0 * kSpacing);
  double previous = 1.0;
  for (const double ratio : {0.3, 0.6}) {
    const std::string x_force =
        "{ force = { type = \"ramp\", to = " + toml_number(ratio * mu * load) + ", start = 6.0e-4, end = 1.0e-3 } }";
    TestRun<2> run(pressed_flat(0.04, 0.04, load, 0.0, x_force));
    run.sim.set_dt(0.5 * run.sim.step_bound(true).lanczos);
    run_to(run.sim, 6.0e-4);
    run.sim.rigid().set_friction(0, mu);
    run_to(run.sim, 1.4e-3);
    const LineContactFigures f = line_contact_figures(indenter_contacts(run.sim, 0), kSpacing, kThickness);
    const double expected = std::sqrt(1.0 - f.tangential / (mu * f.load)), measured = f.stick_half_width / f.half_width;
    std::printf(
        "cattaneo Q/muP = %.3f (disc %.4f): c = %.4g m, a = %.4g m, c/a = %.4f (theory %.4f, %+.2f %%); "
        "%zu of %zu below their cap\n",
        f.tangential / (mu * f.load), -run.sim.rigid().forces()[0][0] / (mu * f.load), f.stick_half_width, f.half_width,
        measured, expected, 100.0 * (measured / expected - 1.0), f.stuck, f.touching);
    EXPECT_NEAR(f.tangential / (mu * f.load), ratio, 0.01);
    EXPECT_GT(measured, 0.98 * expected);
    EXPECT_LT(measured, 1.3 * expected);
    EXPECT_LT(measured, previous - 0.05);
    previous = measured;
  }
}

// The Fretting part's accounting on a small flat (20 x 5 mm, about 120 particles) pressed by 5 N and slid by
// 1 um at 20 kHz from 0.5 ms for two cycles, the second recorded: one row per cycle, at its end time; the pad's
// displacement amplitude is the amplitude (to the sampling of a 150-step cycle); the loop dissipates (its area is
// positive) and its recorded steps are the cycle's.
TEST(Fretting, PartWritesOneRowPerCycleWithThePadsLoop) {
  const std::string fretting =
      "[fretting]\nindenter = \"pad\"\namplitude = 1.0e-6\nfrequency = 2.0e4\n"
      "start = 5.0e-4\ncycles = 2\nrecord_cycles = [2]\n";
  TestRun<2> run(pressed_flat(0.01, 0.005, 5.0, 0.5, "", fretting));
  const double dt = 0.5 * run.sim.step_bound(true).lanczos;
  run.sim.set_dt(dt);
  const double end = 5.0e-4 + 2.0 / 2.0e4;
  const std::int64_t steps = static_cast<std::int64_t>(end / dt) + 3;
  Fretting<2> part(run.scene, run.sim, steps, dt);
  std::vector<std::vector<double>> rows, loop;
  auto same = [](double v) { return v; };
  for (std::int64_t n = 0; n < steps; ++n) {
    run.sim.step(n % 100 == 0);
    part.observe(run.sim, same);
    for (auto& row : part.take_cycle_rows()) rows.push_back(row);
    for (auto& row : part.take_loop_rows()) loop.push_back(row);
  }
  ASSERT_EQ(rows.size(), 2u);
  const double period = 1.0 / 2.0e4, steps_per_cycle = period / dt;
  std::printf(
      "fretting part: %.0f steps per cycle; cycle 2: P = %.4g N, Q* = %.4g N, X* = %.6g m, loop %.4g J, "
      "%zu loop rows\n",
      steps_per_cycle, rows[1][2], rows[1][3], rows[1][4], rows[1][6], loop.size());
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(rows[k][0], k + 1.0);
    EXPECT_GE(rows[k][1], 5.0e-4 + (k + 1) * period - 1e-9 * period);
    EXPECT_LT(rows[k][1], 5.0e-4 + (k + 1) * period + dt);
    EXPECT_NEAR(rows[k][4], 1.0e-6, 1.0e-6 * 5.0e-4);  // the sine's peak, sampled every 1/150 cycle
    EXPECT_GT(rows[k][6], 0.0);
  }
  EXPECT_NEAR(rows[1][2], 5.0, 1.0);  // the held force, less the ring of the 1 g pad on so small a flat (5.63 N)
  EXPECT_NEAR(static_cast<double>(loop.size()), steps_per_cycle, 2.0);
  for (const auto& row : loop) EXPECT_EQ(row[0], 2.0);
}

// Bad [fretting] input: one message each, naming the key.
TEST(Fretting, BadInputGetsOneClearMessage) {
  const double load = hertz_load(10.0 * kSpacing);
  auto message = [&](const std::string& fretting, const std::string& pad = "pad") {
    try {
      TestRun<2> run(pressed_flat(0.01, 0.005, load, 0.5, "", "[fretting]\nindenter = \"" + pad + "\"\n" + fretting));
      Fretting<2> part(run.scene, run.sim, 1000, 1.0e-6);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  // 1000 steps of 1 us: 1 ms, room for one cycle at 2 kHz from 0.1 ms, not for two.
  const std::string ok = "amplitude = 1.0e-6\nfrequency = 2000.0\nstart = 1.0e-4\ncycles = 1\n";
  EXPECT_EQ(message(ok), "");
  const std::string amplitude = message("amplitude = 0.0\nfrequency = 1000.0\ncycles = 1\n");
  EXPECT_NE(amplitude.find("key 'fretting.amplitude': expected a positive number (m)"), std::string::npos) << amplitude;
  const std::string frequency = message("amplitude = 1.0e-6\nfrequency = -5.0\ncycles = 1\n");
  EXPECT_NE(frequency.find("key 'fretting.frequency': expected a positive number (Hz)"), std::string::npos)
      << frequency;
  const std::string cycles = message("amplitude = 1.0e-6\nfrequency = 2000.0\nstart = 1.0e-4\ncycles = 2\n");
  EXPECT_NE(cycles.find("key 'fretting.cycles': 2 cycles"), std::string::npos) << cycles;
  EXPECT_NE(cycles.find("after the run's end"), std::string::npos) << cycles;
  const std::string pad = message(ok, "tool");
  EXPECT_NE(pad.find("fretting.indenter"), std::string::npos) << pad;
  const std::string record = message(ok + "record_cycles = [2]\n");
  EXPECT_NE(record.find("key 'fretting.record_cycles'"), std::string::npos) << record;
}

// The slide's time function: a sine with start = 0 is the plain sine to the bit at every t; with a start it holds
// its start value before it and runs from it after.
TEST(Fretting, SineWithAStartHoldsItsStartValueBefore) {
  TimeFunction f;
  f.kind = TimeFunction::Kind::sine;
  f.amplitude = 2.0, f.frequency = 5.0, f.phase = 0.3, f.offset = 1.0;
  for (const double t : {0.0, 1.0e-7, 0.013, 0.25, 3.7})
    EXPECT_EQ(f(t), 1.0 + 2.0 * std::sin(2.0 * M_PI * 5.0 * t + 0.3));
  f.start = 0.1;
  EXPECT_EQ(f(0.0), 1.0 + 2.0 * std::sin(0.3));
  EXPECT_EQ(f(0.099), 1.0 + 2.0 * std::sin(0.3));
  EXPECT_NEAR(f(0.15), 1.0 + 2.0 * std::sin(2.0 * M_PI * 5.0 * 0.05 + 0.3), 1e-14);
}

// Fretting validations (docs/fretting.md): a rigid disc pressed on a 2D lattice flat by a controlled force
// against Hertz's line contact (Johnson, Contact Mechanics, 1985, ch. 4.2: a = sqrt(4 P R / (pi E*)),
// p0 = 2 P / (pi a) for the load P per unit thickness), and then sheared by a tangential force Q < mu P
// against Cattaneo and Mindlin's stick zone, c/a = sqrt(1 - Q / (mu P)) (Johnson 7.2).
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

// Mindlin and Deresiewicz (1953; Johnson 7.4) for the cylinder: the energy (J per the thickness) one cycle of
// Q between -Q* and Q* dissipates, from Cattaneo's slip s(x) = mu p0 / (a E*) (x sqrt(x^2 - c^2) - c^2
// acosh(x / c)) in the slip zone c < |x| < a of the peak load (c/a = sqrt(1 - Q*/(mu P))): by Masing's rule each
// half cycle slips every point of the zone by 2 s(x) against mu p(x), so W = 8 mu^2 p0^2 / (a E*) *
// int_c^a sqrt(1 - x^2/a^2) (x sqrt(x^2 - c^2) - c^2 acosh(x / c)) dx, times the thickness.
double mindlin_cylinder_energy(double load, double q_amplitude, double mu) {
  const double p_line = load / kThickness, a = std::sqrt(4.0 * p_line * kRadius / (M_PI * kYoung));
  const double p0 = 2.0 * p_line / (M_PI * a), c = a * std::sqrt(1.0 - q_amplitude / (mu * load));
  const int n = 20000;
  double sum = 0.0;
  for (int k = 0; k < n; ++k) {
    const double x = c + (a - c) * (k + 0.5) / n;
    const double root = std::sqrt(std::max(0.0, x * x - c * c));
    const double slip = x * root - (c > 0.0 ? c * c * std::acosh(x / c) : 0.0);
    sum += std::sqrt(std::max(0.0, 1.0 - x * x / (a * a))) * slip;
  }
  return 8.0 * mu * mu * p0 * p0 / (a * kYoung) * sum * (a - c) / n * kThickness;
}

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

namespace {

// The flat pressed frictionless to the load of a = 10 spacings, then mu = 0.5 from t = 1 ms on and the disc
// slid by x = amplitude sin(2 pi f (t - 1 ms)) for two cycles ([fretting]): the Fretting part's rows.
std::vector<std::vector<double>> fretted(double amplitude, double frequency, double* load) {
  *load = hertz_load(10.0 * kSpacing);
  const std::string fretting = "[fretting]\nindenter = \"pad\"\namplitude = " + toml_number(amplitude) +
                               "\nfrequency = " + toml_number(frequency) + "\nstart = 6.0e-4\ncycles = 2\n";
  TestRun<2> run(pressed_flat(0.04, 0.04, *load, 0.0, "", fretting));
  const double dt = 0.5 * run.sim.step_bound(true).lanczos;
  run.sim.set_dt(dt);
  const double end = 6.0e-4 + 2.0 / frequency;
  Fretting<2> part(run.scene, run.sim, static_cast<std::int64_t>(end / dt) + 2, dt);
  std::vector<std::vector<double>> rows;
  auto same = [](double v) { return v; };
  while (run.sim.time() <= end + dt) {
    if (run.sim.time() >= 6.0e-4) run.sim.rigid().set_friction(0, 0.5);
    run.sim.step(run.sim.step_index() % 100 == 0);
    part.observe(run.sim, same);
    for (auto& row : part.take_cycle_rows()) rows.push_back(row);
  }
  return rows;
}

}  // namespace

// Cyclic partial slip: the second cycle's loop area against Mindlin and Deresiewicz's energy for its force
// amplitude Q* < mu P within 10 %; gross slip: at three times the amplitude Q reaches mu P (within 2 %) and the
// pad slides.
TEST(Fretting, CyclicPartialSlipDissipatesMindlinsEnergyAndGrossSlipReachesMuP) {
  double load = 0.0;
  const std::vector<std::vector<double>> partial = fretted(2.0e-6, 1000.0, &load);
  ASSERT_EQ(partial.size(), 2u);
  const double q_star = partial[1][3], loop = partial[1][6], mu = 0.5;
  const double mindlin = mindlin_cylinder_energy(load, q_star, mu);
  std::printf("partial slip: Q*/muP = %.4f, loop %.5g J, Mindlin %.5g J (%+.2f %%), slip amplitude %.3g m of %.3g\n",
              q_star / (mu * load), loop, mindlin, 100.0 * (loop / mindlin - 1.0), partial[1][5], partial[1][4]);
  EXPECT_LT(q_star / (mu * load), 0.95);
  EXPECT_NEAR(loop / mindlin, 1.0, 0.10);
  const std::vector<std::vector<double>> gross = fretted(6.0e-6, 1000.0, &load);
  ASSERT_EQ(gross.size(), 2u);
  std::printf("gross slip: Q*/muP = %.4f, loop %.5g J, slip amplitude %.3g m of %.3g\n", gross[1][3] / (mu * load),
              gross[1][6], gross[1][5], gross[1][4]);
  EXPECT_NEAR(gross[1][3] / (mu * load), 1.0, 0.02);
  EXPECT_GT(gross[1][5], 0.3 * gross[1][4]);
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

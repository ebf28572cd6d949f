// Fretting validations (docs/fretting.md): a rigid disc pressed on a 2D lattice flat by a controlled force
// against Hertz's line contact (Johnson, Contact Mechanics, 1985, ch. 4.2: a = sqrt(4 P R / (pi E*)),
// p0 = 2 P / (pi a) for the load P per unit thickness), then displaced tangentially below sliding against Cattaneo
// and Mindlin's stick zone, c/a = sqrt(1 - Q / (mu P)) (Johnson 7.2), and cycled against Mindlin and Deresiewicz's
// energy per cycle and into gross slip; the Fretting part's cycle accounting; bad [fretting] input.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <ostream>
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
                         const std::string& x_control = "\"fixed\"", const std::string& extra = "",
                         const std::string& contacts_extra = "") {
  const double center_y = top_row(depth) + 0.5 * kSpacing + kRadius + 1.0e-7;
  return "dimension = 2\n" + material_table("flat", "1000.0", "1.0e9", "0.25", "damping = 4.0e4\n") +
         lattice_table("triangular", toml_number(kSpacing)) +
         box_geometry(toml_number(-half_width) + ", 0.0", toml_number(half_width) + ", " + toml_number(depth)) +
         "[contacts]\nmodel = \"linear\"\nfriction = 0.0\n" + contacts_extra +
         "[indenters.pad]\nshape = \"disc\"\nradius = " + toml_number(kRadius) + "\ncenter = [0.0, " +
         toml_number(center_y) + "]\nfriction = " + toml_number(friction) + "\nmass = 0.001\n" +
         (x_control.empty() ? std::string() : "x = " + x_control + "\n") +
         "y = { force = { type = \"ramp\", to = " + toml_number(-load) + ", end = 4.0e-4 } }\nrz = \"fixed\"\n" +
         fixed_group("base", "-1.0, -1.0", "1.0, 1.0e-4") + auto_steps(10) + no_snapshots() + extra;
}

// A time function table rising from 0 at t0 to `value` at t1 as (1 - cos)/2, so that it starts and stops at rest.
std::string smooth_ramp(double t0, double t1, double value, int knots = 40) {
  std::string points = "[[0.0, 0.0]";
  for (int k = 0; k <= knots; ++k) {
    const double s = static_cast<double>(k) / knots;
    points +=
        ", [" + toml_number(t0 + s * (t1 - t0)) + ", " + toml_number(0.5 * value * (1.0 - std::cos(M_PI * s))) + "]";
  }
  return "{ type = \"table\", points = " + points + "] }";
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

// The tangential contact spring of the partial-slip tests: k_t = 30 k_n. A spring at its cap is stretched by
// mu f_n / k_t; at the default k_t (0.86 k_n, about E t) that is 3 um at the stick zone's edge, more than Cattaneo's
// slip there (1 um at x = 0.8 a for Q = 0.44 mu P), so the springs took up the slip and the edges stayed below mu p.
const std::string kStiffTangentialSpring = "tangential_ratio = 30.0\n";

// The contact's half-width and its stick zone's from central second moments (about each distribution's own mean):
// on an elastic flat under a rigid pad (Dundurs' beta = 0.375 for nu = 0.25) the tangential traction shifts the
// pressure and the stick zone against the pad's centre (by 0.5 and 0.6 spacings at Q = 0.44 mu P).
struct CentralWidths {
  double a = 0.0, c = 0.0;
};
CentralWidths central_widths(const std::vector<IndenterContact<2>>& contacts) {
  double sum_f = 0.0, sum_fx = 0.0, sum_fxx = 0.0, sum_m = 0.0, sum_mx = 0.0, sum_mxx = 0.0;
  for (const IndenterContact<2>& c : contacts) {
    const double x = c.offset[0], margin = std::max(0.0, c.friction_cap - norm(c.tangential_force));
    sum_f += c.normal_force, sum_fx += c.normal_force * x, sum_fxx += c.normal_force * x * x;
    sum_m += margin, sum_mx += margin * x, sum_mxx += margin * x * x;
  }
  CentralWidths w;
  if (sum_f > 0.0) w.a = 2.0 * std::sqrt(sum_fxx / sum_f - (sum_fx / sum_f) * (sum_fx / sum_f));
  if (sum_m > 0.0) w.c = 2.0 * std::sqrt(sum_mxx / sum_m - (sum_mx / sum_m) * (sum_mx / sum_m));
  return w;
}

}  // namespace

// Cattaneo and Mindlin: pressed without friction, then given mu = 0.5 and the pad's x displaced by a smooth ramp
// ((1 - cos)/2 over 1.6 ms, at rest at its end) to 40 and 80 um, which load the contact to Q = 0.22 and 0.44 mu P.
// The stick zone's half-width c (central second moment of the springs' friction margins mu f_n - |f_t|, zero where
// they slide) against Cattaneo's c/a = sqrt(1 - Q / (mu P)) (Johnson 7.2) for the measured Q and P, within 5 %.
// A force-controlled Q (the 1 g pad then rings in x) and the default tangential spring left the edges below their
// cap (c/a +23.6 % at 0.6 mu P); what is left at 0.44 is the rigid pad's normal-tangential coupling (docs/fretting.md).
TEST(Fretting, TangentialLoadBelowSlidingHasCattaneosStickZone) {
  const double mu = 0.5, load = hertz_load(10.0 * kSpacing);
  double previous = 1.0;
  for (const double displacement : {4.0e-5, 8.0e-5}) {
    const std::string x_control = "{ displacement = " + smooth_ramp(6.0e-4, 2.2e-3, displacement) + " }";
    TestRun<2> run(pressed_flat(0.04, 0.04, load, 0.0, x_control, "", kStiffTangentialSpring));
    run.sim.set_dt(0.5 * run.sim.step_bound(true).lanczos);
    run_to(run.sim, 6.0e-4);
    run.sim.rigid().set_friction(0, mu);
    run_to(run.sim, 2.2e-3);
    const std::vector<IndenterContact<2>> contacts = indenter_contacts(run.sim, 0);
    const LineContactFigures f = line_contact_figures(contacts, kSpacing, kThickness);
    const CentralWidths w = central_widths(contacts);
    const double ratio = f.tangential / (mu * f.load), expected = std::sqrt(1.0 - ratio), measured = w.c / w.a;
    std::printf(
        "cattaneo X = %.3g m: Q/muP = %.4f (disc %.4f), c = %.4g m, a = %.4g m, c/a = %.4f (theory %.4f, %+.2f %%; "
        "about the pad's centre %.4f); %zu of %zu below their cap; dt %.3g\n",
        displacement, ratio, -run.sim.rigid().forces()[0][0] / (mu * f.load), w.c, w.a, measured, expected,
        100.0 * (measured / expected - 1.0), f.stick_half_width / f.half_width, f.stuck, f.touching, run.sim.dt());
    EXPECT_NEAR(ratio, displacement == 4.0e-5 ? 0.22 : 0.44, 0.03);
    EXPECT_NEAR(measured / expected, 1.0, 0.05);
    EXPECT_LT(measured, previous - 0.05);
    previous = measured;
  }
}

namespace {

// Mindlin and Deresiewicz's energy per cycle of a cylinder in partial slip (per the thickness t), for load P per unit
// thickness, Hertz half-width a and peak pressure p0, and the stick zone c/a = sqrt(1 - Q*/(mu P)) at the
// amplitude Q*. Cattaneo's slip in c < |x| < a under a monotonic Q (Johnson, Contact Mechanics, 1985, 7.2) is
// s(x) = mu p0 / (a E*) (x sqrt(x^2 - c^2) - c^2 acosh(x/c)); a reversal by 2 Q* is Cattaneo's problem with 2 mu and
// 2 Q* (Mindlin and Deresiewicz 1953; Johnson 7.4-7.5), so each half cycle slips the zone by 2 s(x) against mu p,
// and W = 8 mu^2 p0^2 / (a E*) int_c^a sqrt(1 - x^2/a^2) (x sqrt(x^2 - c^2) - c^2 acosh(x/c)) dx, by Simpson's rule.
double mindlin_cylinder_loop_energy(double mu, double p0, double a, double e_star, double c) {
  auto integrand = [&](double x) {
    const double slip =
        x * std::sqrt(std::max(0.0, x * x - c * c)) - (c > 0.0 ? c * c * std::acosh(std::max(1.0, x / c)) : 0.0);
    return std::sqrt(std::max(0.0, 1.0 - x * x / (a * a))) * slip;
  };
  const int n = 4000;
  const double h = (a - c) / n;
  double sum = integrand(c) + integrand(a);
  for (int k = 1; k < n; ++k) sum += (k % 2 == 1 ? 4.0 : 2.0) * integrand(c + k * h);
  return 8.0 * mu * mu * p0 * p0 / (a * e_star) * (sum * h / 3.0) * kThickness;
}

// One cycle's loop of the pad: the work sum Q dX (trapezoids), Q's half range and its zero crossings.
struct Loop {
  double work = 0.0, q_min = 0.0, q_max = 0.0, x_min = 0.0, x_max = 0.0, rising_zero = 0.0, falling_zero = 0.0;
  bool started = false, rose = false, fell = false;
  double last_x = 0.0, last_q = 0.0;
  void add(double x, double q) {
    if (!started) {
      q_min = q_max = q, x_min = x_max = x, started = true;
    } else {
      work += 0.5 * (q + last_q) * (x - last_x);
      // The first crossing of each branch: Q rising while X rises, falling while X falls (the ring after a turn
      // crosses zero back and forth near the turn).
      if (last_q < 0.0 && q >= 0.0 && x > last_x && !rose)
        rising_zero = last_x + (x - last_x) * (-last_q / (q - last_q)), rose = true;
      if (last_q > 0.0 && q <= 0.0 && x < last_x && !fell)
        falling_zero = last_x + (x - last_x) * (last_q / (last_q - q)), fell = true;
    }
    q_min = std::min(q_min, q), q_max = std::max(q_max, q), x_min = std::min(x_min, x), x_max = std::max(x_max, x);
    last_x = x, last_q = q;
  }
  double q_amplitude() const { return 0.5 * (q_max - q_min); }
  double x_amplitude() const { return 0.5 * (x_max - x_min); }
  double slip() const { return 0.5 * std::fabs(rising_zero - falling_zero); }
};

}  // namespace

// Cyclic slip (Mindlin and Deresiewicz): the flat pressed without friction and settled by its damping, then no
// damping, k_t = 10 k_n, and the pad's x driven by a displacement (a smooth table, at rest at each turn): raised to
// amplitude1 by (1 - cos)/2, one cycle amplitude1 cos (partial slip, measured, mu = 1), a half cycle down to
// -amplitude2, one cycle -amplitude2 cos (gross slip, measured, mu = 0.5). The partial-slip loop's area against
// Mindlin's W for the measured Q*, within 10 %. W is that of elastically similar bodies; a rigid pad on this flat
// couples normal and tangential tractions (Dundurs' beta = 0.375), which matters against friction as beta / mu: at
// Q* = 0.44 mu P the loop is -21.8, -15.9 and -6.8 % off W at mu = 0.25, 0.5 and 1, but +23.6 % at mu = 2, where the
// amplitude is a third of a spacing (docs/fretting.md). In gross slip Q* reaches mu P (the pad's spikes over the
// lattice: within 5 %) and the loop is a rectangle of height 2 mu P and the width of its own slip.
TEST(Fretting, CyclicSlipDissipatesMindlinsEnergyAndGrossSlipIsRectangular) {
  const double mu_partial = 1.0, mu_gross = 0.5;
  const double a_hertz = 10.0 * kSpacing, load = hertz_load(a_hertz);
  // A cycle of 1 ms is six periods of the flat's lowest mode (4 depth / c = 0.16 ms); amplitude1 loads the contact to
  // Q* = 0.44 mu_partial P, amplitude2 is about five times the displacement at which it slides under mu_gross.
  const double period = 1.0e-3, amplitude1 = 1.6e-4, amplitude2 = 1.0e-3;
  const double t0 = 6.0e-4, t1 = t0 + 0.5 * period, t2 = t1 + period, t3 = t2 + 0.5 * period, t4 = t3 + period;
  std::string points = "[[0.0, 0.0]";
  auto segment = [&](double start, double length, auto x_of) {
    const int knots = 200;
    for (int k = 1; k <= knots; ++k) {
      const double s = static_cast<double>(k) / knots;
      points += ", [" + toml_number(start + s * length) + ", " + toml_number(x_of(s)) + "]";
    }
  };
  points += ", [" + toml_number(t0) + ", 0.0]";
  segment(t0, t1 - t0, [&](double s) { return 0.5 * amplitude1 * (1.0 - std::cos(M_PI * s)); });
  segment(t1, period, [&](double s) { return amplitude1 * std::cos(2.0 * M_PI * s); });
  segment(t2, t3 - t2, [&](double s) {
    return 0.5 * (amplitude1 + amplitude2) * std::cos(M_PI * s) + 0.5 * (amplitude1 - amplitude2);
  });
  segment(t3, period, [&](double s) { return -amplitude2 * std::cos(2.0 * M_PI * s); });
  TestRun<2> run(pressed_flat(0.04, 0.04, load, 0.0,
                              "{ displacement = { type = \"table\", points = " + points + "] } }", "",
                              "tangential_ratio = 10.0\n"));
  run.sim.set_dt(0.5 * run.sim.step_bound(true).lanczos);
  run_to(run.sim, t0);
  const LineContactFigures pressed = line_contact_figures(indenter_contacts(run.sim, 0), kSpacing, kThickness);
  run.sim.rigid().set_friction(0, mu_partial);
  run.sim.set_material_damping(0, 0.0);
  const double x_start = run.sim.rigid().positions()[0][0];
  Loop partial, gross;
  double load_sum = 0.0;
  std::int64_t samples = 0;
  // The stick zone at the partial-slip loop's two turns (X = +amplitude1 at t1, -amplitude1 half a cycle later).
  std::array<double, 2> turn_c_over_a{0.0, 0.0};
  std::array<double, 2> turn_times{t1, t1 + 0.5 * period};
  int turns = 0;
  bool gross_friction = false;
  while (run.sim.time() < t4) {
    run.sim.step(run.sim.step_index() % 100 == 0);
    // After the partial-slip loop, at the turn that starts the (unmeasured) half cycle into gross slip: the cap
    // lowered, and the flat damped again (g = 4e4 1/s, as pressed): undamped, it rang after each turn of the 6 m/s
    // slide and Q relaxed towards zero while the pad stood, so the loop's zero crossings and area followed the ring's
    // phase (-8.5 % against 4 mu P s; damped -2.1 %, the damping's work included).
    if (!gross_friction && run.sim.time() >= t2) {
      run.sim.rigid().set_friction(0, mu_gross), gross_friction = true;
      run.sim.set_material_damping(0, 4.0e4);
    }
    if (turns < 2 && run.sim.time() >= turn_times[static_cast<std::size_t>(turns)]) {
      const CentralWidths w = central_widths(indenter_contacts(run.sim, 0));
      turn_c_over_a[static_cast<std::size_t>(turns++)] = w.c / w.a;
    }
    const double t = static_cast<double>(run.sim.step_index() - 1) * run.sim.dt();
    const double x = run.sim.rigid().positions()[0][0] - x_start, q = -run.sim.rigid().forces()[0][0];
    if (t >= t1 && t <= t2) partial.add(x, q), load_sum += run.sim.rigid().forces()[0][1], ++samples;
    if (t >= t3 && t <= t4) gross.add(x, q);
  }
  // Mindlin's W for the partial-slip loop's Q* and the mean load over it (the pad's Hertz figures from that load).
  const double p_line = load_sum / static_cast<double>(samples) / kThickness;
  const double a = std::sqrt(4.0 * p_line * kRadius / (M_PI * kYoung)), p0 = 2.0 * p_line / (M_PI * a);
  const double ratio = partial.q_amplitude() / (mu_partial * p_line * kThickness);
  const double mu_p = mu_gross * p_line * kThickness;
  const double w_mindlin = mindlin_cylinder_loop_energy(mu_partial, p0, a, kYoung, a * std::sqrt(1.0 - ratio));
  const double c_over_a = 0.5 * (turn_c_over_a[0] + turn_c_over_a[1]);
  const double w_measured_c = mindlin_cylinder_loop_energy(mu_partial, p0, a, kYoung, a * c_over_a);
  std::printf(
      "cyclic slip turns: c/a %.4f and %.4f (Cattaneo %.4f); Mindlin's W for the mean measured c/a %.5g J, loop "
      "%+.2f %%\n",
      turn_c_over_a[0], turn_c_over_a[1], std::sqrt(1.0 - ratio), w_measured_c,
      100.0 * (partial.work / w_measured_c - 1.0));
  std::printf(
      "cyclic slip: pressed load %.5g N; partial: X* %.4g m, Q*/(mu P) %.4f, loop %.5g J, Mindlin %.5g J (%+.2f %%); "
      "gross: X* %.4g m, Q*/(mu P) %.4f, slip %.4g m (zeros %.4g, %.4g), loop %.5g J, 4 mu P s %.5g J (%+.2f %%); dt "
      "%.3g, %lld steps\n",
      pressed.load, partial.x_amplitude(), ratio, partial.work, w_mindlin, 100.0 * (partial.work / w_mindlin - 1.0),
      gross.x_amplitude(), gross.q_amplitude() / mu_p, gross.slip(), gross.rising_zero, gross.falling_zero, gross.work,
      4.0 * mu_p * gross.slip(), 100.0 * (gross.work / (4.0 * mu_p * gross.slip()) - 1.0), run.sim.dt(),
      static_cast<long long>(run.sim.step_index()));
  EXPECT_GT(ratio, 0.3);
  EXPECT_LT(ratio, 0.9);
  EXPECT_NEAR(partial.work / w_mindlin, 1.0, 0.10);
  EXPECT_NEAR(gross.q_amplitude() / mu_p, 1.0, 0.05);
  EXPECT_GT(gross.slip(), 0.5 * gross.x_amplitude());
  EXPECT_NEAR(gross.work / (4.0 * mu_p * gross.slip()), 1.0, 0.05);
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

namespace {

// A bonded pad of the flat's material (Dundurs' beta = 0, Cattaneo and Mindlin's similar bodies): a triangular
// lattice block (spacing h, half-width pad_half_width, `rows` rows) whose sites are lifted by x^2 / (2 R), so that its
// bottom row follows the cylinder of radius R = 0.5 m that the rigid disc has; a lattice's own rows cannot follow a
// curve whose sag over the contact (a^2 / 2R = 0.1 h) is below its row spacing. It is read as a particle file with
// the unbent lattice's bonds (the bent diagonals are up to 0.43 x / R longer or shorter, past the proximity rule's
// cutoff), each bond calibrated from its own length (the affine estimate, exact on a triangular lattice). Its bottom
// row lies one spacing above the flat's top row at the same x (head-to-head pairs: the contact normals are vertical
// and the surfaces do not interlock). Returns the scene's [bodies.pad] and the pad's bottom-row height.
struct BentPad {
  std::string body;
  double bottom = 0.0;
};
BentPad bent_pad(double flat_top, double pad_half_width, int rows) {
  const double row = kSpacing * std::sqrt(3.0) / 2.0;
  BentPad pad;
  pad.bottom = flat_top + kSpacing + 1.0e-7;
  std::vector<std::array<double, 2>> sites;  // unbent
  const int columns = static_cast<int>(std::floor(pad_half_width / kSpacing + 1e-9));
  for (int j = 0; j < rows; ++j)
    for (int k = -columns; k <= columns; ++k) {
      const double x = (k + (j % 2 == 1 ? 0.5 : 0.0)) * kSpacing;
      if (std::fabs(x) <= pad_half_width + 1e-12) sites.push_back({x, pad.bottom + j * row});
    }
  const std::string stem = ::testing::TempDir() + "fretting_bent_pad_" + std::to_string(rows);
  std::FILE* file = std::fopen((stem + ".csv").c_str(), "w");
  std::FILE* bonds = std::fopen((stem + ".bonds.csv").c_str(), "w");
  std::fprintf(file, "x,y,radius\n");
  std::fprintf(bonds, "i,j\n");
  for (std::size_t i = 0; i < sites.size(); ++i) {
    const double x = sites[i][0];
    std::fprintf(file, "%.17g,%.17g,%.17g\n", x, sites[i][1] + x * x / (2.0 * kRadius), 0.5 * kSpacing);
    for (std::size_t j = i + 1; j < sites.size(); ++j)
      if (std::hypot(sites[j][0] - x, sites[j][1] - sites[i][1]) < 1.01 * kSpacing)
        std::fprintf(bonds, "%zu,%zu\n", i, j);
  }
  std::fclose(file);
  std::fclose(bonds);
  pad.body = "[bodies.pad]\npacking = { file = \"" + stem + ".csv\", bonds = \"" + stem +
             ".bonds.csv\", material = \"pad\", thickness = " + toml_number(kThickness) + " }\n";
  return pad;
}

// The flat of pressed_flat as [bodies.flat] and the bent pad over it, pressed through its top two rows (one rigid
// group, rz held) by a force ramped to `load` over 0.4 ms and driven along x by `x_control`; linear contacts of the
// flat's bond stiffness k_n (triangular lattice: E t (3 + alpha) / (2 sqrt 3 (1 + alpha)), alpha = (1 - 3 nu) / (1 +
// nu)), friction mu from the start (beta = 0: pressing puts no shear on the interface) and k_t = `tangential_ratio`
// k_n.
std::string pressed_by_bent_pad(double half_width, double depth, double pad_half_width, int pad_rows, double load,
                                double mu, const std::string& x_control, double tangential_ratio) {
  const double row = kSpacing * std::sqrt(3.0) / 2.0, alpha = (1.0 - 3.0 * 0.25) / 1.25;
  const double k_n = kYoung * kThickness * (3.0 + alpha) / (2.0 * std::sqrt(3.0) * (1.0 + alpha));
  const BentPad pad = bent_pad(top_row(depth), pad_half_width, pad_rows);
  const double top_min = pad.bottom + (pad_rows - 2.5) * row;
  return "dimension = 2\n" + material_table("flat", "1000.0", "1.0e9", "0.25", "damping = 4.0e4\n") +
         material_table("pad", "1000.0", "1.0e9", "0.25", "damping = 4.0e4\n") +
         "[bodies.flat]\nlattice = { type = \"triangular\", spacing = " + toml_number(kSpacing) +
         ", material = \"flat\", thickness = " + toml_number(kThickness) + " }\nshape = { type = \"box\", min = [" +
         toml_number(-half_width) + ", 0.0], max = [" + toml_number(half_width) + ", " + toml_number(depth) + "] }\n" +
         pad.body + "[contacts]\nmodel = \"linear\"\nstiffness = " + toml_number(k_n) +
         "\nfriction = " + toml_number(mu) + "\ntangential_ratio = " + toml_number(tangential_ratio) +
         "\n[groups.base]\nregion = { type = \"box\", min = [-1.0, -1.0], max = [1.0, 1.0e-4] }\nbody = "
         "\"flat\"\nfixed = true\n[groups.top]\nregion = { type = \"box\", min = [-1.0, " +
         toml_number(top_min) + "], max = [1.0, 1.0] }\nbody = \"pad\"\nx = " + x_control +
         "\ny = { force = { type = \"ramp\", to = " + toml_number(-load) + ", end = 4.0e-4 } }\nrz = \"fixed\"\n" +
         auto_steps(10) + no_snapshots();
}

// The pad-flat contact pairs as IndenterContact records on the flat's particle (x from the flat particle's site,
// the normal from the pad to the flat, the tangential force on the flat), for line_contact_figures and
// central_widths. One rank: particle a has global id a; the flat's ids are below `flat_particles`.
std::vector<IndenterContact<2>> pad_contacts(const Simulation<2>& sim, std::int64_t flat_particles) {
  const Particles<2>& p = sim.particles();
  const ContactLaw& law = sim.contact_law();
  std::vector<IndenterContact<2>> out;
  for (const ContactSpring<2>& s : sim.contacts().touching_springs(p)) {
    if ((s.gid_i < flat_particles) == (s.gid_j < flat_particles)) continue;
    const bool flat_is_i = s.gid_i < flat_particles;
    const std::size_t flat = static_cast<std::size_t>(flat_is_i ? s.gid_i : s.gid_j);
    const std::size_t pad = static_cast<std::size_t>(flat_is_i ? s.gid_j : s.gid_i);
    const Vec<2> d = p.position[flat] - p.position[pad];
    const double distance = norm(d), overlap = p.radius[flat] + p.radius[pad] - distance;
    if (overlap <= 0.0) continue;
    IndenterContact<2> c;
    c.global_id = static_cast<std::int64_t>(flat);
    c.offset = p.position[flat];
    c.normal = (1.0 / distance) * d;
    c.normal_force = law.stiffness * overlap;
    // The spring's force on its j end is -k_t xi (physics/contact.hpp).
    c.tangential_force = ((flat_is_i ? 1.0 : -1.0) * law.tangential_ratio * law.stiffness) * s.history.tangential;
    c.friction_cap = law.friction * c.normal_force;
    c.sliding = norm(c.tangential_force) >= (1.0 - kSlidingTolerance) * c.friction_cap;
    out.push_back(c);
  }
  return out;
}

}  // namespace

namespace {

// The bonded pad's run: pressed (friction mu from the start: beta = 0 puts no shear on the interface) and read at
// 1 ms (Hertz), then undamped (both bodies; a drag on the moving pad's absolute velocity would load its contact) and
// its top's x driven by a smooth table: raised to `amplitude` by (1 - cos)/2 over 0.5 ms (read at rest at the turn:
// Cattaneo's monotonic load), then one cycle amplitude cos (2 pi t / period) (the loop; read again at its -amplitude
// turn, Masing's mirror of the first; without `cycle` the run stops at the first turn). Q is the interface's: the sum
// of the pairs' tangential forces on the flat; X the top's prescribed displacement at the step's start, as the springs'
// forces are.
struct BondedPadFigures {
  LineContactFigures pressed;
  double pressed_a = 0.0, applied = 0.0;  // Hertz's a with E* = E / 2 for the pressed load (m); the applied load (N)
  std::array<double, 2> turn_c_over_a{0.0, 0.0}, turn_ratio{0.0, 0.0};  // at the turns +amplitude, -amplitude
  double ratio = 0.0;                                                   // the loop's Q* / (mu P)
  double work = 0.0, w_mindlin = 0.0;
};

BondedPadFigures bonded_pad_run(double mu, double amplitude, double tangential_ratio, double period, bool cycle) {
  const double a_target = 10.0 * kSpacing, e_star = 0.5 * kYoung;
  const double load = M_PI * e_star * a_target * a_target / (4.0 * kRadius) * kThickness;
  const double t0 = 1.0e-3, t1 = t0 + 5.0e-4, t2 = t1 + period;
  auto x_of = [&](double t) {
    if (t <= t0) return 0.0;
    if (t <= t1) return 0.5 * amplitude * (1.0 - std::cos(M_PI * (t - t0) / (t1 - t0)));
    return amplitude * std::cos(2.0 * M_PI * (std::min(t, t2) - t1) / period);
  };
  std::string points = "[[0.0, 0.0], [" + toml_number(t0) + ", 0.0]";
  for (int k = 1; k <= 300; ++k) {
    const double t = k <= 100 ? t0 + (t1 - t0) * k / 100.0 : t1 + period * (k - 100) / 200.0;
    points += ", [" + toml_number(t) + ", " + toml_number(x_of(t)) + "]";
  }
  const std::string x_control = "{ displacement = { type = \"table\", points = " + points + "] } }";
  TestRun<2> run(pressed_by_bent_pad(0.04, 0.04, 0.03, 46, load, mu, x_control, tangential_ratio));
  std::int64_t flat_particles = 0;
  for (std::size_t a = 0; a < run.sim.particles().n_owned; ++a)
    if (run.sim.particles().position[a][1] < top_row(0.04) + 0.25 * kSpacing) ++flat_particles;
  run.sim.set_dt(0.5 * run.sim.step_bound(true).lanczos);
  run_to(run.sim, t0);
  BondedPadFigures out;
  out.applied = load;
  {
    const std::vector<IndenterContact<2>> contacts = pad_contacts(run.sim, flat_particles);
    const LineContactFigures f = line_contact_figures(contacts, kSpacing, kThickness);
    const CentralWidths w = central_widths(contacts);
    const double p_line = f.load / kThickness, a = std::sqrt(4.0 * p_line * kRadius / (M_PI * e_star));
    std::printf(
        "bonded pad hertz: %zu pairs, P = %.5g N (applied %.5g), a = %.5g m (central %.5g; Hertz %.5g, "
        "%+.2f %%), p0 fit %.5g (Hertz %.5g, %+.2f %%), Q/muP %.4f, dt %.3g\n",
        f.touching, f.load, load, f.half_width, w.a, a, 100.0 * (f.half_width / a - 1.0), f.peak_pressure_fit,
        2.0 * p_line / (M_PI * a), 100.0 * (f.peak_pressure_fit / (2.0 * p_line / (M_PI * a)) - 1.0),
        f.tangential / (mu * f.load), run.sim.dt());
    std::fflush(stdout);
    out.pressed = f, out.pressed_a = a;
  }
  run.sim.set_material_damping(0, 0.0);
  run.sim.set_material_damping(1, 0.0);
  Loop loop;
  double load_sum = 0.0;
  std::int64_t samples = 0;
  int turns = 0;
  const std::array<double, 2> turn_times{t1, t1 + 0.5 * period};
  while (run.sim.time() < (cycle ? t2 : t1)) {
    run.sim.step(run.sim.step_index() % 100 == 0);
    const double t = static_cast<double>(run.sim.step_index() - 1) * run.sim.dt();
    if (run.sim.time() < t1) continue;  // the interface is read from the first turn on
    const std::vector<IndenterContact<2>> contacts = pad_contacts(run.sim, flat_particles);
    const LineContactFigures f = line_contact_figures(contacts, kSpacing, kThickness);
    if (turns < 2 && run.sim.time() >= turn_times[static_cast<std::size_t>(turns)]) {
      const CentralWidths w = central_widths(contacts);
      const double ratio = std::fabs(f.tangential) / (mu * f.load);
      out.turn_c_over_a[static_cast<std::size_t>(turns)] = w.c / w.a;
      out.turn_ratio[static_cast<std::size_t>(turns)] = ratio;
      std::printf("bonded pad turn %d: X %.4g m, Q/muP %.4f, c/a %.4f (Cattaneo %.4f, %+.2f %%), %zu pairs\n",
                  turns + 1, x_of(t), ratio, w.c / w.a, std::sqrt(1.0 - ratio),
                  100.0 * (w.c / w.a / std::sqrt(1.0 - ratio) - 1.0), f.touching);
      ++turns;
    }
    if (t >= t1 && t <= t2) loop.add(x_of(t), f.tangential), load_sum += f.load, ++samples;
  }
  if (!cycle) return out;
  // Mindlin's W for the loop's Q* and its mean load (the Hertz figures of that load with E* = E / 2).
  const double p_line = load_sum / static_cast<double>(samples) / kThickness;
  const double a = std::sqrt(4.0 * p_line * kRadius / (M_PI * e_star)), p0 = 2.0 * p_line / (M_PI * a);
  out.ratio = loop.q_amplitude() / (mu * p_line * kThickness);
  out.work = loop.work;
  out.w_mindlin = mindlin_cylinder_loop_energy(mu, p0, a, e_star, a * std::sqrt(1.0 - out.ratio));
  // W for the stick zone measured at the turns instead: W falls steeply as c grows at small Q* / (mu P).
  const double w_measured_c =
      mindlin_cylinder_loop_energy(mu, p0, a, e_star, 0.5 * a * (out.turn_c_over_a[0] + out.turn_c_over_a[1]));
  std::printf(
      "bonded pad loop, mu %.3g: X* %.4g m, mean load %.5g N, Q*/(mu P) %.4f, loop %.5g J, Mindlin %.5g J "
      "(%+.2f %%), Mindlin for the turns' mean c/a %.5g J (%+.2f %%); dt %.3g, %lld steps\n",
      mu, loop.x_amplitude(), p_line * kThickness, out.ratio, out.work, out.w_mindlin,
      100.0 * (out.work / out.w_mindlin - 1.0), w_measured_c, 100.0 * (out.work / w_measured_c - 1.0), run.sim.dt(),
      static_cast<long long>(run.sim.step_index()));
  std::fflush(stdout);
  return out;
}

}  // namespace

// A bonded pad of the flat's material (Dundurs' beta = 0, Cattaneo and Mindlin's similar bodies, E* = E / 2 of two
// equal bodies: the 2D lattice's in-plane E is its E*), 60 mm wide and 46 rows (39 mm, 3.9 a) tall, mu = 0.5.
// Pressed, at rest by 1 ms: no net shear on the interface, and the contact half-width and the fitted peak pressure
// against Hertz's, within 3 %. Then slid to 80 um (Q = 0.38 mu P): the stick zone against Cattaneo's
// c/a = sqrt(1 - Q / (mu P)) for the measured Q and P, within 5 %. The cyclic loop is not asserted: on this pad it
// is 34.5 % below Mindlin's W at mu = 0.25 and 0.5 alike (BondedPadSweep below; docs/fretting.md).
TEST(Fretting, BondedPadPressesNearHertzAndHasCattaneosStickZone) {
  const double mu = 0.5;
  const BondedPadFigures r = bonded_pad_run(mu, 8.0e-5, 10.0, 1.0e-3, false);
  const LineContactFigures& f = r.pressed;
  EXPECT_NEAR(f.load / r.applied, 1.0, 0.01);
  // Similar bodies: pressing puts no net shear on the interface (a rigid pad on this flat shifts its contact).
  EXPECT_LT(std::fabs(f.tangential), 1.0e-3 * mu * f.load);
  // -0.85 % and +0.63 % measured; a pad 1.3 a tall (16 rows) gave -6.1 %: a thin layer held rigid at its top is
  // stiffer than Hertz's half-space (docs/fretting.md).
  const double p_line = f.load / kThickness;
  EXPECT_NEAR(f.half_width / r.pressed_a, 1.0, 0.03);
  EXPECT_NEAR(f.peak_pressure_fit / (2.0 * p_line / (M_PI * r.pressed_a)), 1.0, 0.03);
  // +3.16 % measured at Q / (mu P) = 0.383; at 0.75 (160 um) +7.3 % (docs/fretting.md).
  EXPECT_NEAR(r.turn_ratio[0], 0.38, 0.03);
  EXPECT_NEAR(r.turn_c_over_a[0] / std::sqrt(1.0 - r.turn_ratio[0]), 1.0, 0.05);
}

// The bonded pad's stick zone and cyclic loop against Cattaneo and Mindlin over friction, amplitude, tangential
// spring and period, for docs/fretting.md; not in CI for its cost (2-4 min each under load). One case:
// --gtest_also_run_disabled_tests --gtest_filter='Fretting/BondedPadSweep.*/K'.
namespace {
struct BondedPadCase {
  double mu, amplitude, tangential_ratio, period;
};
// The case's name in ctest's list (gtest prints the parameter's bytes otherwise).
void PrintTo(const BondedPadCase& c, std::ostream* os) {
  *os << "mu " << c.mu << ", X " << c.amplitude * 1.0e6 << " um, k_t " << c.tangential_ratio << " k_n, T "
      << c.period * 1.0e3 << " ms";
}
}  // namespace
class BondedPadSweep : public ::testing::TestWithParam<BondedPadCase> {};
TEST_P(BondedPadSweep, DISABLED_PrintsTheStickZoneAndTheLoop) {
  const BondedPadCase& c = GetParam();
  const BondedPadFigures r = bonded_pad_run(c.mu, c.amplitude, c.tangential_ratio, c.period, true);
  EXPECT_GT(r.work, 0.0);
  EXPECT_LT(r.ratio, 1.01);
}
INSTANTIATE_TEST_SUITE_P(
    Fretting, BondedPadSweep,
    ::testing::Values(BondedPadCase{0.5, 8.0e-5, 10.0, 1.0e-3}, BondedPadCase{0.25, 4.0e-5, 10.0, 1.0e-3},
                      BondedPadCase{0.5, 4.0e-5, 10.0, 1.0e-3}, BondedPadCase{0.5, 1.6e-4, 10.0, 1.0e-3},
                      BondedPadCase{0.5, 2.2e-4, 10.0, 1.0e-3}, BondedPadCase{0.5, 8.0e-5, 30.0, 1.0e-3},
                      BondedPadCase{0.5, 8.0e-5, 10.0, 2.0e-3}));

namespace {

// The figures of a point contact (3D, the flat's surface normal to z, the indenter above it) from the contacts, r
// measured from the indenter's reference point in x-y. The radius from the pressure's second moment (a Hertz
// distribution p0 sqrt(1 - r^2/a^2) has <r^2> = 2 a^2 / 5), and the same about the pressure's own centre; the largest
// pressure f / area (area: the surface's area per particle) and the fit of p^2 = p0^2 (1 - r^2/a^2) by least
// squares (its p0 and a); the stick zone's radius from the central second moment of the friction margins
// mu f_n - |f_t| (Mindlin's margin mu p0 (c/a) sqrt(1 - r^2/c^2) has <r^2> = 2 c^2 / 5).
struct PointContactFigures {
  std::size_t touching = 0;
  double load = 0.0;        // N, the sum of the normal forces' components along -z
  double tangential = 0.0;  // N, the sum of the tangential forces' x components (on the flat)
  double radius = 0.0, central_radius = 0.0, fit_radius = 0.0;      // m
  double peak_sample = 0.0, peak_pressure_fit = 0.0;                // Pa
  double centre_x = 0.0, stick_centre_x = 0.0, stick_radius = 0.0;  // m
};
PointContactFigures point_contact_figures(const std::vector<IndenterContact<3>>& contacts, double area) {
  PointContactFigures f;
  f.touching = contacts.size();
  double sf = 0.0, sfx = 0.0, sfy = 0.0, sfr = 0.0, sm = 0.0, smx = 0.0, smy = 0.0, smr = 0.0;
  double s1 = 0.0, su = 0.0, suu = 0.0, sp = 0.0, sup = 0.0;
  for (const IndenterContact<3>& c : contacts) {
    const double x = c.offset[0], y = c.offset[1], r2 = x * x + y * y;
    const double margin = std::max(0.0, c.friction_cap - norm(c.tangential_force));
    f.load += -c.normal_force * c.normal[2];
    f.tangential += c.tangential_force[0];
    f.peak_sample = std::max(f.peak_sample, c.normal_force / area);
    sf += c.normal_force, sfx += c.normal_force * x, sfy += c.normal_force * y, sfr += c.normal_force * r2;
    sm += margin, smx += margin * x, smy += margin * y, smr += margin * r2;
    const double p2 = (c.normal_force / area) * (c.normal_force / area);
    s1 += 1.0, su += r2, suu += r2 * r2, sp += p2, sup += r2 * p2;
  }
  if (sf > 0.0) {
    f.radius = std::sqrt(2.5 * sfr / sf);
    f.centre_x = sfx / sf;
    f.central_radius = std::sqrt(2.5 * (sfr / sf - f.centre_x * f.centre_x - (sfy / sf) * (sfy / sf)));
  }
  if (sm > 0.0) {
    f.stick_centre_x = smx / sm;
    f.stick_radius = std::sqrt(2.5 * (smr / sm - f.stick_centre_x * f.stick_centre_x - (smy / sm) * (smy / sm)));
  }
  const double det = s1 * suu - su * su;
  if (contacts.size() >= 3 && det > 0.0) {
    const double intercept = (sp * suu - su * sup) / det;
    f.peak_pressure_fit = intercept > 0.0 ? std::sqrt(intercept) : 0.0;
    const double slope = (s1 * sup - su * sp) / det;
    f.fit_radius = slope < 0.0 ? std::sqrt(-intercept / slope) : 0.0;
  }
  return f;
}

}  // namespace

// Hertz's point contact (Johnson, Contact Mechanics, 1985, 4.2: a = (3 P R / (4 E*))^(1/3), p0 = 3 P / (2 pi a^2)):
// a rigid sphere (R = 50 a) pressed by a force ramped over 80 us, then held, on an FCC flat of spacing l = 1 mm
// (cube axes along x, y, z; E = 1 GPa and nu = 0, the FCC lattice's isotropic case (docs/models/calibration.md,
// FCC anisotropy: A = 1), so E* = E; 1000 kg/m^3, damped at g = 1.3e5 1/s, about its lowest mode's frequency) on a
// fixed base, 2.1 a to each side and 2.8 a deep (17k particles), through linear contacts of 10 k_n. The load
// makes Hertz's a = 6 l (109 particles touch). Read at 160 us (at rest: the figures do not change to 240 us). The
// contact radius from the pressure's second moment and the peak pressure (the central particle's force over its
// area l^2 of the (100) surface) within 3 % of Hertz's for the measured load. The lattice's contact is stiffer than
// Hertz's by about 0.18 l in a (a = 3, 4, 6 l: -6.95, -4.64, -2.85 %; docs/fretting.md).
TEST(Fretting, RigidSphereOnAnFccFlatHasHertzPointContact) {
  const double l = kSpacing, layer = l / std::sqrt(2.0), a_target = 6.0 * l, radius = 50.0 * a_target;
  const double half_width = 9.0 * l * std::sqrt(2.0), top = 24.0 * layer;  // a particle at the top's centre
  const double load = 4.0 * kYoung * a_target * a_target * a_target / (3.0 * radius);
  const double k_n = kYoung * l / (2.0 * std::sqrt(2.0));  // FCC at alpha = 1: E l / (2 sqrt 2)
  const std::string scene =
      "dimension = 3\n" + material_table("flat", "1000.0", "1.0e9", "0.0", "damping = 1.3e5\n") +
      lattice_table("fcc", toml_number(l)) +
      box_geometry(toml_number(-half_width) + ", " + toml_number(-half_width) + ", 0.0",
                   toml_number(half_width) + ", " + toml_number(half_width) + ", " + toml_number(top + 0.1 * layer)) +
      "[contacts]\nmodel = \"linear\"\nstiffness = " + toml_number(10.0 * k_n) +
      "\nfriction = 0.0\n[indenters.pad]\nshape = \"sphere\"\nradius = " + toml_number(radius) +
      "\ncenter = [0.0, 0.0, " + toml_number(top + 0.5 * l + radius + 1.0e-7) +
      "]\nfriction = 0.0\nmass = 1.0e-4\nx = \"fixed\"\ny = \"fixed\"\nz = { force = { type = \"ramp\", to = " +
      toml_number(-load) + ", end = 8.0e-5 } }\n" + fixed_group("base", "-1.0, -1.0, -1.0", "1.0, 1.0, 1.0e-4") +
      auto_steps(10) + no_snapshots();
  TestRun<3> run(scene);
  run.sim.set_dt(0.5 * run.sim.step_bound(true).lanczos);
  run_to(run.sim, 1.6e-4);
  const PointContactFigures f = point_contact_figures(indenter_contacts(run.sim, 0), l * l);
  const double a = std::cbrt(3.0 * f.load * radius / (4.0 * kYoung)), p0 = 3.0 * f.load / (2.0 * M_PI * a * a);
  std::printf(
      "hertz point: %zu particles, %zu touch, P = %.5g N (applied %.5g), a = %.5g m (Hertz %.5g, %+.2f %%; fit "
      "%+.2f %%), p0 central %.5g Pa (Hertz %.5g, %+.2f %%; fit %+.2f %%), dt %.3g, %lld steps\n",
      run.sim.particles().n_owned, f.touching, f.load, load, f.radius, a, 100.0 * (f.radius / a - 1.0),
      100.0 * (f.fit_radius / a - 1.0), f.peak_sample, p0, 100.0 * (f.peak_sample / p0 - 1.0),
      100.0 * (f.peak_pressure_fit / p0 - 1.0), run.sim.dt(), static_cast<long long>(run.sim.step_index()));
  EXPECT_NEAR(f.load / load, 1.0, 0.001);
  EXPECT_NEAR(f.radius / a, 1.0, 0.03);
  EXPECT_NEAR(f.peak_sample / p0, 1.0, 0.03);
}

// Mindlin's stick zone under the sphere (Johnson 7.2: c/a = (1 - Q / (mu P))^(1/3)): the flat of the Hertz test at
// a = 4 l (2.1 a to each side, 2.8 a deep, 5.3k particles), pressed without friction, then mu = 0.5 and the sphere's
// x displaced by a smooth ramp ((1 - cos)/2 over 250 us, about five of the flat's lowest periods, at rest at its end)
// to 14 um, read, and on by a second such ramp to 24 um, read, with a stiff tangential contact spring (k_t = 3 k_c =
// 30 k_n, as in the line contact's test). The stick zone's radius c (central second moment of the springs' friction
// margins) over the contact's (central second moment of the pressure) against Mindlin's for the measured Q and P,
// within 5 %, and c shrinking with Q. As in 2D no spring is at its cap to 1e-6 (the slip zones' are a few per cent
// below it), so c is read from the margins.
TEST(Fretting, TangentialLoadOnTheSphereHasMindlinsStickZone) {
  const double l = kSpacing, layer = l / std::sqrt(2.0), a_target = 4.0 * l, radius = 50.0 * a_target;
  const double half_width = 6.0 * l * std::sqrt(2.0), top = 16.0 * layer;
  const double load = 4.0 * kYoung * a_target * a_target * a_target / (3.0 * radius);
  const double k_n = kYoung * l / (2.0 * std::sqrt(2.0)), mu = 0.5;
  const double t0 = 1.6e-4, t1 = t0 + 2.5e-4, t2 = t1 + 2.5e-4, x1 = 1.4e-5, x2 = 2.4e-5;
  std::string points = "[[0.0, 0.0]";
  for (int k = 0; k <= 81; ++k) {
    const double s = static_cast<double>(k % 41) / 40.0, from = k <= 40 ? 0.0 : x1, to = k <= 40 ? x1 : x2;
    if (k == 41) continue;
    points += ", [" + toml_number((k <= 40 ? t0 : t1) + s * (t1 - t0)) + ", " +
              toml_number(from + 0.5 * (to - from) * (1.0 - std::cos(M_PI * s))) + "]";
  }
  const std::string scene =
      "dimension = 3\n" + material_table("flat", "1000.0", "1.0e9", "0.0", "damping = 1.3e5\n") +
      lattice_table("fcc", toml_number(l)) +
      box_geometry(toml_number(-half_width) + ", " + toml_number(-half_width) + ", 0.0",
                   toml_number(half_width) + ", " + toml_number(half_width) + ", " + toml_number(top + 0.1 * layer)) +
      "[contacts]\nmodel = \"linear\"\nstiffness = " + toml_number(10.0 * k_n) +
      "\nfriction = 0.0\ntangential_ratio = 3.0\n[indenters.pad]\nshape = \"sphere\"\nradius = " + toml_number(radius) +
      "\ncenter = [0.0, 0.0, " + toml_number(top + 0.5 * l + radius + 1.0e-7) +
      "]\nfriction = 0.0\nmass = 1.0e-4\nx = { displacement = { type = \"table\", points = " + points +
      "] } }\ny = \"fixed\"\nz = { force = { type = \"ramp\", to = " + toml_number(-load) + ", end = 8.0e-5 } }\n" +
      fixed_group("base", "-1.0, -1.0, -1.0", "1.0, 1.0, 1.0e-4") + auto_steps(10) + no_snapshots();
  TestRun<3> run(scene);
  run.sim.set_dt(0.5 * run.sim.step_bound(true).lanczos);
  run_to(run.sim, t0);
  run.sim.rigid().set_friction(0, mu);
  double previous = 1.0;
  for (const double t : {t1, t2}) {
    run_to(run.sim, t);
    const std::vector<IndenterContact<3>> contacts = indenter_contacts(run.sim, 0);
    const PointContactFigures f = point_contact_figures(contacts, l * l);
    std::size_t stuck = 0;
    for (const IndenterContact<3>& c : contacts) stuck += c.sliding ? 0 : 1;
    const double ratio = f.tangential / (mu * f.load), expected = std::cbrt(1.0 - ratio);
    const double measured = f.stick_radius / f.central_radius;
    std::printf(
        "mindlin sphere X = %.3g m: %zu touch, %zu below their cap, Q/muP = %.4f (sphere %.4f), a = %.5g m, c = "
        "%.5g m, c/a = %.4f (Mindlin %.4f, %+.2f %%); centres x %.3g, %.3g m; dt %.3g, %lld steps\n",
        run.sim.rigid().positions()[0][0], f.touching, stuck, ratio, -run.sim.rigid().forces()[0][0] / (mu * f.load),
        f.central_radius, f.stick_radius, measured, expected, 100.0 * (measured / expected - 1.0), f.centre_x,
        f.stick_centre_x, run.sim.dt(), static_cast<long long>(run.sim.step_index()));
    EXPECT_NEAR(ratio, t == t1 ? 0.31 : 0.53, 0.03);
    EXPECT_NEAR(measured / expected, 1.0, 0.05);
    EXPECT_LT(measured, previous - 0.05);
    previous = measured;
  }
}

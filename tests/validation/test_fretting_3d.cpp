// Fretting validations in 3D (docs/fretting.md): a rigid sphere pressed on an FCC lattice flat by a controlled
// force against Hertz's point contact (Johnson, Contact Mechanics, 1985, 4.2: a = (3 P R / (4 E*))^(1/3),
// p0 = 3 P / (2 pi a^2)), then sheared by a tangential force Q < mu P against Mindlin's stick radius,
// c/a = (1 - Q / (mu P))^(1/3) (Johnson 7.2).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "run/parts/fretting.hpp"
#include "support/scenes.hpp"

using namespace numfrac;
using namespace numfrac::testing;

namespace {

// The flat: an FCC lattice (spacing h = 1 mm), E = 1 GPa, nu = 0 (the FCC lattice's isotropic case: E* = E for
// a rigid indenter), 1000 kg/m^3, damped at g = 4e4 1/s, on a fixed base, 2 half_width wide each way and
// `depth` deep. A rigid sphere of radius R = 0.2 m touches the top layer at x = y = 0 and is pushed down by a
// force ramped to `load` over 0.3 ms, then held; its mass is 1 g, its friction none unless set.
constexpr double kSpacing = 1.0e-3, kYoung = 1.0e9, kRadius = 0.2;
// FCC layers along z are h / sqrt(2) apart; a surface particle's share of the top face is h^2.
constexpr double kLayer = 7.0710678118654752e-4, kSurfaceArea = kSpacing * kSpacing;

double top_layer(double depth) { return std::floor(depth / kLayer + 1e-9) * kLayer; }

std::string pressed_flat_3d(double half_width, double depth, double load, const std::string& x_control) {
  const double center_z = top_layer(depth) + 0.5 * kSpacing + kRadius + 1.0e-7;
  const std::string w = toml_number(half_width);
  return "dimension = 3\n" + material_table("flat", "1000.0", "1.0e9", "0.0", "damping = 4.0e4\n") +
         lattice_table("fcc", toml_number(kSpacing)) +
         box_geometry("-" + w + ", -" + w + ", 0.0", w + ", " + w + ", " + toml_number(depth)) +
         "[contacts]\nmodel = \"linear\"\nfriction = 0.0\n[indenters.pad]\nshape = \"sphere\"\nradius = " +
         toml_number(kRadius) + "\ncenter = [0.0, 0.0, " + toml_number(center_z) +
         "]\nfriction = 0.0\nmass = 0.001\nx = " + x_control + "\ny = \"fixed\"\n" +
         "z = { force = { type = \"ramp\", to = " + toml_number(-load) + ", end = 3.0e-4 } }\n" +
         fixed_group("base", "-1.0, -1.0, -1.0", "1.0, 1.0, 1.0e-4") + auto_steps(10) + no_snapshots();
}

template <int D>
void run_to(Simulation<D>& sim, double t) {
  while (sim.time() < t) sim.step(sim.step_index() % 100 == 0);
  sim.step(true);
}

}  // namespace

// Pressed to the load that gives Hertz's a = 3 spacings (0.5 ms: the ramp and its settling), then with mu = 0.5
// a tangential force ramped to 0.3 mu P (0.5-0.7 ms) and held to 0.8 ms, then to 0.6 mu P (0.8-1.0 ms) and held
// to 1.1 ms: a and p0 against Hertz's for the measured load, c/a against Mindlin's at each Q. The flat, 18 x 18
// x 7 mm (3 a each way, 2.3 a deep, about 3200 particles), is what a CI test affords.
TEST(Fretting3D, RigidSphereOnALatticeFlatHasHertzContactAndMindlinStickZone) {
  const double mu = 0.5, a_target = 3.0 * kSpacing;
  const double load = 4.0 * kYoung * a_target * a_target * a_target / (3.0 * kRadius);  // a^3 = 3 P R / (4 E*)
  const double q1 = 0.3 * mu * load, q2 = 0.6 * mu * load;
  const std::string x_force = "{ force = { type = \"table\", points = [[0.0, 0.0], [5.0e-4, 0.0], [7.0e-4, " +
                              toml_number(q1) + "], [8.0e-4, " + toml_number(q1) + "], [1.0e-3, " + toml_number(q2) +
                              "]] } }";
  TestRun<3> run(pressed_flat_3d(0.009, 0.007, load, x_force));
  run.sim.set_dt(0.5 * run.sim.step_bound(true).lanczos);
  run_to(run.sim, 5.0e-4);
  const LineContactFigures h = point_contact_figures(indenter_contacts(run.sim, 0), kSurfaceArea);
  const double a = std::cbrt(3.0 * h.load * kRadius / (4.0 * kYoung)), p0 = 1.5 * h.load / (M_PI * a * a);
  std::printf(
      "hertz point: %zu contacts, P = %.5g N (applied %.5g), a = %.5g m (Hertz %.5g, %+.2f %%), p0 fit %.5g "
      "Pa, sample %.5g (Hertz %.5g: %+.2f %%, %+.2f %%), %zu particles, %lld steps\n",
      h.touching, h.load, load, h.half_width, a, 100.0 * (h.half_width / a - 1.0), h.peak_pressure_fit, h.peak_sample,
      p0, 100.0 * (h.peak_pressure_fit / p0 - 1.0), 100.0 * (h.peak_sample / p0 - 1.0), run.sim.particles().n_owned,
      static_cast<long long>(run.sim.step_index()));
  run.sim.rigid().set_friction(0, mu);
  for (const double t : {8.0e-4, 1.1e-3}) {
    run_to(run.sim, t);
    const LineContactFigures f = point_contact_figures(indenter_contacts(run.sim, 0), kSurfaceArea);
    const double expected = std::cbrt(1.0 - f.tangential / (mu * f.load));
    const double measured = f.stick_half_width / f.half_width;
    std::printf(
        "mindlin Q/muP = %.3f: c = %.4g m, a = %.4g m, c/a = %.4f (theory %.4f, %+.2f %%); %zu of %zu below "
        "their cap\n",
        f.tangential / (mu * f.load), f.stick_half_width, f.half_width, measured, expected,
        100.0 * (measured / expected - 1.0), f.stuck, f.touching);
  }
}

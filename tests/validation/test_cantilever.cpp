// Cantilever chains of beam bonds against beam theory (docs/validation.md):
//  - static tip load: the Euler-Bernoulli and Timoshenko beam elements are exact at the nodes, so the relaxed
//    chain reproduces PL^3/(3EI) (+ PL/(kappa G A)), PL^2/(2EI) and the cubic deflection line to 1e-10;
//  - free vibration: omega_n = (beta_n L)^2 sqrt(EI/(rho A L^4)) with L measured to the outer edge of the tip
//    particle, converging as the chain is refined;
//  - the elastica under a dead tip load (large deflection), against the tabulated exact solution.
// A chain is a lattice in a box thinner than one row: particle a sits at x = a h; particle 0 is clamped.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <complex>
#include <cstdio>
#include <string>
#include <vector>

#include "support/scenes.hpp"

using namespace numfrac;
using namespace numfrac::testing;

namespace {

constexpr double kSpacing = 0.01;                     // h, m
constexpr double kDensity = 7800.0;                   // kg/m^3
constexpr double kYoung = 2.0e11;                     // Pa, material E (the beams' E_b follows from the calibration)
constexpr double kBeta1 = 1.87510, kBeta2 = 4.69409;  // cantilever eigenvalues beta_n L

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

struct Chain {
  int dimension = 2;
  int particles = 10;
  std::string law = "euler_bernoulli";
  std::string section = "circular";
  double section_size = 1.0;  // circular: radius / particle radius; square: width / spacing
  double beam_poisson = 0.3;
  double damping = 0.0;              // 1/s, mass-proportional
  std::array<double, 3> tip_load{};  // N, on the last particle; all zero: no load group

  double length() const { return (particles - 1) * kSpacing; }  // clamped particle to tip particle
};

std::string chain_scene(const Chain& c) {
  const double h = kSpacing;
  const bool three_d = c.dimension == 3;
  // A TOML array of the first `dimension` components (built by appending: GCC 12 warns falsely on "[" + s).
  auto array = [&](const std::array<double, 3>& v) {
    std::string text = "[";
    for (int k = 0; k < c.dimension; ++k) {
      if (k > 0) text += ", ";
      text += number(v[k]);
    }
    return text += "]";
  };
  // A point [x, t(, t)]: t is the transverse coordinate of a box corner.
  auto point = [&](double x, double t) { return array({x, t, t}); };
  std::string s = "dimension = " + std::to_string(c.dimension) + R"(
[materials.steel]
density = )" + number(kDensity) +
                  R"(
young = )" + number(kYoung) +
                  R"(
poisson = 0.2
damping = )" + number(c.damping) +
                  R"(
[lattice]
type = )" + (three_d ? "\"simple_cubic\"" : "\"triangular\"") +
                  R"(
spacing = )" + number(h) +
                  R"(
[geometry]
shape = { type = "box", min = )" +
                  point(0.0, 0.0) + ", max = " + point(c.length() + 0.3 * h, 0.3 * h) + R"( }
[bonding]
law = ")" + c.law +
                  R"("
section = ")" + c.section +
                  R"("
section_size = )" +
                  number(c.section_size) + R"(
beam_poisson = )" +
                  number(c.beam_poisson) + R"(
[time]
dt = "auto"
steps = 1
[output]
snapshots = false
[groups.clamp]
region = { type = "box", min = )" +
                  point(-h, -h) + ", max = " + point(0.3 * h, h) + R"( }
fixed = true
)";
  if (c.tip_load != std::array<double, 3>{}) {
    s += "[groups.tip]\nregion = { type = \"box\", min = " + point(c.length() - 0.3 * h, -h) +
         ", max = " + point(c.length() + h, h) + " }\nforce = " + array(c.tip_load) + "\n";
  }
  return s;
}

// Beam constants of the chain, with the section written out here (not taken from the library's BeamSection).
struct BeamConstants {
  double E, G, A, I, kappa;
  double mass, inertia;    // of one particle, kg and kg m^2
  double mass_per_length;  // particle mass / spacing, kg/m
  double EI() const { return E * I; }
  double shear_flexibility(const Chain& c) const {  // PL/(kappa G A) per unit load and length, 0 for E-B
    return c.law == "timoshenko" ? 1.0 / (kappa * G * A) : 0.0;
  }
  // Linear static deflection and section rotation at x per unit tip load.
  double deflection_at(const Chain& c, double x) const {
    const double L = c.length();
    return x * x * (3.0 * L - x) / (6.0 * EI()) + x * shear_flexibility(c);
  }
  double rotation_at(const Chain& c, double x) const { return x * (2.0 * c.length() - x) / (2.0 * EI()); }
};

template <int D>
BeamConstants beam_constants(const Simulation<D>& sim, const Chain& c) {
  const BondCalibration& cal = sim.body().calibration.at(0);
  BeamConstants b{};
  b.E = cal.beam_young;
  b.G = b.E / (2.0 * (1.0 + c.beam_poisson));
  if (c.section == "circular") {
    const double r = cal.section_size * 0.5 * kSpacing;
    b.A = M_PI * r * r;
    b.I = M_PI * r * r * r * r / 4.0;
    b.kappa = 6.0 * (1.0 + c.beam_poisson) / (7.0 + 6.0 * c.beam_poisson);
  } else {
    const double w = cal.section_size * kSpacing;
    b.A = w * w;
    b.I = w * w * w * w / 12.0;
    b.kappa = 5.0 / 6.0;
  }
  b.mass = sim.particles().mass[0];
  b.inertia = sim.particles().inertia[0];
  b.mass_per_length = b.mass / kSpacing;
  return b;
}

// First cantilever frequency of the continuous beam, rad/s, with the length taken to the tip particle's
// outer edge (docs/validation.md).
double first_frequency(const BeamConstants& b, const Chain& c) {
  const double length = c.length() + 0.5 * kSpacing;
  return kBeta1 * kBeta1 * std::sqrt(b.EI() / (b.mass_per_length * std::pow(length, 4)));
}

// First frequency of the chain (rad/s) by the Rayleigh quotient of its static deflection line: within a
// fraction of a per cent, from above, for any N and shear flexibility.
double rayleigh_frequency(const BeamConstants& b, const Chain& c) {
  double inertia = 0.0;
  for (int a = 1; a < c.particles; ++a) {
    const double x = a * kSpacing;
    inertia += b.mass * std::pow(b.deflection_at(c, x), 2) + b.inertia * std::pow(b.rotation_at(c, x), 2);
  }
  return std::sqrt(b.deflection_at(c, c.length()) / inertia);
}

// Constants of the undamped chain (the calibration does not depend on the damping or the load).
BeamConstants constants_of(const Chain& c) {
  Chain bare = c;
  bare.damping = 0.0;
  bare.tip_load = {};
  if (c.dimension == 2) {
    TestRun<2> probe(chain_scene(bare));
    return beam_constants(probe.sim, bare);
  }
  TestRun<3> probe(chain_scene(bare));
  return beam_constants(probe.sim, bare);
}

// Transverse displacement and rotation of every particle, in the plane of the load (unit direction `load`).
struct Deflection {
  std::vector<double> x;                  // m, initial position along the chain
  std::vector<double> along;              // m, displacement along the load
  std::vector<double> across;             // m, largest displacement normal to the load and to the chain
  std::vector<double> axial;              // m, displacement along the chain
  std::vector<double> rotation;           // rad, about (chain axis) x (load)
  std::vector<double> off_axis_rotation;  // rad, the rest of the rotation vector
};

template <int D>
Deflection deflection(const Particles<D>& p, const std::array<double, 3>& load) {
  Deflection d;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    const Vec<D> u = p.position[a] - p.initial_position[a];
    d.x.push_back(p.initial_position[a][0]);
    d.axial.push_back(u[0]);
    if constexpr (D == 2) {
      const double sign = load[1] >= 0.0 ? 1.0 : -1.0;
      d.along.push_back(sign * u[1]);
      d.across.push_back(0.0);
      d.rotation.push_back(sign * p.orientation[a]);
      d.off_axis_rotation.push_back(0.0);
    } else {
      const Vec3 n = (1.0 / std::hypot(load[1], load[2])) * Vec3{{0.0, load[1], load[2]}};
      const Vec3 axis = cross(Vec3{{1.0, 0.0, 0.0}}, n);  // a tip load along n bends the chain about e_x x n
      const Vec3 phi = rotation_vector(p.orientation[a]);
      d.along.push_back(dot(u, n));
      d.across.push_back(norm(u - dot(u, n) * n - u[0] * Vec3{{1.0, 0.0, 0.0}}));
      d.rotation.push_back(dot(phi, axis));
      d.off_axis_rotation.push_back(norm(phi - dot(phi, axis) * axis));
    }
  }
  return d;
}

struct Relaxed {
  Deflection shape;
  double tip_change = 0.0;  // |change of the tip deflection| over the last tenth of the steps, m
  long steps = 0;
};

// Dynamic relaxation from rest under the chain's tip load: damping at twice the first frequency (critical
// for the first mode; every other mode decays at the same rate, damping / 2) for `decay` e-foldings of it.
template <int D>
Relaxed relax(Chain c, double decay) {
  const double omega = rayleigh_frequency(constants_of(c), c);
  c.damping = 2.0 * omega;
  TestRun<D> run(chain_scene(c));
  // 0.8 of the sharp bound: the damped central difference is stable for omega dt < 2 whatever the damping.
  run.sim.set_dt(0.8 * run.sim.step_bound(true).lanczos);
  Relaxed r;
  r.steps = static_cast<long>(std::ceil(decay / (omega * run.sim.dt())));
  const Particles<D>& p = run.sim.particles();
  const std::size_t tip = p.n_owned - 1;
  auto tip_displacement = [&] { return norm(p.position[tip] - p.initial_position[tip]); };
  double tip_before = 0.0;
  for (long n = 0; n < r.steps; ++n) {
    if (n == r.steps - r.steps / 10) tip_before = tip_displacement();
    run.sim.step(false);
  }
  r.shape = deflection(p, c.tip_load);
  r.tip_change = std::fabs(tip_displacement() - tip_before);
  return r;
}

double relative(double measured, double expected) { return std::fabs(measured - expected) / std::fabs(expected); }

// ---------------------------------------------------------------------------------------------------------
// Static tip load, small deflection.

// Relaxes a chain under a tip load giving deflection / L = 1e-6 (geometric non-linearity ~ (1e-6)^2) and
// checks every node against beam theory.
void check_static_cantilever(Chain c, const char* label) {
  const BeamConstants b = constants_of(c);
  const double L = c.length(), h = kSpacing;
  const double P = 1e-6 * L / b.deflection_at(c, L);
  // 2D: load along +y; 3D: along a skew transverse direction (the square section bends alike about any axis).
  const std::array<double, 3> direction =
      c.dimension == 2 ? std::array<double, 3>{0.0, 1.0, 0.0} : std::array<double, 3>{0.0, 0.6, -0.8};
  for (int k = 0; k < 3; ++k) c.tip_load[k] = P * direction[k];
  const Relaxed r = c.dimension == 2 ? relax<2>(c, 40.0) : relax<3>(c, 40.0);
  const Deflection& d = r.shape;
  ASSERT_EQ(d.x.size(), static_cast<std::size_t>(c.particles));

  const double tip_expected = P * L * L * L / (3.0 * b.EI()) + P * L * b.shear_flexibility(c);
  const double rotation_expected = P * L * L / (2.0 * b.EI());
  const double tip_error = relative(d.along.back(), tip_expected);
  const double rotation_error = relative(d.rotation.back(), rotation_expected);
  double node_error = 0.0, rotation_node_error = 0.0, off_plane = 0.0, twist = 0.0;
  // The tip moves back by the chords' shortening h (1 - cos phi) less their stretch under the axial part of
  // the load, P sin phi / k_n: second order in the deflection, and a check of the co-rotational geometry.
  double axial_expected = 0.0;
  for (std::size_t a = 1; a < d.x.size(); ++a) {
    const double x = d.x[a];
    ASSERT_NEAR(x, static_cast<double>(a) * h, 1e-9 * h);
    node_error = std::max(node_error, relative(d.along[a], P * b.deflection_at(c, x)));
    rotation_node_error = std::max(rotation_node_error, relative(d.rotation[a], P * b.rotation_at(c, x)));
    off_plane = std::max(off_plane, std::fabs(d.across[a]) / tip_expected);
    twist = std::max(twist, std::fabs(d.off_axis_rotation[a]) / rotation_expected);
    const double chord = std::atan(P * (b.deflection_at(c, x) - b.deflection_at(c, x - h)) / h);
    axial_expected += -h * (1.0 - std::cos(chord)) + P * std::sin(chord) * h / (b.E * b.A);
  }
  const double axial_error = relative(d.axial.back(), axial_expected);
  std::printf(
      "%s, %d particles, %ld steps: tip deflection %.10e m (expected %.10e, shear part %.2f %%), rel. error "
      "%.2e; tip rotation rel. error %.2e; worst node: deflection %.2e, rotation %.2e; off-plane "
      "displacement %.1e, off-axis rotation %.1e; tip axial displacement %.4e m (expected %.4e, rel. error "
      "%.1e); tip change over the last tenth of the steps %.1e of the deflection\n",
      label, c.particles, r.steps, d.along.back(), tip_expected, 100.0 * P * L * b.shear_flexibility(c) / tip_expected,
      tip_error, rotation_error, node_error, rotation_node_error, off_plane, twist, d.axial.back(), axial_expected,
      axial_error, r.tip_change / tip_expected);
  // Tolerance 1e-10: the beam elements are exact at the nodes, the non-linearity is ~1e-12 and the relaxation
  // converges to round-off (its last tenth moves the tip by less than 1e-11).
  EXPECT_LT(tip_error, 1e-10);
  EXPECT_LT(rotation_error, 1e-10);
  EXPECT_LT(node_error, 1e-10);
  EXPECT_LT(rotation_node_error, 1e-10);
  EXPECT_LT(off_plane, 1e-10);
  // The off-axis rotation is a twist about the chain. The 3D bond law measures twist between its perpendicular
  // markers projected normal to the chord (physics/beam.hpp), exact only to first order: nodes rotated by
  // theta_i, theta_j about a bending axis at angle beta to the markers read a twist of
  // sin(2 beta) / 4 (theta_i - theta_j) (theta_i + theta_j) (chord fixed). Zero for loads along y or z; for
  // the skew load 1.5e-9 (E-B) and 2.5e-8 (Timoshenko) of the rotation, in proportion to the load, so a
  // geometric non-linearity of first relative order: bounded here at 0.1 deflection / L.
  EXPECT_LT(twist, 0.1 * 1e-6);
  EXPECT_LT(r.tip_change / tip_expected, 1e-11);
  // The axial displacement is ~1e-13 m, a few thousand ulps of the x coordinates: 1 % is its round-off scale.
  EXPECT_LT(axial_error, 1e-2);
}

TEST(Cantilever, EulerBernoulliTipLoad2D) { check_static_cantilever(Chain{}, "2D Euler-Bernoulli, circular section"); }

TEST(Cantilever, EulerBernoulliTipLoad3D) {
  check_static_cantilever(Chain{.dimension = 3, .section = "square", .section_size = 0.8},
                          "3D Euler-Bernoulli, square section, skew load");
}

// A short, thick chain, so the shear term PL/(kappa G A) is several per cent of the deflection.
TEST(Cantilever, TimoshenkoTipLoad2D) {
  check_static_cantilever(Chain{.particles = 5, .law = "timoshenko", .section_size = 1.2},
                          "2D Timoshenko, circular section");
}

TEST(Cantilever, TimoshenkoTipLoad3D) {
  check_static_cantilever({.dimension = 3,
                           .particles = 5,
                           .law = "timoshenko",
                           .section = "square",
                           .section_size = 0.9,
                           .beam_poisson = 0.25},
                          "3D Timoshenko, square section, skew load");
}

// ---------------------------------------------------------------------------------------------------------
// Free vibration.

// Angular frequency (rad/s) of the strongest sinusoid in y (sampled every dt seconds) within +-15 % of
// `guess`: the omega whose Hann-weighted least-squares fit a cos(omega t) + b sin(omega t) explains most of y,
// found on a grid of a quarter of the resolution 2 pi / T and refined by golden-section search. Fitting the
// real sinusoid (not the peak of |DFT|) keeps the component's own image at -omega from biasing the estimate.
double peak_frequency(const std::vector<double>& y, double dt, double guess) {
  const std::size_t K = y.size();
  std::vector<double> window(K);
  for (std::size_t k = 0; k < K; ++k) window[k] = 0.5 * (1.0 - std::cos(2.0 * M_PI * k / (K - 1.0)));
  auto explained = [&](double omega) {
    double cc = 0.0, ss = 0.0, cs = 0.0, yc = 0.0, ys = 0.0;
    // e^{i omega t_k} by recurrence, re-anchored every 512 samples to keep the phase error at round-off.
    std::complex<double> z = 1.0;
    const std::complex<double> turn = std::polar(1.0, omega * dt);
    for (std::size_t k = 0; k < K; ++k) {
      if (k % 512 == 0) z = std::polar(1.0, omega * dt * static_cast<double>(k));
      const double w = window[k], c = z.real(), s = z.imag();
      cc += w * c * c;
      ss += w * s * s;
      cs += w * c * s;
      yc += w * y[k] * c;
      ys += w * y[k] * s;
      z *= turn;
    }
    // Weighted normal equations [cc cs; cs ss] (a, b) = (yc, ys); the explained part is a yc + b ys.
    const double det = cc * ss - cs * cs;
    return (ss * yc * yc - 2.0 * cs * yc * ys + cc * ys * ys) / det;
  };
  const double resolution = 2.0 * M_PI / (dt * K);
  double best = guess, best_value = -1.0;
  for (double omega = 0.85 * guess; omega <= 1.15 * guess; omega += 0.25 * resolution) {
    const double v = explained(omega);
    if (v > best_value) {
      best_value = v;
      best = omega;
    }
  }
  double lo = best - 0.25 * resolution, hi = best + 0.25 * resolution;
  const double golden = 0.5 * (std::sqrt(5.0) - 1.0);
  double a = hi - golden * (hi - lo), b = lo + golden * (hi - lo);
  double va = explained(a), vb = explained(b);
  while (hi - lo > 1e-10 * guess) {
    if (va > vb) {
      hi = b;
      b = a;
      vb = va;
      a = hi - golden * (hi - lo);
      va = explained(a);
    } else {
      lo = a;
      a = b;
      va = vb;
      b = lo + golden * (hi - lo);
      vb = explained(b);
    }
  }
  return 0.5 * (lo + hi);
}

// The estimator on a known signal (two modes, an image and a weak high mode) with the record length used
// below: its own error must be far below the discretisation errors it measures.
TEST(Frequencies, PeakEstimatorRecoversKnownFrequencies) {
  const double w1 = 1.0, w2 = 6.2669, dt = 2e-3;
  const std::size_t K = static_cast<std::size_t>(8.0 * 2.0 * M_PI / (w1 * dt));
  std::vector<double> y(K);
  for (std::size_t k = 0; k < K; ++k) {
    const double t = k * dt;
    y[k] = std::sin(w1 * t) + 0.16 * std::sin(w2 * t + 0.3) + 0.05 * std::sin(17.55 * t + 1.0);
  }
  const double e1 = relative(peak_frequency(y, dt, 1.02 * w1), w1);
  const double e2 = relative(peak_frequency(y, dt, 0.98 * w2), w2);
  std::printf("peak estimator, 8 periods: relative error %.2e (first), %.2e (second)\n", e1, e2);
  EXPECT_LT(e1, 1e-6);
  EXPECT_LT(e2, 1e-6);
}

struct MeasuredFrequencies {
  double first, second;            // rad/s, of the chain (time-step error removed)
  double first_beam, second_beam;  // rad/s, continuous beam of length (N - 1/2) h
  double omega_dt;                 // first mode's omega dt
};

// Undamped chain set moving by a small transverse velocity of its tip particle (every mode is excited);
// the tip's transverse displacement over 8 periods of the first mode gives both frequencies.
MeasuredFrequencies measure_frequencies(int particles) {
  Chain c;
  c.particles = particles;
  TestRun<2> run(chain_scene(c));
  const BeamConstants b = beam_constants(run.sim, c);
  const double omega1 = first_frequency(b, c);
  run.sim.set_dt(0.9 * run.sim.step_bound(true).lanczos);
  const double dt = run.sim.dt();
  Particles<2>& p = run.sim.particles();
  const std::size_t tip = p.n_owned - 1;
  // Tip amplitude ~ v / omega1 = 1e-6 L: the geometric non-linearity is far below the errors measured.
  p.velocity[tip][1] = 1e-6 * c.length() * omega1;
  const long steps = static_cast<long>(8.0 * 2.0 * M_PI / (omega1 * dt));
  std::vector<double> y(static_cast<std::size_t>(steps));
  for (long n = 0; n < steps; ++n) {
    run.sim.step(false);
    y[static_cast<std::size_t>(n)] = p.position[tip][1];
  }
  const double ratio = (kBeta2 * kBeta2) / (kBeta1 * kBeta1);
  // The central difference runs fast by (omega dt)^2/24; invert its dispersion sin(omega_h dt/2) = omega dt/2.
  auto chain_frequency = [&](double measured) { return 2.0 / dt * std::sin(0.5 * measured * dt); };
  MeasuredFrequencies m{};
  m.first = chain_frequency(peak_frequency(y, dt, omega1));
  m.second = chain_frequency(peak_frequency(y, dt, ratio * omega1));
  m.first_beam = omega1;
  m.second_beam = ratio * omega1;
  m.omega_dt = omega1 * dt;
  return m;
}

TEST(Frequencies, CantileverChainConverges) {
  const std::array<int, 3> sizes{10, 20, 40};
  std::array<double, 3> error1{}, error2{};
  for (std::size_t k = 0; k < sizes.size(); ++k) {
    const MeasuredFrequencies m = measure_frequencies(sizes[k]);
    error1[k] = m.first / m.first_beam - 1.0;
    error2[k] = m.second / m.second_beam - 1.0;
    std::printf(
        "cantilever chain of %2d particles (omega_1 dt %.2e): omega_1 %.6e rad/s (beam %.6e, %+.4f %%), "
        "omega_2 %.6e rad/s (beam %.6e, %+.4f %%)\n",
        sizes[k], m.omega_dt, m.first, m.first_beam, 100.0 * error1[k], m.second, m.second_beam, 100.0 * error2[k]);
  }
  std::array<double, 3> order1{}, order2{};
  for (std::size_t k = 1; k < sizes.size(); ++k) {
    order1[k] = std::log2(std::fabs(error1[k - 1] / error1[k]));
    order2[k] = std::log2(std::fabs(error2[k - 1] / error2[k]));
    std::printf("N %d -> %d: observed order %.2f (first mode), %.2f (second mode)\n", sizes[k - 1], sizes[k], order1[k],
                order2[k]);
    EXPECT_LT(std::fabs(error1[k]), std::fabs(error1[k - 1]));
    EXPECT_LT(std::fabs(error2[k]), std::fabs(error2[k - 1]));
  }
  // Measured: orders 2.1-2.2 (first mode) and 2.0 (second); at N = 40 errors -0.0035 % and -0.079 %. Second
  // order is what measuring L to the tip particle's outer edge buys (point 4); bounds at about twice those.
  EXPECT_GT(order1[2], 1.7);
  EXPECT_GT(order2[2], 1.7);
  EXPECT_LT(std::fabs(error1[2]), 1e-4);
  EXPECT_LT(std::fabs(error2[2]), 1.5e-3);
}

// ---------------------------------------------------------------------------------------------------------
// Elastica: large deflection under a dead tip load.

struct ElasticaCase {
  double alpha;       // P L^2 / (E I)
  double deflection;  // v / L
  double shortening;  // (L - x) / L
  double rotation;    // tip rotation, rad
};

constexpr std::array<ElasticaCase, 4> kElastica{{{1.0, 0.30172, 0.05643, 0.46135},
                                                 {2.0, 0.49346, 0.16064, 0.78175},
                                                 {5.0, 0.71379, 0.38763, 1.21537},
                                                 {10.0, 0.81061, 0.55500, 1.43029}}};

// A slender chain (circular section of a quarter of the particle radius): the tabulated elastica is
// inextensible, and the bonds' axial strain P sin(theta) / (E A) lengthens the chain. Measured at alpha = 10,
// N = 20: v/L +0.21 % with section_size 1, +0.08 % with 0.5, +0.05 % with 0.25 (0.04 % of it discretisation).
void check_elastica(int dimension, const ElasticaCase& e, const std::array<double, 3>& direction) {
  Chain c;
  c.dimension = dimension;
  c.particles = 20;
  c.section_size = 0.25;
  const BeamConstants b = constants_of(c);
  const double L = c.length();
  const double P = e.alpha * b.EI() / (L * L);
  for (int k = 0; k < 3; ++k) c.tip_load[k] = P * direction[k];
  // The loaded chain is stiffer than the straight one, so the damping tuned to the straight chain overdamps
  // it a little: 20 e-foldings still leave a residual far below the tolerances.
  const Relaxed r = dimension == 2 ? relax<2>(c, 20.0) : relax<3>(c, 20.0);
  const double v = r.shape.along.back() / L;
  const double shortening = -r.shape.axial.back() / L;
  const double theta = r.shape.rotation.back();
  const double ev = relative(v, e.deflection), es = relative(shortening, e.shortening);
  const double et = relative(theta, e.rotation);
  std::printf(
      "%dD elastica alpha %4.1f, %d particles, %ld steps: v/L %.5f (%.5f, %+.3f %%), (L-x)/L %.5f (%.5f, "
      "%+.3f %%), tip rotation %.5f rad (%.5f, %+.3f %%); off-plane %.1e L, off-axis rotation %.1e rad; tip "
      "change over the last tenth %.1e L\n",
      dimension, e.alpha, c.particles, r.steps, v, e.deflection, 100.0 * (v / e.deflection - 1.0), shortening,
      e.shortening, 100.0 * (shortening / e.shortening - 1.0), theta, e.rotation, 100.0 * (theta / e.rotation - 1.0),
      r.shape.across.back() / L, r.shape.off_axis_rotation.back(), r.tip_change / L);
  // A co-rotational E-B chain of 20 particles is within 0.04 % of the elastica.
  EXPECT_LT(ev, 2e-3) << "alpha " << e.alpha;
  EXPECT_LT(es, 5e-3) << "alpha " << e.alpha;
  EXPECT_LT(et, 5e-3) << "alpha " << e.alpha;
  EXPECT_LT(r.tip_change / L, 1e-7) << "alpha " << e.alpha;
  EXPECT_LT(r.shape.across.back() / L, 1e-10) << "alpha " << e.alpha;
  // The twist measure's second-order error (see the static test): 1.6e-4 rad at alpha = 2 under a skew load.
  EXPECT_LT(r.shape.off_axis_rotation.back(), 1e-3) << "alpha " << e.alpha;
}

TEST(Elastica, TipLoad2D) {
  for (const ElasticaCase& e : kElastica) check_elastica(2, e, {0.0, 1.0, 0.0});
}

// A skew load in 3D bends the chain in the plane of the load and gives the 2D numbers.
TEST(Elastica, TipLoad3DSkew) { check_elastica(3, kElastica[1], {0.0, 0.6, -0.8}); }

}  // namespace

// Speed against error: runs beam validation cases over a ladder of resolutions and time steps and writes
// DIR/accuracy.csv (case, law, particles, dt fraction, error, wall seconds) and a Markdown table on stdout.
// bench/accuracy/plot.py turns the CSV into accuracy.png. See docs/validation.md.
//
//   numfrac_accuracy [--out DIR] [--quick]
//
// Cases, for a cantilever chain of N particles (length L = 1 m, circular section of radius 0.02 m):
//   static_tip   tip load, damped to rest: tip deflection against P L^3/(3 E I) (+ P L/(kappa G A) Timoshenko)
//   frequency_1  free vibration: first frequency against (1.87510)^2 sqrt(E I / (rho A L_eff^4)),
//                L_eff = (N - 1/2) h for equal lumped masses (docs/validation.md)
//   elastica_5   large deflection, alpha = P L^2 / (E I) = 5: v/L against 0.71379
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "io/scene_reader.hpp"
#include "run/simulation.hpp"
#include "scene/builder.hpp"

namespace {

using namespace numfrac;
using Clock = std::chrono::steady_clock;

constexpr double kLength = 1.0;          // m
constexpr double kSectionRadius = 0.02;  // m
constexpr double kYoung = 1.0e9;         // Pa (sets E_b through the calibration)
constexpr double kDensity = 1000.0;      // kg/m^3

struct Row {
  std::string case_name, law;
  int particles;
  double dt_fraction, error, wall_seconds;
};

std::string chain_scene(int n, const std::string& law, double tip_force, double damping) {
  const double h = kLength / (n - 1);
  char buf[2048];
  std::snprintf(buf, sizeof buf, R"(dimension = 2
[materials.beam]
density = %.17g
young = %.17g
poisson = 0.3
damping = %.17g
[lattice]
type = "triangular"
spacing = %.17g
[geometry]
shape = { type = "box", min = [0.0, 0.0], max = [%.17g, %.17g] }
[bonding]
law = "%s"
section = "circular"
section_size = %.17g
beam_poisson = 0.3
[groups.clamp]
region = { type = "box", min = [-1.0, -1.0], max = [%.17g, 1.0] }
fixed = true
[groups.tip]
region = { type = "box", min = [%.17g, -1.0], max = [2.0, 1.0] }
force = [0.0, %.17g]
[time]
dt = "auto"
steps = 1
[output]
snapshots = false
)",
                kDensity, kYoung, damping, h, kLength + 1e-9, 0.3 * h, law.c_str(), kSectionRadius / (0.5 * h), 0.1 * h,
                kLength - 0.1 * h, tip_force);
  return buf;
}

struct BeamProperties {
  double EI, GA_kappa, mass_per_length, spacing;
};

BeamProperties properties(const Body<2>& body, int n) {
  const BondCalibration& c = body.calibration[0];
  const double h = kLength / (n - 1);
  const BeamSection s = BeamSection::of(SectionShape::circular, c.section_size, h, 0.3);
  return {c.beam_young * s.inertia, s.kappa * c.beam_young / (2.0 * 1.3) * s.area, body.particles.mass[0] / h, h};
}

double first_mode_omega(const BeamProperties& b, double length) {
  const double beta = 1.87510 / length;
  return beta * beta * std::sqrt(b.EI / b.mass_per_length);
}

// Damped relaxation under the tip load until the tip deflection stops changing; returns (v, x) of the tip.
std::pair<double, double> relax(Simulation<2>& sim, std::size_t tip, double omega1) {
  sim.set_dt(0.5 * sim.step_bound(true).lanczos);
  double previous = 0.0;
  const long check_every = std::max<long>(200, static_cast<long>(0.5 / (omega1 * sim.dt())));
  for (long n = 1; n <= 4000000; ++n) {
    sim.step(false);
    if (n % check_every == 0) {
      const double v = sim.particles().position[tip][1];
      if (std::fabs(v - previous) <= 1e-14 * std::fabs(v) + 1e-300) break;
      previous = v;
    }
  }
  const auto& x = sim.particles().position[tip];
  return {x[1], x[0]};
}

std::size_t tip_index(const Particles<2>& p) {
  std::size_t tip = 0;
  for (std::size_t a = 0; a < p.n_owned; ++a)
    if (p.position[a][0] > p.position[tip][0]) tip = a;
  return tip;
}

Row static_tip(int n, const std::string& law) {
  const auto t0 = Clock::now();
  // Probe the beam properties first, then load it to a deflection of 1e-6 L (geometric non-linearity ~1e-12).
  const Scene probe_scene = read_scene_text(chain_scene(n, law, 0.0, 0.0), "accuracy");
  const BeamProperties b = properties(build_body<2>(probe_scene), n);
  const double P = 1e-6 * 3.0 * b.EI / (kLength * kLength);
  const double omega1 = first_mode_omega(b, kLength);
  const Scene scene = read_scene_text(chain_scene(n, law, -P, 2.0 * omega1), "accuracy");
  Simulation<2> sim(scene, build_body<2>(scene));
  const std::size_t tip = tip_index(sim.particles());
  const double v = -relax(sim, tip, omega1).first;
  const double reference =
      P * std::pow(kLength, 3) / (3.0 * b.EI) + (law == "timoshenko" ? P * kLength / b.GA_kappa : 0.0);
  return {"static_tip",
          law,
          n,
          0.5,
          std::fabs(v - reference) / reference,
          std::chrono::duration<double>(Clock::now() - t0).count()};
}

Row elastica(int n, double alpha, double expected) {
  const auto t0 = Clock::now();
  const Scene probe_scene = read_scene_text(chain_scene(n, "euler_bernoulli", 0.0, 0.0), "accuracy");
  const BeamProperties b = properties(build_body<2>(probe_scene), n);
  const double P = alpha * b.EI / (kLength * kLength);
  const double omega1 = first_mode_omega(b, kLength);
  const Scene scene = read_scene_text(chain_scene(n, "euler_bernoulli", -P, 2.0 * omega1), "accuracy");
  Simulation<2> sim(scene, build_body<2>(scene));
  const std::size_t tip = tip_index(sim.particles());
  const double v = -relax(sim, tip, omega1).first / kLength;
  return {"elastica_" + std::to_string(static_cast<int>(alpha)),
          "euler_bernoulli",
          n,
          0.5,
          std::fabs(v - expected) / expected,
          std::chrono::duration<double>(Clock::now() - t0).count()};
}

Row frequency(int n, double dt_fraction) {
  const auto t0 = Clock::now();
  const Scene scene = read_scene_text(chain_scene(n, "euler_bernoulli", 0.0, 0.0), "accuracy");
  Simulation<2> sim(scene, build_body<2>(scene));
  const BeamProperties b = properties(sim.body(), n);
  const double length = (n - 0.5) * b.spacing;
  const double omega_ref = first_mode_omega(b, length);
  sim.set_dt(dt_fraction * sim.step_bound(true).lanczos);
  // Start from the static tip-load shape (mostly the first mode): positions and node rotations of the cubic.
  Particles<2>& p = sim.particles();
  const double amplitude = 1e-6 * kLength;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    const double x = p.position[a][0] / kLength;
    p.position[a][1] += amplitude * 0.5 * x * x * (3.0 - x);
    p.orientation[a] = amplitude / kLength * 1.5 * x * (2.0 - x);
  }
  const std::size_t tip = tip_index(p);
  // Period from 40 upward zero crossings of the tip displacement (linear interpolation in time).
  const double period_guess = 2.0 * M_PI / omega_ref;
  const long max_steps = static_cast<long>(60.0 * period_guess / sim.dt());
  double previous = p.position[tip][1], first_crossing = -1.0, last_crossing = 0.0;
  int crossings = 0;
  for (long k = 0; k < max_steps && crossings < 41; ++k) {
    sim.step(false);
    const double now = p.position[tip][1];
    if (previous < 0.0 && now >= 0.0) {
      const double t = sim.time() - sim.dt() * now / (now - previous);
      if (first_crossing < 0.0) first_crossing = t;
      last_crossing = t;
      ++crossings;
    }
    previous = now;
  }
  const double omega = 2.0 * M_PI * (crossings - 1) / (last_crossing - first_crossing);
  return {"frequency_1",
          "euler_bernoulli",
          n,
          dt_fraction,
          std::fabs(omega - omega_ref) / omega_ref,
          std::chrono::duration<double>(Clock::now() - t0).count()};
}

}  // namespace

int main(int argc, char** argv) {
  std::string out_dir = "bench/accuracy/results";
  bool quick = false;
  for (int k = 1; k < argc; ++k) {
    const std::string a = argv[k];
    if (a == "--out" && k + 1 < argc) out_dir = argv[++k];
    else if (a == "--quick") quick = true;
    else {
      std::fprintf(stderr, "usage: numfrac_accuracy [--out DIR] [--quick]\n");
      return 2;
    }
  }
  std::filesystem::create_directories(out_dir);
  const std::vector<int> ladder = quick ? std::vector<int>{5, 10} : std::vector<int>{5, 10, 20, 40};
  std::vector<Row> rows;
  for (const std::string law : {"euler_bernoulli", "timoshenko"})
    for (int n : ladder) rows.push_back(static_tip(n, law));
  for (int n : ladder)
    for (double f : quick ? std::vector<double>{0.5} : std::vector<double>{0.1, 0.3, 0.9})
      rows.push_back(frequency(n, f));
  for (int n : ladder) rows.push_back(elastica(n, 5.0, 0.71379));

  const std::string csv_path = out_dir + "/accuracy.csv";
  std::ofstream csv(csv_path);
  csv << "case,law,particles,dt_fraction,relative_error,wall_seconds\n";
  std::printf("| case | law | particles | dt / dt_c | relative error | wall s |\n|---|---|---|---|---|---|\n");
  for (const Row& r : rows) {
    char line[256];
    std::snprintf(line, sizeof line, "%s,%s,%d,%.3g,%.6e,%.6g\n", r.case_name.c_str(), r.law.c_str(), r.particles,
                  r.dt_fraction, r.error, r.wall_seconds);
    csv << line;
    std::printf("| %s | %s | %d | %.3g | %.3e | %.3g |\n", r.case_name.c_str(), r.law.c_str(), r.particles,
                r.dt_fraction, r.error, r.wall_seconds);
  }
  std::printf("\nwritten: %s\n", csv_path.c_str());
  return csv ? 0 : 1;
}

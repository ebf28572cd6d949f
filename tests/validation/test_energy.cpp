// Energy (docs/validation.md): an undamped vibrating lattice keeps its total energy bounded with no
// drift over 1e5 steps; with damping, gravity, clamps and driven boundaries the ledger
// E_kin + E_el + W_damp - W_ext = E_0 closes to 1e-6.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "support/scenes.hpp"

using namespace numfrac;
using namespace numfrac::testing;

namespace {

// Least-squares slope of y(x).
double slope(const std::vector<double>& x, const std::vector<double>& y) {
  double mx = 0, my = 0;
  for (std::size_t k = 0; k < x.size(); ++k) {
    mx += x[k];
    my += y[k];
  }
  mx /= double(x.size());
  my /= double(y.size());
  double sxy = 0, sxx = 0;
  for (std::size_t k = 0; k < x.size(); ++k) {
    sxy += (x[k] - mx) * (y[k] - my);
    sxx += (x[k] - mx) * (x[k] - mx);
  }
  return sxy / sxx;
}

TEST(Energy, UndampedLatticeBoundedNoDrift1e5Steps) {
  TestRun<2> run(plate_2d(false));
  const StepBound bound = run.sim.step_bound(true);
  run.sim.set_dt(0.3 * bound.lanczos);
  // Strain amplitude ~1e-4: a genuinely (weakly) non-linear vibration.
  shake(run.sim.particles(), 1e-4 * std::sqrt(1.0e9 / 910.0), 1e-2);
  const int steps = 100000, every = 100;
  std::vector<double> t, relative_error;
  double energy0 = 0.0, amplitude = 0.0;
  for (int n = 0; n < steps; ++n) {
    run.sim.step(n % every == 0);
    if (n % every == 0) {
      const EnergyLedger& l = run.sim.ledger();
      if (n == 0) energy0 = l.initial_total;
      const double e = (l.kinetic() + l.elastic - energy0) / energy0;
      t.push_back(l.time);
      relative_error.push_back(e);
      amplitude = std::max(amplitude, std::fabs(e));
    }
  }
  const double drift_over_run = slope(t, relative_error) * t.back();
  std::printf("undamped 2D lattice, %d steps at 0.3 dt_c: energy error amplitude %.3e, drift over the run %.3e\n",
              steps, amplitude, drift_over_run);
  // The leapfrog energy K + U is exact for linear forces; the geometric non-linearity at strain 1e-4 leaves an
  // O((omega dt)^2) error (measured: 3.9e-6 at 0.3 dt_c, 6.7e-7 at 0.15 dt_c over 1e5 steps): bounded, no trend.
  EXPECT_LT(amplitude, 2e-5);
  EXPECT_LT(std::fabs(drift_over_run), 2e-5);
}

TEST(Energy, UndampedLattice3DBounded) {
  TestRun<3> run(block_3d(false));
  const StepBound bound = run.sim.step_bound(true);
  run.sim.set_dt(0.5 * bound.lanczos);
  shake(run.sim.particles(), 1e-4 * std::sqrt(3.0e9 / 2500.0), 1e-1);
  double energy0 = 0.0, amplitude = 0.0;
  for (int n = 0; n < 20000; ++n) {
    run.sim.step(n % 50 == 0);
    const EnergyLedger& l = run.sim.ledger();
    if (n == 0) energy0 = l.initial_total;
    amplitude = std::max(amplitude, std::fabs(l.kinetic() + l.elastic - energy0) / energy0);
  }
  std::printf("undamped 3D block, 20000 steps at 0.5 dt_c: energy error amplitude %.3e\n", amplitude);
  EXPECT_LT(amplitude, 2e-5);
}

// Damping + gravity + a clamp: the ledger closes to 1e-6 throughout, and the body comes to rest.
template <int D>
void damped_ledger_closes(const std::string& toml, const std::string& gravity, int steps) {
  TestRun<D> run(toml, {"gravity=" + gravity});
  const StepBound bound = run.sim.step_bound(true);
  run.sim.set_dt(0.5 * bound.lanczos);
  double worst = 0.0;
  for (int n = 0; n < steps; ++n) {
    run.sim.step(n % 20 == 0 || n + 1 == steps);
    worst = std::max(worst, run.sim.ledger().relative_imbalance());
  }
  const EnergyLedger& l = run.sim.ledger();
  std::printf(
      "%dD damped ledger: worst relative imbalance %.3e; final W_ext %.4e J, W_damp %.4e J, E_el %.4e J, "
      "E_kin %.3e J\n",
      D, worst, l.external_work, l.damping_dissipated, l.elastic, l.kinetic());
  EXPECT_LT(worst, 1e-6);
  EXPECT_GT(l.damping_dissipated, 0.1 * l.external_work);  // damping did real work
  EXPECT_LT(l.kinetic(), 1e-2 * l.elastic);                // and the body is close to rest
}

TEST(Energy, DampedLedgerCloses2D) { damped_ledger_closes<2>(plate_2d(true, 2000.0), "[0.0, -9.81]", 20000); }

TEST(Energy, DampedLedgerCloses3D) { damped_ledger_closes<3>(block_3d(true, 5000.0), "[0.0, 0.0, -9.81]", 6000); }

// A sinusoidally driven boundary and an applied force: boundary work enters the ledger.
TEST(Energy, DrivenBoundaryLedgerCloses) {
  const std::string extra = R"(
[groups.shaker]
region = { type = "box", min = [1.1, -1.0], max = [2.0, 2.0] }
velocity = [0.0, 0.0]
velocity_amplitude = [0.0, 0.01]
frequency = 200.0
[groups.push]
region = { type = "disc", center = [0.6, 0.35], radius = 0.15 }
force = [1000.0, 0.0]
)";
  TestRun<2> run(plate_2d(true, 200.0, 0.2, extra));
  const StepBound bound = run.sim.step_bound(true);
  run.sim.set_dt(0.5 * bound.lanczos);
  double worst = 0.0;
  for (int n = 0; n < 20000; ++n) {
    run.sim.step(n % 20 == 0);
    worst = std::max(worst, run.sim.ledger().relative_imbalance());
  }
  std::printf("driven 2D plate: worst relative imbalance %.3e, W_ext %.4e J\n", worst, run.sim.ledger().external_work);
  EXPECT_GT(std::fabs(run.sim.ledger().external_work), 0.0);
  EXPECT_LT(worst, 1e-6);
}

}  // namespace

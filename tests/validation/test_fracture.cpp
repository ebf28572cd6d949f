// Fracture (issue 4): the elliptical criterion per bond, breaks on the state of step n applied together, the
// event log, and the energy ledger of a fracturing run.
#include <gtest/gtest.h>

#include <omp.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "physics/fracture.hpp"
#include "support/scenes.hpp"

using namespace numfrac;
using namespace numfrac::testing;

namespace {

// A straight chain of simple cubic sites along x (3D shear beams), strengths sigma0 and tau0.
std::string chain_3d(int particles, double sigma0, double tau0, const std::string& extra) {
  return "\ndimension = 3\n" +
         rock("tensile_strength = " + std::to_string(sigma0) + "\nshear_strength = " + std::to_string(tau0) + "\n") +
         lattice_table("simple_cubic", "0.01") +
         box_geometry("-0.001, -0.001, -0.001", std::to_string(0.01 * (particles - 1) + 0.001) + ", 0.001, 0.001") +
         "[time]\ndt = 1.0e-7\nsteps = 100\n" + no_snapshots() + extra;
}

// Groups of a two-particle chain: particle 0 fixed, particle 1 driven at `velocity` (m/s, the array's elements).
std::string anchored_and_pulled(const std::string& velocity) {
  return fixed_group("anchor", "-1.0, -1.0, -1.0", "0.001, 1.0, 1.0") +
         "[groups.pull]\nregion = { type = \"box\", min = [0.005, -1.0, -1.0], max = [1.0, 1.0, 1.0] }\nvelocity = [" +
         velocity + "]\n";
}

}  // namespace

// The criterion alone, on hand-made loads: a bond loaded by a force P at angle phi to its axis (tension plus
// shear, no moments) fails at P* = A / sqrt(cos^2 phi / sigma0^2 + sin^2 phi / tau0^2), the ellipse.
TEST(Fracture, CriterionLiesOnTheEllipseOverALoadAngleSweep) {
  const StressSection section{2.0e-4, 1.0e-9, 2.0e-9, 0.01};
  const BondStrength strength{3.0e6, 1.2e6};
  const Vec3 axis{0.6, 0.8, 0.0}, normal{-0.8, 0.6, 0.0};
  for (int k = 0; k <= 18; ++k) {
    const double phi = M_PI / 2.0 * k / 18.0;
    const double exact = section.area / std::sqrt(std::pow(std::cos(phi) / strength.tensile, 2) +
                                                  std::pow(std::sin(phi) / strength.shear, 2));
    BondResult<3> r;
    r.force_j = -exact * (std::cos(phi) * axis + std::sin(phi) * normal);  // pulls j back: the bond is in tension
    const BondStress stress = bond_stress<3>(r, axis, section);
    EXPECT_NEAR(failure_measure(stress, strength), 1.0, 1e-12) << "phi = " << phi;
    EXPECT_EQ(tensile_mode(stress, strength), std::cos(phi) / strength.tensile >= std::sin(phi) / strength.shear);
  }
  // Compression alone never breaks a bond; with shear it fails on tau = tau0 whatever the compression.
  BondResult<3> r;
  r.force_j = 1e9 * axis;
  EXPECT_EQ(failure_measure(bond_stress<3>(r, axis, section), strength), 0.0);
  r.force_j = r.force_j + strength.shear * section.area * normal;
  EXPECT_NEAR(failure_measure(bond_stress<3>(r, axis, section), strength), 1.0, 1e-12);
  // A bending moment M adds M c / I to the axial stress; a twist T adds T c / J to the shear stress.
  BondResult<3> bent;
  bent.torque_i = Vec3{0.0, 0.0, 2.0};
  bent.torque_j = Vec3{0.0, 0.0, -1.0} + 3.0 * axis;
  const BondStress s = bond_stress<3>(bent, axis, section);
  const Vec3 bend_j = bent.torque_j - dot(bent.torque_j, axis) * axis;
  EXPECT_NEAR(s.normal, std::max(2.0, norm(bend_j)) * section.fiber / section.inertia, 1e-6);
  EXPECT_NEAR(s.shear, 3.0 * section.fiber / section.torsion, 1e-6);
}

// Through the whole step: a bond stretched at constant speed v breaks at the first step n with
// k_n v n dt / A >= sigma0, and the event log records that state.
TEST(Fracture, PulledBondBreaksAtTheAnalyticStep) {
  const double sigma0 = 2.0e6, speed = 0.01;
  TestRun<3> run(chain_3d(2, sigma0, 1e12, anchored_and_pulled("0.01, 0.0, 0.0")));
  ASSERT_EQ(run.sim.bonds().size(), 1u);
  run.sim.set_dt(1.0e-7);
  const double area = M_PI * 0.005 * 0.005;  // circle of the particle radius
  const double k_n = run.sim.body().bond_types[0].beam.k_n;
  const auto expected_step = static_cast<std::int64_t>(std::ceil(sigma0 * area / (k_n * speed * 1.0e-7)));
  std::vector<BreakEvent> events;
  for (int n = 0; n < 2 * expected_step && events.empty(); ++n) {
    run.sim.step(false);
    events = run.sim.take_events();
  }
  ASSERT_EQ(events.size(), 1u);
  std::printf("pulled bond: broke at step %lld, analytic %lld, sigma = %.6g Pa (sigma0 %.6g)\n",
              static_cast<long long>(events[0].step), static_cast<long long>(expected_step), events[0].normal_stress,
              sigma0);
  EXPECT_LE(std::llabs(events[0].step - expected_step), 1);  // rounding of n at the threshold
  EXPECT_TRUE(events[0].tensile);
  EXPECT_NEAR(events[0].normal_stress / sigma0, 1.0, 1e-3);
  EXPECT_LT(events[0].shear_stress, 1e-9 * sigma0);
  EXPECT_EQ(run.sim.live_bonds(), 0u);
}

// The same through the step, at any load angle: each break is on the ellipse to within one step's load increment.
TEST(Fracture, BreaksOnTheEllipseAtEveryLoadAngle) {
  const double sigma0 = 2.0e6, tau0 = 1.0e6;
  for (int k = 0; k <= 6; ++k) {
    const double phi = M_PI / 2.0 * k / 6.0;
    const std::string velocity =
        std::to_string(0.01 * std::cos(phi)) + ", " + std::to_string(0.01 * std::sin(phi)) + ", 0.0";
    TestRun<3> run(chain_3d(2, sigma0, tau0, anchored_and_pulled(velocity)));
    run.sim.set_dt(1.0e-8);
    std::vector<BreakEvent> events;
    for (int n = 0; n < 2000000 && events.empty(); ++n) {
      run.sim.step(false);
      events = run.sim.take_events();
    }
    ASSERT_EQ(events.size(), 1u) << "phi = " << phi;
    const double measure = failure_measure({events[0].normal_stress, events[0].shear_stress}, {sigma0, tau0});
    std::printf("load angle %4.1f deg: broke at step %lld, sigma/sigma0 %.4f, tau/tau0 %.4f, measure %.6f, %s\n",
                phi * 180.0 / M_PI, static_cast<long long>(events[0].step), events[0].normal_stress / sigma0,
                events[0].shear_stress / tau0, measure, events[0].tensile ? "tension" : "shear");
    // The break was decided on the bond pass's measure (the lanes kernel) and the event's stresses come from
    // the reference formula: the same arithmetic up to round-off.
    EXPECT_GE(measure, 1.0 - 1e-12);
    EXPECT_LT(measure, 1.0 + 2e-3);  // the loads grow by < 1e-3 of themselves per step here
    EXPECT_EQ(events[0].tensile, events[0].normal_stress / sigma0 >= events[0].shear_stress / tau0);
  }
}

// A chain pre-stretched to 60% of its strength, cut in the middle: the unloading wave runs out at the bar
// speed c = L sqrt(k_n / m), the released particles move at eps c, nothing ahead of the front moves, no other
// bond breaks (also after the reflections) and the ledger, with the cut bond's energy, closes.
TEST(Fracture, CutPrestressedChainSendsACleanUnloadingWaveAndNoSpuriousBreaks) {
  const int n = 81;
  const double sigma0 = 2.0e6;
  TestRun<3> run(chain_3d(n, sigma0, 1e12,
                          fixed_group("ends", "-1.0, -1.0, -1.0", "0.001, 1.0, 1.0") +
                              fixed_group("far_end", "0.799, -1.0, -1.0", "1.0, 1.0, 1.0")));
  ASSERT_EQ(run.sim.bonds().size(), std::size_t(n - 1));
  Particles<3>& p = run.sim.particles();
  const double area = M_PI * 0.005 * 0.005, k_n = run.sim.body().bond_types[0].beam.k_n, L = 0.01;
  const double strain = 0.6 * sigma0 * area / (k_n * L);
  for (std::size_t a = 0; a < p.n_owned; ++a) p.position[a][0] *= 1.0 + strain;
  const double mass = p.mass[0], c = L * std::sqrt(k_n / mass);
  const StepBound bound = run.sim.step_bound(true);
  const double dt = 0.2 * bound.lanczos;
  run.sim.set_dt(dt);
  std::size_t cut = 0;
  for (std::size_t k = 0; k < run.sim.bonds().size(); ++k)
    if (run.sim.bonds().gid_i(run.sim.particles(), k) == n / 2 - 1 ||
        run.sim.bonds().gid_j(run.sim.particles(), k) == n / 2 - 1)
      cut = k;
  run.sim.step(true);
  run.sim.break_bond(cut);
  const double x_cut = 0.5 * (p.position[run.sim.bonds().i[cut]][0] + p.position[run.sim.bonds().j[cut]][0]);
  // Run until the front is 3/4 of the way to the ends.
  const int steps = static_cast<int>(0.75 * (n / 2) * L / (c * dt));
  double worst_imbalance = 0.0;
  for (int s = 1; s < steps; ++s) {
    run.sim.step(true);
    worst_imbalance = std::max(worst_imbalance, std::fabs(run.sim.ledger().relative_imbalance()));
  }
  const double front = c * steps * dt;
  double behind = 0.0, ahead = 0.0;
  int behind_count = 0;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    const double distance = std::fabs(p.position[a][0] - x_cut);
    const double outward = (p.position[a][0] > x_cut ? 1.0 : -1.0) * p.velocity[a][0];
    if (distance > 0.2 * front && distance < 0.6 * front) {
      behind += outward;
      ++behind_count;
    }
    if (distance > 1.3 * front) ahead = std::max(ahead, std::fabs(p.velocity[a][0]));
  }
  behind /= behind_count;
  std::printf(
      "cut chain: %d steps, released speed %.5g m/s vs eps c = %.5g (ratio %.4f), ahead of the front %.3g m/s, "
      "ledger %.2e\n",
      steps, behind, strain * c, behind / (strain * c), ahead, worst_imbalance);
  EXPECT_NEAR(behind / (strain * c), 1.0, 0.05);
  EXPECT_LT(ahead, 1e-3 * strain * c);
  EXPECT_EQ(run.sim.live_bonds(), std::size_t(n - 2));
  EXPECT_LT(worst_imbalance, 1e-3);
  // Let the waves reflect off the fixed ends for a while: the chain only unloads, nothing else breaks.
  for (int s = 0; s < 20 * steps; ++s) run.sim.step(s % 50 == 0);
  EXPECT_EQ(run.sim.live_bonds(), std::size_t(n - 2));
  EXPECT_LT(std::fabs(run.sim.ledger().relative_imbalance()), 1e-3);
}

namespace {

struct TornPlate {
  std::vector<BreakEvent> events;  // in the order of the steps
  double worst_imbalance = 0.0;    // of the ledger, every 10 steps
  std::size_t most_in_a_step = 0;  // breaks
  std::size_t particles = 0;
};

// A disordered 2D plate (strengths 1 MPa, disorder 0.5) pulled apart at 0.5 m/s by its end columns for 4000
// steps on `threads` threads; `fracture` is a last --set of the [fracture] table.
TornPlate torn_plate(int threads, const std::string& fracture) {
  const std::string extra = R"(
[groups.left]
region = { type = "box", min = [-1.0, -1.0], max = [0.001, 2.0] }
velocity = [-0.5, 0.0]
[groups.right]
region = { type = "box", min = [1.199, -1.0], max = [2.0, 2.0] }
velocity = [0.5, 0.0]
)";
  omp_set_num_threads(threads);
  TestRun<2> run(plate_2d(false, 50.0, 0.2, extra),
                 {"materials.ice.tensile_strength=1.0e6", "materials.ice.shear_strength=1.0e6",
                  "materials.ice.strength_disorder=0.5", fracture});
  run.sim.set_dt(0.3 * run.sim.step_bound(true).lanczos);
  TornPlate out;
  for (int s = 0; s < 4000; ++s) {
    run.sim.step(s % 10 == 0);
    if (s % 10 == 0) {
      out.worst_imbalance = std::max(out.worst_imbalance, std::fabs(run.sim.ledger().relative_imbalance()));
    }
    const std::vector<BreakEvent> now = run.sim.take_events();
    out.most_in_a_step = std::max(out.most_in_a_step, now.size());
    out.events.insert(out.events.end(), now.begin(), now.end());
  }
  out.particles = run.sim.particles().n_owned;
  omp_set_num_threads(1);
  return out;
}

// The same bonds broke at the same steps under the same stress.
void expect_same_breaks(const std::vector<BreakEvent>& one, const std::vector<BreakEvent>& two) {
  ASSERT_EQ(one.size(), two.size());
  for (std::size_t k = 0; k < one.size(); ++k) {
    EXPECT_EQ(one[k].step, two[k].step);
    EXPECT_EQ(one[k].gid_i, two[k].gid_i);
    EXPECT_EQ(one[k].gid_j, two[k].gid_j);
    EXPECT_EQ(one[k].normal_stress, two[k].normal_stress);
  }
}

}  // namespace

// A disordered 2D plate torn apart: the ledger closes to 1e-3 throughout, and which bonds break, when, does
// not depend on the number of threads (all criteria read step n; the breaks are applied together).
TEST(Fracture, TornDisorderedPlateLedgerClosesAndBreaksAreThreadIndependent) {
  const TornPlate one = torn_plate(1, "fracture.seed=7"), two = torn_plate(2, "fracture.seed=7");
  std::printf("torn plate: %zu bonds broke, first at step %lld, ledger %.2e (1 thread) %.2e (2 threads)\n",
              one.events.size(), one.events.empty() ? -1LL : static_cast<long long>(one.events[0].step),
              one.worst_imbalance, two.worst_imbalance);
  ASSERT_GT(one.events.size(), 20u);
  EXPECT_LT(one.worst_imbalance, 1e-5);  // issue asks 1e-3; measured 5.7e-7 (the break keeps the leapfrog ledger exact)
  expect_same_breaks(one.events, two.events);
}

namespace {

struct Brazilian {
  double peak = 0.0, last = 0.0;  // N, platen load
  double strength = 0.0;          // Pa, 2 P_max / (pi D t)
  double central = 0.0;           // fraction of the breaks within |x| < 0.1 D
  std::size_t breaks = 0;
  double worst_imbalance = 0.0;
};

// Runs a shipped Brazilian scene to end_time; the platens are the walls "bottom" and "top" (name order), the
// load axis the last one. t: the slab thickness (2D: lattice.thickness; 3D: the particles' volume over the
// disc's face area).
template <int D>
Brazilian brazilian(const std::string& file, double end_time, double diameter) {
  const Scene scene = read_scene_file(std::string(NUMFRAC_SOURCE_DIR) + "/scenes/" + file);
  Simulation<D> sim(scene, build_body<D>(scene));
  sim.set_dt(0.5 * sim.step_bound(true).lanczos);
  const auto steps = static_cast<int>(end_time / sim.dt());
  Brazilian out;
  std::size_t central = 0;
  for (int n = 0; n < steps; ++n) {
    sim.step(n % 20 == 0);
    if (n % 20 == 0) out.worst_imbalance = std::max(out.worst_imbalance, std::fabs(sim.ledger().relative_imbalance()));
    out.last = sim.wall_forces()[1][D - 1];
    out.peak = std::max(out.peak, out.last);
    for (const BreakEvent& e : sim.take_events()) {
      ++out.breaks;
      central += std::fabs(e.position[0]) < 0.1 * diameter ? 1 : 0;
    }
  }
  double thickness = scene.lattice.thickness;
  if (D == 3) {
    double volume = 0.0;
    for (std::size_t a = 0; a < sim.particles().n_owned; ++a)
      volume += sim.particles().mass[a] / scene.materials[0].density;
    thickness = volume / (M_PI * 0.25 * diameter * diameter);
  }
  out.strength = 2.0 * out.peak / (M_PI * diameter * thickness);
  out.central = out.breaks ? double(central) / double(out.breaks) : 0.0;
  std::printf(
      "brazilian %dD (%s): %d steps, P_max %.4g N, final %.3g N, sigma_t = %.4g Pa = %.3f sigma0, %zu breaks, "
      "%.0f%% within |x| < 0.1 D, ledger %.1e\n",
      D, file.c_str(), steps, out.peak, out.last, out.strength, out.strength / 1.0e7, out.breaks, 100.0 * out.central,
      out.worst_imbalance);
  return out;
}

}  // namespace

// The shipped Brazilian tests, to just after failure: the platen load rises, peaks and drops (brittle
// failure), the breaks gather in a central band along the loaded diameter (the splitting crack), the ledger
// closes, and the tensile strength 2 P / (pi D t) stands in the measured relation to the bond strength
// sigma0 = 1e7 Pa (docs/models/fracture.md). A lattice's strength depends on its resolution (2D: 0.64 sigma0
// at spacing 0.04 m, measured), so these pin the values at the shipped resolutions.
TEST(Fracture, BrazilianDiscSplitsAlongTheLoadedDiameter) {
  const Brazilian b = brazilian<2>("brazilian_2d.toml", 0.01, 1.0);  // D = 1 m, 50 particles across
  ASSERT_GT(b.breaks, 50u);
  EXPECT_LT(b.last, 0.2 * b.peak);  // it failed: the load dropped
  EXPECT_GT(b.central, 0.4);        // 20% of the width holds most breaks
  EXPECT_NEAR(b.strength / 1.0e7, 0.47, 0.05);
  EXPECT_LT(b.worst_imbalance, 1e-3);
}

TEST(Fracture, BrazilianDisc3DSplitsAlongTheLoadedDiameter) {
  const Brazilian b = brazilian<3>("brazilian_3d.toml", 0.007, 0.2);  // D = 0.2 m, 20 particles across
  ASSERT_GT(b.breaks, 50u);
  EXPECT_LT(b.last, 0.2 * b.peak);
  EXPECT_GT(b.central, 0.7);  // measured 90%: a clean central crack
  EXPECT_NEAR(b.strength / 1.0e7, 0.355, 0.05);
  EXPECT_LT(b.worst_imbalance, 1e-3);
}

// (b) The particle-averaged stress under a homogeneous strain (affine, no node rotation: an equilibrium of
// these centrosymmetric lattices), at the particle nearest the centre, against a plain lattice sum over the
// neighbour directions n: bond force k_n L (n.eps.n) n + k_s L (eps n - (n.eps.n) n), k_s = 2 k_bend / L^2,
// S = (1/2V) sum L n (x) f. In 2D the triangular lattice is isotropic, and S is also the plane-stress Hooke
// stress of the calibrated E and nu; FCC is cubic (its C44 is not E / (2 (1 + nu)): the calibration matches an
// isotropic average), so 3D is checked against the lattice sum only.
TEST(Fracture, ParticleAveragedStressUnderHomogeneousStrain) {
  auto check = [](auto tag, const std::string& toml, const std::array<double, 9>& strain,
                  const std::vector<std::array<double, 3>>& directions) {
    constexpr int D = decltype(tag)::value;
    TestRun<D> run(toml);
    Particles<D>& p = run.sim.particles();
    Vec<D> centre{};
    for (std::size_t a = 0; a < p.n_owned; ++a) centre += (1.0 / double(p.n_owned)) * p.position[a];
    for (std::size_t a = 0; a < p.n_owned; ++a) {
      const Vec<D> x = p.position[a] - centre;
      for (int r = 0; r < D; ++r)
        for (int c = 0; c < D; ++c) p.position[a][r] += strain[3 * r + c] * x[c];
    }
    run.sim.compute_bond_forces(false);
    const auto& stress = run.sim.compute_particle_stresses();
    std::size_t inner = 0;  // the particle nearest the centre: all its neighbours are there
    for (std::size_t a = 0; a < p.n_owned; ++a)
      if (norm(p.position[a] - centre) < norm(p.position[inner] - centre)) inner = a;
    const Beam& beam = run.sim.body().bond_types[0].beam;
    const double L = run.scene.lattice.spacing, k_s = 2.0 * beam.k_bend / (L * L);
    const double volume = p.mass[inner] / run.scene.materials[0].density;
    std::array<double, 9> lattice_sum{};
    for (const auto& n : directions) {
      std::array<double, 3> eps_n{};
      double stretch = 0.0;
      for (int r = 0; r < D; ++r)
        for (int c = 0; c < D; ++c) eps_n[r] += strain[3 * r + c] * n[c];
      for (int r = 0; r < D; ++r) stretch += n[r] * eps_n[r];
      for (int r = 0; r < D; ++r)
        for (int c = 0; c < D; ++c)
          lattice_sum[3 * r + c] +=
              0.5 / volume * L * n[r] * (beam.k_n * L * stretch * n[c] + k_s * L * (eps_n[c] - stretch * n[c]));
    }
    const double young = run.sim.body().calibration[0].predicted_young,
                 nu = run.sim.body().calibration[0].predicted_poisson;
    double trace = 0.0;
    for (int r = 0; r < D; ++r) trace += strain[3 * r + r];
    double worst_sum = 0.0, worst_hooke = 0.0, scale = 0.0;
    for (int r = 0; r < D; ++r)
      for (int c = 0; c < D; ++c) {
        const double eps = 0.5 * (strain[3 * r + c] + strain[3 * c + r]);
        const double hooke = young / (1.0 - nu * nu) * ((1.0 - nu) * eps + (r == c ? nu * trace : 0.0));
        const double sym = 0.5 * (stress[inner][r * D + c] + stress[inner][c * D + r]);
        worst_sum = std::max(worst_sum, std::fabs(sym - 0.5 * (lattice_sum[3 * r + c] + lattice_sum[3 * c + r])));
        worst_hooke = std::max(worst_hooke, std::fabs(sym - hooke));
        scale = std::max(scale, std::fabs(sym));
      }
    std::printf("%dD particle stress: error %.3e against the lattice sum (of %.4g Pa)", D, worst_sum / scale, scale);
    if (D == 2) std::printf(", %.3e against plane-stress Hooke", worst_hooke / scale);
    std::printf("\n");
    EXPECT_LT(worst_sum / scale, 1e-4);  // geometric non-linearity at strain 1e-6, and round-off
    if (D == 2) {
      EXPECT_LT(worst_hooke / scale, 1e-4);
    }
  };
  std::vector<std::array<double, 3>> triangular, fcc;
  for (int k = 0; k < 6; ++k) triangular.push_back({std::cos(k * M_PI / 3.0), std::sin(k * M_PI / 3.0), 0.0});
  for (int a = 0; a < 3; ++a)
    for (int sa : {-1, 1})
      for (int sb : {-1, 1}) {
        std::array<double, 3> n{};
        n[a] = sa / std::sqrt(2.0);
        n[(a + 1) % 3] = sb / std::sqrt(2.0);
        fcc.push_back(n);
      }
  check(std::integral_constant<int, 2>{}, plate_2d(false), {1e-6, 0.4e-6, 0, 0.4e-6, -0.3e-6, 0, 0, 0, 0}, triangular);
  check(std::integral_constant<int, 3>{}, block_3d(false),
        {1e-6, 0.4e-6, 0.2e-6, 0.4e-6, -0.3e-6, 0.1e-6, 0.2e-6, 0.1e-6, 0.5e-6}, fcc);
}

// (b) The criterion on the invariants: sigma = tr(S)/D, tau = sqrt(J2); on the ellipse at the failure load.
TEST(Fracture, ParticleCriterionUsesMeanStressAndSqrtJ2) {
  const BondStrength strength{2.0e6, 1.0e6};
  for (int k = 0; k <= 10; ++k) {
    const double phi = M_PI / 2.0 * k / 10.0;
    const double mean = strength.tensile * std::cos(phi), shear = strength.shear * std::sin(phi);
    // 3D: mean stress on the diagonal plus a deviator of pure shear tau in xy (J2 = tau^2).
    StressTensor<3> s{};
    for (int a = 0; a < 3; ++a) s[a * 3 + a] = mean;
    s[1] = s[3] = shear;
    EXPECT_NEAR(failure_measure(invariant_stress<3>(s), strength), 1.0, 1e-12);
    // 2D: a uniaxial-free deviator diag(t, -t) has J2 = t^2.
    StressTensor<2> t{mean + shear, 0.0, 0.0, mean - shear};
    EXPECT_NEAR(failure_measure(invariant_stress<2>(t), strength), 1.0, 1e-12);
  }
  StressTensor<3> pressure{};
  for (int a = 0; a < 3; ++a) pressure[a * 3 + a] = -1e12;  // any pressure alone: intact
  EXPECT_EQ(failure_measure(invariant_stress<3>(pressure), strength), 0.0);
}

// (b) Through the step: a disordered plate torn with the particle criterion breaks one bond per failing
// particle per step, the same with 1 and 2 threads, and the ledger closes.
TEST(Fracture, ParticleCriterionTearsAPlateThreadIndependently) {
  const TornPlate one = torn_plate(1, "fracture.criterion=particle");
  const TornPlate two = torn_plate(2, "fracture.criterion=particle");
  EXPECT_LE(one.most_in_a_step, one.particles);
  EXPECT_LE(two.most_in_a_step, two.particles);
  std::printf("particle criterion, torn plate: %zu bonds broke, ledger %.2e\n", one.events.size(), one.worst_imbalance);
  ASSERT_GT(one.events.size(), 20u);
  EXPECT_LT(one.worst_imbalance, 1e-5);
  expect_same_breaks(one.events, two.events);
  for (const BreakEvent& e : one.events)
    EXPECT_GE(failure_measure({e.normal_stress, e.shear_stress}, {1.0e6, 1.0e6}), 0.5 * 0.5);  // factor >= 0.5
}

// A loose random packing of two materials with per-particle stiffness and strength factors and per-bond
// disorder, contacts on, torn apart: every bond has its own law, section and strength. The ledger closes and
// the breaks and the final state are the same on 1 and 2 threads.
TEST(Fracture, TornRandomPackingLedgerClosesAndIsThreadIndependent) {
  const std::string toml = R"(
dimension = 2
[materials.ice]
density = 910.0
young = 1.0e9
poisson = 0.25
damping = 100.0
tensile_strength = 1.0e6
shear_strength = 2.0e6
strength_disorder = 0.3
young_factor = { distribution = "uniform", min = 0.6, max = 1.4 }
strength_factor = { distribution = "weibull", modulus = 4.0 }
[materials.grit]
density = 2600.0
young = 3.0e9
poisson = 0.2
tensile_strength = 3.0e6
shear_strength = 6.0e6
[packing]
mode = "loose"
packing_fraction = 0.72
radius = { distribution = "lognormal", median = 0.01, sigma = 0.2, min = 0.006, max = 0.016 }
materials = ["ice", "grit"]
fractions = [0.8, 0.2]
seed = 4
[geometry]
shape = { type = "box", min = [0.0, 0.0], max = [0.8, 0.4] }
[contacts]
friction = 0.5
[groups.left]
region = { type = "box", min = [-1.0, -1.0], max = [0.02, 2.0] }
velocity = [-0.5, 0.0]
[groups.right]
region = { type = "box", min = [0.78, -1.0], max = [2.0, 2.0] }
velocity = [0.5, 0.0]
[time]
dt = "auto"
steps = 1
[output]
snapshots = false
)";
  struct Outcome {
    std::vector<BreakEvent> events;
    Particles<2> particles;
    double worst_imbalance = 0.0;
  };
  auto torn = [&](int threads) {
    omp_set_num_threads(threads);
    TestRun<2> run(toml);
    run.sim.set_dt(0.3 * run.sim.step_bound(true).lanczos);
    Outcome out;
    for (int s = 0; s < 3000; ++s) {
      run.sim.step(s % 10 == 0);
      if (s % 10 == 0)
        out.worst_imbalance = std::max(out.worst_imbalance, std::fabs(run.sim.ledger().relative_imbalance()));
      for (const BreakEvent& e : run.sim.take_events()) out.events.push_back(e);
    }
    out.particles = run.sim.particles();
    omp_set_num_threads(1);
    return out;
  };
  const Outcome one = torn(1), two = torn(2);
  std::printf("torn random packing: %zu particles, %zu bonds broke, ledger %.2e (1 thread) %.2e (2 threads)\n",
              one.particles.n_owned, one.events.size(), one.worst_imbalance, two.worst_imbalance);
  ASSERT_GT(one.events.size(), 20u);
  EXPECT_LT(one.worst_imbalance, 1e-5);
  ASSERT_EQ(one.events.size(), two.events.size());
  for (std::size_t k = 0; k < one.events.size(); ++k) {
    EXPECT_EQ(one.events[k].step, two.events[k].step);
    EXPECT_EQ(one.events[k].gid_i, two.events[k].gid_i);
    EXPECT_EQ(one.events[k].gid_j, two.events[k].gid_j);
  }
  for (std::size_t a = 0; a < one.particles.n_owned; ++a)
    for (int c = 0; c < 2; ++c) ASSERT_EQ(one.particles.position[a][c], two.particles.position[a][c]) << a;
}

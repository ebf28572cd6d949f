// Contacts (issue 4): restitution of the linear spring-dashpot, the Hertz contact time, Coulomb friction on an
// incline, two broken neighbours colliding, and the cell-list Verlet list against a brute-force pair search.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <set>
#include <string>
#include <utility>

#include "support/scenes.hpp"

using namespace numfrac;
using namespace numfrac::testing;

namespace {

// One sphere (3D, simple cubic site of spacing 0.01 m: r = 5 mm, m = 2.5 g) or disc (2D) moving at 1 m/s
// towards a wall just below it.
std::string single_particle(int dim, const std::string& contacts) {
  const bool three = dim == 3;
  return std::string("dimension = ") + (three ? "3" : "2") + "\n" + rock() +
         lattice_table(three ? "simple_cubic" : "triangular", "0.01") +
         (three ? box_geometry("0.0, 0.0, 0.0", "0.001, 0.001, 0.001") : box_geometry("0.0, 0.0", "0.001, 0.001")) +
         "[contacts]\n" + contacts + R"(
[walls.floor]
point = )" +
         (three ? "[0.0, 0.0, -0.0051]" : "[0.0, -0.0051]") + R"(
normal = )" +
         (three ? "[0.0, 0.0, 1.0]" : "[0.0, 1.0]") + R"(
[groups.all]
region = { type = "box", min = )" +
         (three ? "[-1.0, -1.0, -1.0], max = [1.0, 1.0, 1.0] }\ninitial_velocity = [0.0, 0.0, -1.0]"
                : "[-1.0, -1.0], max = [1.0, 1.0] }\ninitial_velocity = [0.0, -1.0]") +
         R"(
[time]
dt = 1.0e-7
steps = 10
)" + no_snapshots();
}

struct Bounce {
  double rebound = 0.0;       // m/s, normal velocity after the contact
  double contact_time = 0.0;  // s
  double worst_imbalance = 0.0;
};

template <int D>
Bounce bounce(const std::string& scene, double dt) {
  TestRun<D> run(scene);
  run.sim.set_dt(dt);
  Bounce out;
  int touching_steps = 0;
  bool started = false;
  for (int n = 0; n < 200000; ++n) {
    run.sim.step(true);
    out.worst_imbalance = std::max(out.worst_imbalance, std::fabs(run.sim.ledger().relative_imbalance()));
    if (run.sim.contacts_touching() > 0) {
      started = true;
      ++touching_steps;
    } else if (started) {
      break;
    }
  }
  out.rebound = run.sim.particles().velocity[0][D - 1];
  out.contact_time = touching_steps * dt;
  return out;
}

}  // namespace

// Linear spring-dashpot against a wall: the rebound speed is e times the impact speed, for the e the damping
// ratio was set from, and the contact lasts pi / omega_d.
TEST(Contacts, LinearBounceHasTheRestitutionTheDampingPredicts) {
  const double k = 1.0e5, m = 2500.0 * 1e-6;
  for (const double e : {0.2, 0.5, 0.8, 1.0}) {
    for (int dim : {2, 3}) {
      const std::string law =
          "model = \"linear\"\nstiffness = 1.0e5\nfriction = 0.0\nrestitution = " + std::to_string(e);
      const double mass = dim == 3 ? m : 2500.0 * (std::sqrt(3.0) / 2.0) * 1e-4 * 0.01;  // 2D: thickness = spacing
      const double zeta = damping_ratio_for_restitution(e);
      const double omega_d = std::sqrt(k / mass) * std::sqrt(1.0 - zeta * zeta);
      const double t_c = M_PI / omega_d;
      const Bounce b = dim == 3 ? bounce<3>(single_particle(3, law), t_c / 2000.0)
                                : bounce<2>(single_particle(2, law), t_c / 2000.0);
      std::printf("linear %dD e = %.2f: rebound %.5f m/s, contact %.4e s (analytic %.4e), ledger %.1e\n", dim, e,
                  b.rebound, b.contact_time, t_c, b.worst_imbalance);
      EXPECT_NEAR(b.rebound, e, 2e-3) << dim << "D";
      EXPECT_NEAR(b.contact_time / t_c, 1.0, 2e-3);
      EXPECT_LT(b.worst_imbalance, 1e-5);
    }
  }
}

// Hertz, elastic: contact time 2.8682 (m^2 / (R E*^2 v))^(1/5) (Johnson, Contact Mechanics, 11.2), rebound = v.
TEST(Contacts, HertzBounceHasTheHertzContactTime) {
  const double m = 2500.0 * 1e-6, r = 0.005, young = 3.0e9, nu = 0.2, v = 1.0;
  const double e_star = young / (1.0 - nu * nu);  // sphere on a rigid wall
  const double t_c = 2.8682 * std::pow(m * m / (r * e_star * e_star * v), 0.2);
  const Bounce b = bounce<3>(single_particle(3, "model = \"hertz\"\nfriction = 0.0\nrestitution = 1.0"), t_c / 2000.0);
  std::printf("hertz: rebound %.6f m/s, contact %.5e s (analytic %.5e), ledger %.1e\n", b.rebound, b.contact_time, t_c,
              b.worst_imbalance);
  EXPECT_NEAR(b.rebound, 1.0, 1e-4);
  EXPECT_NEAR(b.contact_time / t_c, 1.0, 2e-3);
}

// Two bonded particles whose bond is broken become a contact: approaching at +-v, they separate at e v.
TEST(Contacts, BrokenNeighboursCollideWithTheRestitution) {
  const std::string scene = "\ndimension = 3\n" + rock() + lattice_table("simple_cubic", "0.01") +
                            box_geometry("-0.001, -0.001, -0.001", "0.011, 0.001, 0.001") + R"([contacts]
model = "linear"
restitution = 0.5
friction = 0.3
[groups.left]
region = { type = "box", min = [-1.0, -1.0, -1.0], max = [0.005, 1.0, 1.0] }
initial_velocity = [0.5, 0.0, 0.0]
[groups.right]
region = { type = "box", min = [0.005, -1.0, -1.0], max = [1.0, 1.0, 1.0] }
initial_velocity = [-0.5, 0.0, 0.0]
)" + auto_steps(10) + no_snapshots();
  TestRun<3> run(scene);
  ASSERT_EQ(run.sim.bonds().size(), 1u);
  run.sim.break_bond(0);
  const StepBound bound = run.sim.step_bound(false);
  run.sim.set_dt(0.01 * bound.contact);
  bool touched = false;
  double worst = 0.0;
  for (int n = 0; n < 100000; ++n) {
    run.sim.step(true);
    worst = std::max(worst, std::fabs(run.sim.ledger().relative_imbalance()));
    if (run.sim.contacts_touching()) touched = true;
    else if (touched) break;
  }
  const Particles<3>& p = run.sim.particles();
  std::printf("broken pair: velocities after %.5f, %.5f m/s, ledger %.1e\n", p.velocity[0][0], p.velocity[1][0], worst);
  EXPECT_TRUE(touched);
  EXPECT_NEAR(p.velocity[0][0], -0.25, 1e-3);
  EXPECT_NEAR(p.velocity[1][0], 0.25, 1e-3);
  EXPECT_LT(worst, 1e-5);
}

// A bonded 2D block on a plane, gravity tilted by theta: it sticks when tan theta < mu and slides with
// a = g (sin theta - mu cos theta) when tan theta > mu.
TEST(Contacts, BlockOnAnInclineSticksOrSlidesAsTanThetaAgainstMu) {
  const double g = 9.81, mu = 0.4;
  for (const double theta_deg : {10.0, 15.0, 30.0, 40.0}) {
    const double theta = theta_deg * M_PI / 180.0;
    const std::string scene = "gravity = [" + std::to_string(g * std::sin(theta)) + ", " +
                              std::to_string(-g * std::cos(theta)) + "]\n\ndimension = 2\n" +
                              ice("1.0e8", "0.2", "damping = 0.0\n") + lattice_table("triangular", "0.1") +
                              box_geometry("0.0, 0.0", "1.2, 0.3") + R"([contacts]
model = "linear"
restitution = 0.2
friction = )" + std::to_string(mu) +
                              R"(
[walls.slope]
point = [0.0, -0.05]
normal = [0.0, 1.0]
)" + auto_steps(10) + no_snapshots();
    TestRun<2> run(scene);
    run.sim.set_dt(0.3 * run.sim.step_bound(true).lanczos);
    const Particles<2>& p = run.sim.particles();
    auto mean_velocity = [&] {
      double m = 0.0, mv = 0.0;
      for (std::size_t a = 0; a < p.n_owned; ++a) {
        m += p.mass[a];
        mv += p.mass[a] * p.velocity[a][0];
      }
      return mv / m;
    };
    // Measured once the landing transient has died (t1) and before the sliding block's own rocking chatter
    // grows (from about 0.15 s on at 30 degrees: the undamped elastic block is a self-excited friction oscillator).
    const double t1 = 0.04, t2 = 0.1;
    double v1 = 0.0, worst = 0.0;
    const int steps = static_cast<int>(t2 / run.sim.dt());
    for (int n = 0; n < steps; ++n) {
      run.sim.step(n % 20 == 0);
      if (n % 20 == 0) worst = std::max(worst, std::fabs(run.sim.ledger().relative_imbalance()));
      if (n + 1 == static_cast<int>(t1 / run.sim.dt())) v1 = mean_velocity();
    }
    const double acceleration =
        (mean_velocity() - v1) / (double(steps - static_cast<int>(t1 / run.sim.dt())) * run.sim.dt());
    const bool slides = std::tan(theta) > mu;
    const double expected = slides ? g * (std::sin(theta) - mu * std::cos(theta)) : 0.0;
    std::printf(
        "incline %4.1f deg (tan %.3f, mu %.2f): a = %.5f m/s^2, expected %.5f, v(t=0.1 s) = %.3e m/s, ledger %.1e\n",
        theta_deg, std::tan(theta), mu, acceleration, expected, mean_velocity(), worst);
    if (slides) {
      EXPECT_NEAR(acceleration / expected, 1.0, 0.01);
    } else {
      EXPECT_LT(std::fabs(mean_velocity()), 1e-2 * g * std::sin(theta) * t2);  // 1% of the frictionless slide
    }
    EXPECT_LT(worst, 1e-5);
  }
}

// The cell-list Verlet list holds exactly the pairs a brute-force search finds within r_i + r_j + skin that
// no live bond joins, takes in a bond's pair when the bond breaks, and is rebuilt only after some particle
// has moved half the skin.
TEST(Contacts, CellListFindsExactlyTheBruteForcePairs) {
  TestRun<3> run(block_3d(false));
  Particles<3>& p = run.sim.particles();
  shake(p, 1.0, 0.0, 3);
  for (std::size_t a = 0; a < p.n_owned; ++a)
    for (int c = 0; c < 3; ++c) p.position[a][c] += 0.004 * p.velocity[a][c];  // up to 4 mm off the lattice
  const double skin = 0.002;
  Bonds<3> bonds = run.sim.bonds();
  ASSERT_GT(bonds.size(), 10u);
  for (std::size_t k = 0; k < bonds.size(); k += 3) bonds.alive[k] = 0;  // a third broken before the build
  ContactList<3> list;
  BondAdjacency adjacency;
  adjacency.build(p, bonds);
  build_contact_list(p, adjacency, bonds, skin, list, p.n_owned);
  std::set<std::pair<std::uint32_t, std::uint32_t>> live_bonded;
  for (std::size_t k = 0; k < bonds.size(); ++k)
    if (bonds.alive[k]) live_bonded.insert({std::min(bonds.i[k], bonds.j[k]), std::max(bonds.i[k], bonds.j[k])});
  std::set<std::pair<std::uint32_t, std::uint32_t>> brute;
  std::size_t brute_bonded = 0;
  for (std::size_t a = 0; a < p.n_owned; ++a)
    for (std::size_t b = a + 1; b < p.n_owned; ++b)
      if (norm(p.position[b] - p.position[a]) < p.radius[a] + p.radius[b] + skin) {
        const std::pair<std::uint32_t, std::uint32_t> ab{static_cast<std::uint32_t>(a), static_cast<std::uint32_t>(b)};
        if (live_bonded.count(ab)) {
          ++brute_bonded;
        } else {
          brute.insert(ab);
        }
      }
  std::set<std::pair<std::uint32_t, std::uint32_t>> found;
  for (std::size_t s = 0; s < list.size(); ++s) {
    found.insert({list.i[s], list.j[s]});
    if (s > 0) {
      EXPECT_TRUE(list.i[s - 1] < list.i[s] || (list.i[s - 1] == list.i[s] && list.j[s - 1] < list.j[s]));
    }
    const std::int64_t k = list.bond[s];
    if (k >= 0) {
      EXPECT_EQ(static_cast<std::uint32_t>(bonds.i[k]), list.i[s]);
      EXPECT_EQ(static_cast<std::uint32_t>(bonds.j[k]), list.j[s]);
      EXPECT_FALSE(bonds.alive[k]);
    }
  }
  std::printf("cell list: %zu pairs (%zu left out for a live bond), brute force %zu (%zu)\n", found.size(),
              list.bonded_candidates, brute.size(), brute_bonded);
  ASSERT_GT(brute_bonded, 0u);
  ASSERT_GT(brute.size(), 0u);
  EXPECT_EQ(found, brute);
  EXPECT_EQ(found.size(), list.size());
  EXPECT_EQ(list.bonded_candidates, brute_bonded);
  // Every pair is in the particle -> pairs index of both its ends, once.
  ASSERT_EQ(list.offset.size(), p.size() + 1);
  EXPECT_EQ(list.offset.back(), 2 * list.size());

  // A bond that breaks after the build: its pair comes in at the next evaluation, and only once.
  std::size_t broken_now = 1;
  while (!bonds.alive[broken_now]) ++broken_now;
  bonds.alive[broken_now] = 0;
  ContactLaw law;
  law.stiffness = law.wall_stiffness = 1.0e6;
  ContactWork<3> work;
  const std::size_t before = list.size();
  evaluate_contacts(p, bonds, 0, law, 1e-6, list, work, p.n_owned);  // version 0: takes the break in
  ASSERT_EQ(list.size(), before + 1);
  evaluate_contacts(p, bonds, 1, law, 1e-6, list, work, p.n_owned);  // a new version, no new break
  ASSERT_EQ(list.size(), before + 1);
  EXPECT_EQ(list.bond.back(), static_cast<std::int64_t>(broken_now));
  EXPECT_EQ(std::min(list.i.back(), list.j.back()), std::min(bonds.i[broken_now], bonds.j[broken_now]));
  EXPECT_EQ(std::max(list.i.back(), list.j.back()), std::max(bonds.i[broken_now], bonds.j[broken_now]));
  EXPECT_EQ(work.result.size(), list.size());
  EXPECT_EQ(list.offset.back(), 2 * list.size());
  std::size_t mentions = 0;
  for (std::size_t a : {static_cast<std::size_t>(list.i.back()), static_cast<std::size_t>(list.j.back())})
    for (std::size_t e = list.offset[a]; e < list.offset[a + 1]; ++e) mentions += list.pair[e] == list.size() - 1;
  EXPECT_EQ(mentions, 2u);

  EXPECT_FALSE(contact_list_stale(p, list, p.n_owned));
  p.position[7][0] += 0.49 * skin;
  EXPECT_FALSE(contact_list_stale(p, list, p.n_owned));
  p.position[7][0] += 0.02 * skin;
  EXPECT_TRUE(contact_list_stale(p, list, p.n_owned));
}

// Rolling resistance: a sphere (disc) rolling on a plane under gravity feels the capped torque mu_r R m g and
// decelerates at a = mu_r g / (1 + I / (m R^2)) without slipping; with mu_r = 0 it rolls on at constant speed.
TEST(Contacts, RollingResistanceDeceleratesARollingParticle) {
  const double g = 9.81, v0 = 0.5;
  for (int dim : {2, 3}) {
    for (const double mu_r : {0.0, 0.05, 0.2}) {
      const bool three = dim == 3;
      std::string scene = single_particle(dim,
                                          "model = \"linear\"\nstiffness = 1.0e5\nrestitution = 0.1\nfriction = 0.5\n"
                                          "rolling_friction = " +
                                              std::to_string(mu_r));
      scene = "gravity = " + std::string(three ? "[0.0, 0.0, -9.81]" : "[0.0, -9.81]") + "\n" + scene;
      // Resting on the floor (no initial gap) and rolling along +x.
      const std::string gap = three ? "[0.0, 0.0, -0.0051]" : "[0.0, -0.0051]";
      scene.replace(scene.find(gap), gap.size(), three ? "[0.0, 0.0, -0.005]" : "[0.0, -0.005]");
      const std::string fall = three ? "initial_velocity = [0.0, 0.0, -1.0]" : "initial_velocity = [0.0, -1.0]";
      scene.replace(scene.find(fall), fall.size(),
                    three ? "initial_velocity = [0.5, 0.0, 0.0]" : "initial_velocity = [0.5, 0.0]");
      auto run_it = [&](auto tag) {
        constexpr int D = decltype(tag)::value;
        TestRun<D> run(scene);
        Particles<D>& p = run.sim.particles();
        const double r = p.radius[0];
        if constexpr (D == 3) p.angular_velocity[0] = Vec3{0.0, v0 / r, 0.0};
        else p.angular_velocity[0] = -v0 / r;
        run.sim.set_dt(1e-5);
        const double t1 = 0.05, t2 = 0.15;
        double v1 = 0.0, slip = 0.0;
        for (int n = 0; n < static_cast<int>(t2 / 1e-5); ++n) {
          run.sim.step(false);
          if (n + 1 == static_cast<int>(t1 / 1e-5)) v1 = p.velocity[0][0];
          double spin_speed;
          if constexpr (D == 3) spin_speed = r * p.angular_velocity[0][1];
          else spin_speed = -r * p.angular_velocity[0];
          if (n * 1e-5 > t1) slip = std::max(slip, std::fabs(p.velocity[0][0] - spin_speed));
        }
        const double deceleration = (v1 - p.velocity[0][0]) / (t2 - t1);
        const double expected = mu_r * g / (1.0 + p.inertia[0] / (p.mass[0] * r * r));
        std::printf("rolling %dD mu_r %.2f: deceleration %.5f m/s^2, expected %.5f, slip %.2e m/s\n", D, mu_r,
                    deceleration, expected, slip);
        if (mu_r > 0.0) EXPECT_NEAR(deceleration / expected, 1.0, 0.02);
        else EXPECT_LT(std::fabs(deceleration), 1e-3);
        EXPECT_LT(slip, 1e-3 * v0);
      };
      if (three) run_it(std::integral_constant<int, 3>{});
      else run_it(std::integral_constant<int, 2>{});
    }
  }
}

// Time functions and controlled degrees of freedom (physics/control.hpp, docs/models/controls.md).
#include <gtest/gtest.h>

#include <cmath>

#include "physics/control.hpp"

using namespace numfrac;

TEST(TimeFunction, RampHoldsItsEndValuesAndIsLinearBetween) {
  TimeFunction f;
  f.kind = TimeFunction::Kind::ramp;
  f.from = 2.0;
  f.to = 6.0;
  f.start = 1.0;
  f.end = 3.0;
  EXPECT_EQ(f(0.0), 2.0);
  EXPECT_EQ(f(1.0), 2.0);
  EXPECT_DOUBLE_EQ(f(1.5), 3.0);
  EXPECT_DOUBLE_EQ(f(2.0), 4.0);
  EXPECT_EQ(f(3.0), 6.0);
  EXPECT_EQ(f(10.0), 6.0);
}

TEST(TimeFunction, SineHasItsOffsetAmplitudeFrequencyAndPhase) {
  TimeFunction f;
  f.kind = TimeFunction::Kind::sine;
  f.offset = 1.0;
  f.amplitude = 2.0;
  f.frequency = 0.25;  // period 4 s
  f.phase = 0.5;
  EXPECT_NEAR(f(0.0), 1.0 + 2.0 * std::sin(0.5), 1e-15);
  EXPECT_NEAR(f(1.0), 1.0 + 2.0 * std::sin(0.5 * M_PI + 0.5), 1e-15);
  EXPECT_NEAR(f(4.0), f(0.0), 1e-14);
}

TEST(TimeFunction, TableGivesItsKnotsExactlyAndInterpolatesLinearly) {
  TimeFunction f;
  f.kind = TimeFunction::Kind::table;
  f.times = {0.0, 0.1, 0.3};
  f.values = {0.0, 1e-3, -2e-3};
  for (std::size_t k = 0; k < f.times.size(); ++k) EXPECT_EQ(f(f.times[k]), f.values[k]);
  EXPECT_DOUBLE_EQ(f(0.05), 0.5e-3);
  EXPECT_DOUBLE_EQ(f(0.2), -0.5e-3);
  EXPECT_EQ(f(-1.0), 0.0);   // before the first knot: its value
  EXPECT_EQ(f(5.0), -2e-3);  // after the last: its value
}

TEST(ControlledVelocity, EachModeFollowsItsRule) {
  const double dt = 0.01, m = 2.0, reaction = 3.0, v_old = 0.5, t = 0.2;
  ComponentControl c;
  c.mode = ControlMode::free;
  EXPECT_DOUBLE_EQ(controlled_velocity(c, t, dt, 0.0, 0.0, v_old, m, reaction), v_old + dt * reaction / m);
  c.mode = ControlMode::fixed;
  EXPECT_EQ(controlled_velocity(c, t, dt, 0.0, 0.0, v_old, m, reaction), 0.0);
  c.mode = ControlMode::velocity;
  c.value = TimeFunction::constant_value(7.0);
  EXPECT_EQ(controlled_velocity(c, t, dt, 0.0, 0.0, v_old, m, reaction), 7.0);
  c.mode = ControlMode::force;
  EXPECT_DOUBLE_EQ(controlled_velocity(c, t, dt, 0.0, 0.0, v_old, m, reaction), v_old + dt * (7.0 + reaction) / m);
}

TEST(ControlledVelocity, ADisplacementTableIsFollowedAtItsKnots) {
  // x(t + dt) = x0 + u(t + dt) after every step, whatever the reaction; at the knots exactly up to round-off.
  ComponentControl c;
  c.mode = ControlMode::displacement;
  c.value.kind = TimeFunction::Kind::table;
  c.value.times = {0.0, 0.25, 0.5, 1.0};
  c.value.values = {0.0, 2e-3, 2e-3, -1e-3};
  const double dt = 1.0 / 64.0, x0 = 0.3;
  double x = x0, v = 0.0;
  for (int n = 0; n < 64; ++n) {
    const double t = n * dt;
    v = controlled_velocity(c, t, dt, x0, x, v, 1.0, 123.0);
    x += dt * v;
    EXPECT_NEAR(x, x0 + c.value(t + dt), 1e-15) << "after step " << n;
  }
}

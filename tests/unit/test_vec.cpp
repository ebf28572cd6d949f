// Vector and quaternion math: rotations against independently built rotation matrices, the rotation
// vector map in both directions (with the small-angle and near-pi branches), and vector identities.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "model/vec.hpp"

namespace numfrac {
namespace {

constexpr double pi = std::numbers::pi;

Vec3 v3(double x, double y, double z) { return Vec3{{x, y, z}}; }

double distance(const Vec3& a, const Vec3& b) { return norm(a - b); }
double quat_norm(const Quat& q) { return std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z); }

// Rodrigues' formula as a matrix, R = cos a I + sin a [n]x + (1 - cos a) n n^T: independent of Quat.
Vec3 rotate_by_matrix(Vec3 axis, double angle, const Vec3& v) {
  axis *= 1.0 / norm(axis);
  const double c = std::cos(angle), s = std::sin(angle), t = 1.0 - c;
  const double x = axis[0], y = axis[1], z = axis[2];
  const double r[3][3] = {{c + t * x * x, t * x * y - s * z, t * x * z + s * y},
                          {t * x * y + s * z, c + t * y * y, t * y * z - s * x},
                          {t * x * z - s * y, t * y * z + s * x, c + t * z * z}};
  Vec3 out{};
  for (int i = 0; i < 3; ++i) out[i] = r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2];
  return out;
}

struct AxisAngle {
  Vec3 axis;
  double angle;
};
const std::vector<AxisAngle> rotations = {{v3(1, 0, 0), pi / 2},  {v3(0, 0, 1), 0.3},  {v3(1, 2, 3), 2.0},
                                          {v3(-1, 0.5, 0.2), pi}, {v3(0, 1, 0), -1.0}, {v3(0.3, -0.4, 1.2), 1e-3},
                                          {v3(2, -1, 0.5), 3.0}};
const std::vector<Vec3> vectors = {v3(1, 0, 0), v3(0, 1, 0), v3(0, 0, 1), v3(0.3, -0.7, 0.6)};

TEST(Quat, RotationMatchesRotationMatrix) {
  for (const auto& [axis, angle] : rotations) {
    const Quat q = quat_from_axis_angle(axis, angle);
    EXPECT_NEAR(quat_norm(q), 1.0, 1e-15);
    for (const Vec3& v : vectors)
      EXPECT_LT(distance(rotate(q, v), rotate_by_matrix(axis, angle, v)), 1e-14) << "angle " << angle;
  }
}

// Right-handed: a quarter turn about z takes x to y.
TEST(Quat, QuarterTurnAboutZTakesXToY) {
  const Vec3 y = rotate(quat_from_axis_angle(v3(0, 0, 1), pi / 2), v3(1, 0, 0));
  EXPECT_LT(distance(y, v3(0, 1, 0)), 1e-15);
}

TEST(Quat, RotationPreservesLengthsAndAngles) {
  const Quat q = quat_from_axis_angle(v3(1, 2, 3), 2.0);
  const Vec3 a = v3(0.3, -0.7, 0.6), b = v3(-1.0, 0.2, 0.4);
  EXPECT_NEAR(norm(rotate(q, a)), norm(a), 1e-15);
  EXPECT_NEAR(dot(rotate(q, a), rotate(q, b)), dot(a, b), 1e-15);
  EXPECT_LT(distance(rotate(q, cross(a, b)), cross(rotate(q, a), rotate(q, b))), 1e-15);  // no reflection
}

TEST(Quat, RotateInverseUndoesRotate) {
  for (const auto& [axis, angle] : rotations) {
    const Quat q = quat_from_axis_angle(axis, angle);
    for (const Vec3& v : vectors) {
      EXPECT_LT(distance(rotate_inverse(q, rotate(q, v)), v), 1e-15);
      EXPECT_LT(distance(rotate(q, rotate_inverse(q, v)), v), 1e-15);
      EXPECT_LT(distance(rotate_inverse(q, v), rotate_by_matrix(axis, -angle, v)), 1e-14);
    }
  }
}

// q1 * q2 applies q2 first, then q1.
TEST(Quat, ProductAppliesTheRightFactorFirst) {
  const Quat about_x = quat_from_axis_angle(v3(1, 0, 0), pi / 2);
  const Quat about_z = quat_from_axis_angle(v3(0, 0, 1), pi / 2);
  // z first takes x to y, then x takes y to z; the other order leaves x, then takes it to y.
  EXPECT_LT(distance(rotate(about_x * about_z, v3(1, 0, 0)), v3(0, 0, 1)), 1e-15);
  EXPECT_LT(distance(rotate(about_z * about_x, v3(1, 0, 0)), v3(0, 1, 0)), 1e-15);
  for (const auto& [a1, t1] : rotations)
    for (const auto& [a2, t2] : rotations) {
      const Quat q1 = quat_from_axis_angle(a1, t1), q2 = quat_from_axis_angle(a2, t2);
      for (const Vec3& v : vectors) EXPECT_LT(distance(rotate(q1 * q2, v), rotate(q1, rotate(q2, v))), 1e-14);
    }
}

TEST(Quat, ConjugateIsTheInverse) {
  const Quat q = quat_from_axis_angle(v3(1, 2, 3), 2.0);
  const Quat one = q * conjugate(q);
  EXPECT_NEAR(one.w, 1.0, 1e-15);
  EXPECT_NEAR(one.x, 0.0, 1e-15);
  EXPECT_NEAR(one.y, 0.0, 1e-15);
  EXPECT_NEAR(one.z, 0.0, 1e-15);
}

TEST(Quat, NormalizedHasUnitNormAndKeepsTheDirection) {
  const Quat q{2.0, -1.0, 0.5, 3.0};
  const Quat n = normalized(q);
  EXPECT_NEAR(quat_norm(n), 1.0, 1e-15);
  const double scale = quat_norm(q);
  EXPECT_NEAR(n.w * scale, q.w, 1e-14);
  EXPECT_NEAR(n.x * scale, q.x, 1e-14);
  EXPECT_NEAR(n.y * scale, q.y, 1e-14);
  EXPECT_NEAR(n.z * scale, q.z, 1e-14);
  const Quat again = normalized(n);
  EXPECT_NEAR(again.w, n.w, 1e-16);
  EXPECT_NEAR(again.z, n.z, 1e-16);
}

TEST(RotationVector, ZeroIsTheIdentity) {
  const Quat q = quat_from_rotation_vector(Vec3{});
  EXPECT_EQ(q.w, 1.0);
  EXPECT_EQ(q.x, 0.0);
  EXPECT_EQ(q.y, 0.0);
  EXPECT_EQ(q.z, 0.0);
  EXPECT_EQ(norm(rotation_vector(Quat{})), 0.0);
}

// Round trip over the small-angle series (< 1e-8 rad), the rotation_vector's own small branch, ordinary
// angles and angles just below pi: relative error near round-off at every scale.
TEST(RotationVector, RoundTripKeepsTheRotationVector) {
  const Vec3 axis = (1.0 / std::sqrt(14.0)) * v3(1, -2, 3);
  for (double angle :
       {1e-14, 1e-12, 1e-10, 1e-9, 9.99e-9, 1e-8, 1.001e-8, 1e-6, 1e-3, 0.5, 2.0, pi - 1e-3, pi - 1e-6, pi - 1e-9}) {
    const Vec3 phi = angle * axis;
    const Quat q = quat_from_rotation_vector(phi);
    EXPECT_NEAR(quat_norm(q), 1.0, 1e-15) << "angle " << angle;
    EXPECT_LE(distance(rotation_vector(q), phi), 1e-14 * angle) << "angle " << angle;
  }
}

// Tiny rotations: q = (1, phi / 2) to first order, with relative accuracy in the vector part (the part that
// matters: cos(a/2) rounds to 1 anyway).
TEST(RotationVector, SmallAnglesAreAccurateRelativeToTheAngle) {
  const Vec3 axis = (1.0 / std::sqrt(3.0)) * v3(1, 1, -1);
  for (double angle : {1e-10, 1e-9}) {
    const Vec3 phi = angle * axis;
    const Quat q = quat_from_rotation_vector(phi);
    EXPECT_NEAR(q.x, 0.5 * phi[0], 1e-15 * angle);
    EXPECT_NEAR(q.y, 0.5 * phi[1], 1e-15 * angle);
    EXPECT_NEAR(q.z, 0.5 * phi[2], 1e-15 * angle);
    EXPECT_NEAR(norm(rotation_vector(q)), angle, 1e-15 * angle);
    // Agrees with the exact formula on a vector: rotate(q, v) - v = phi x v + O(angle^2).
    const Vec3 v = v3(0.3, -0.7, 0.6);
    EXPECT_LT(distance(rotate(q, v) - v, cross(phi, v)), 1e-15);
  }
}

// The series branch and the exact branch meet at 1e-8 rad without a jump.
TEST(RotationVector, ContinuousAcrossTheSeriesBranch) {
  const Vec3 axis = v3(0, 0.6, 0.8);
  const Quat below = quat_from_rotation_vector((1e-8 * (1.0 - 1e-12)) * axis);
  const Quat above = quat_from_rotation_vector((1e-8 * (1.0 + 1e-12)) * axis);
  EXPECT_NEAR(below.w, above.w, 1e-16);
  EXPECT_NEAR(below.y, above.y, 1e-8 * 1e-11);
  EXPECT_NEAR(below.z, above.z, 1e-8 * 1e-11);
}

// Beyond pi the rotation vector wraps to the equivalent rotation of angle 2 pi - a about the opposite axis.
TEST(RotationVector, AnglesAtAndBeyondPiWrapToTheSameRotation) {
  const Vec3 axis = (1.0 / 3.0) * v3(1, 2, -2);
  for (double angle : {pi, pi + 1e-9, pi + 1e-3, 4.0, 2 * pi - 0.1}) {
    const Quat q = quat_from_rotation_vector(angle * axis);
    const Vec3 phi = rotation_vector(q);
    EXPECT_LE(norm(phi), pi + 1e-15) << "angle " << angle;
    const Quat back = quat_from_rotation_vector(phi);
    for (const Vec3& v : vectors) EXPECT_LT(distance(rotate(back, v), rotate(q, v)), 1e-14) << "angle " << angle;
  }
  // Strictly beyond pi the axis flips.
  EXPECT_LT(distance(rotation_vector(quat_from_rotation_vector(4.0 * axis)), (4.0 - 2 * pi) * axis), 1e-14);
}

// The sign of a quaternion does not matter: q and -q are the same rotation, and give the same vector.
TEST(RotationVector, QuaternionSignDoesNotMatter) {
  const Quat q = quat_from_axis_angle(v3(1, 2, 3), 2.0);
  const Quat minus_q{-q.w, -q.x, -q.y, -q.z};
  EXPECT_LT(distance(rotation_vector(minus_q), rotation_vector(q)), 1e-15);
  EXPECT_LT(distance(rotation_vector(q), (2.0 / std::sqrt(14.0)) * v3(1, 2, 3)), 1e-14);
}

TEST(Vec, CrossAndDotIdentities) {
  const Vec3 x = v3(1, 0, 0), y = v3(0, 1, 0), z = v3(0, 0, 1);
  EXPECT_EQ(distance(cross(x, y), z), 0.0);
  EXPECT_EQ(distance(cross(y, z), x), 0.0);
  EXPECT_EQ(distance(cross(z, x), y), 0.0);

  const Vec3 a = v3(0.3, -0.7, 0.6), b = v3(-1.0, 0.2, 0.4), c = v3(2.0, 0.5, -1.5);
  EXPECT_EQ(distance(cross(a, b), -cross(b, a)), 0.0);
  EXPECT_EQ(norm(cross(a, a)), 0.0);
  EXPECT_NEAR(dot(a, cross(a, b)), 0.0, 1e-16);
  EXPECT_NEAR(dot(b, cross(a, b)), 0.0, 1e-16);
  // Lagrange: |a x b|^2 = |a|^2 |b|^2 - (a . b)^2.
  EXPECT_NEAR(dot(cross(a, b), cross(a, b)), dot(a, a) * dot(b, b) - dot(a, b) * dot(a, b), 1e-15);
  // a x (b x c) = b (a . c) - c (a . b).
  EXPECT_LT(distance(cross(a, cross(b, c)), dot(a, c) * b - dot(a, b) * c), 1e-15);
  // Scalar triple product is cyclic.
  EXPECT_NEAR(dot(a, cross(b, c)), dot(b, cross(c, a)), 1e-15);
  EXPECT_DOUBLE_EQ(dot(a, b), 0.3 * -1.0 + -0.7 * 0.2 + 0.6 * 0.4);
  EXPECT_DOUBLE_EQ(norm(v3(3, 4, 12)), 13.0);
}

// The 2D cross product is the z component of the 3D one.
TEST(Vec, TwoDimensionalCrossIsTheZComponent) {
  const Vec2 a{{0.3, -0.7}}, b{{-1.0, 0.2}};
  EXPECT_DOUBLE_EQ(cross(a, b), cross(v3(a[0], a[1], 0), v3(b[0], b[1], 0))[2]);
  EXPECT_DOUBLE_EQ(cross(Vec2{{1, 0}}, Vec2{{0, 1}}), 1.0);
  EXPECT_DOUBLE_EQ(dot(a, b), 0.3 * -1.0 + -0.7 * 0.2);
}

TEST(Vec, Arithmetic) {
  const Vec3 a = v3(1, 2, 3), b = v3(-4, 0.5, 2);
  EXPECT_EQ(distance(a + b, v3(-3, 2.5, 5)), 0.0);
  EXPECT_EQ(distance(a - b, v3(5, 1.5, 1)), 0.0);
  EXPECT_EQ(distance(-a, v3(-1, -2, -3)), 0.0);
  EXPECT_EQ(distance(2.0 * a, a * 2.0), 0.0);
  EXPECT_EQ(distance(2.0 * a, v3(2, 4, 6)), 0.0);
  static_assert(dot(Vec3{{1, 2, 3}}, Vec3{{4, 5, 6}}) == 32.0);  // usable in constant expressions
}

}  // namespace
}  // namespace numfrac

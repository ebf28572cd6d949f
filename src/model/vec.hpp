// Small fixed-size vector and quaternion math used by laws, kernels and builders.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>

namespace numfrac {

template <int D>
struct Vec {
  std::array<double, D> c{};

  constexpr double& operator[](std::size_t i) { return c[i]; }
  constexpr double operator[](std::size_t i) const { return c[i]; }

  constexpr Vec& operator+=(const Vec& o) {
    for (int i = 0; i < D; ++i) c[i] += o.c[i];
    return *this;
  }
  constexpr Vec& operator-=(const Vec& o) {
    for (int i = 0; i < D; ++i) c[i] -= o.c[i];
    return *this;
  }
  constexpr Vec& operator*=(double s) {
    for (int i = 0; i < D; ++i) c[i] *= s;
    return *this;
  }
};

using Vec2 = Vec<2>;
using Vec3 = Vec<3>;

template <int D>
constexpr Vec<D> operator+(Vec<D> a, const Vec<D>& b) {
  return a += b;
}
template <int D>
constexpr Vec<D> operator-(Vec<D> a, const Vec<D>& b) {
  return a -= b;
}
template <int D>
constexpr Vec<D> operator-(Vec<D> a) {
  return a *= -1.0;
}
template <int D>
constexpr Vec<D> operator*(double s, Vec<D> a) {
  return a *= s;
}
template <int D>
constexpr Vec<D> operator*(Vec<D> a, double s) {
  return a *= s;
}

template <int D>
constexpr double dot(const Vec<D>& a, const Vec<D>& b) {
  double s = 0.0;
  for (int i = 0; i < D; ++i) s += a.c[i] * b.c[i];
  return s;
}
template <int D>
inline double norm(const Vec<D>& a) {
  return std::sqrt(dot(a, a));
}

constexpr Vec3 cross(const Vec3& a, const Vec3& b) {
  return {{a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]}};
}
// z-component of the 2D cross product.
constexpr double cross(const Vec2& a, const Vec2& b) { return a[0] * b[1] - a[1] * b[0]; }

// Unit quaternion w + x i + y j + z k; rotates body-frame vectors into the space frame.
struct Quat {
  double w = 1.0, x = 0.0, y = 0.0, z = 0.0;
};

constexpr Quat operator*(const Quat& a, const Quat& b) {
  return {a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
          a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}
constexpr Quat conjugate(const Quat& q) { return {q.w, -q.x, -q.y, -q.z}; }

inline Quat normalized(const Quat& q) {
  const double n = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
  return {q.w / n, q.x / n, q.y / n, q.z / n};
}

// v' = q v q*, expanded (t = 2 u x v; v' = v + w t + u x t).
constexpr Vec3 rotate(const Quat& q, const Vec3& v) {
  const Vec3 u{{q.x, q.y, q.z}};
  const Vec3 t = 2.0 * cross(u, v);
  return v + q.w * t + cross(u, t);
}
constexpr Vec3 rotate_inverse(const Quat& q, const Vec3& v) { return rotate(conjugate(q), v); }

// Quaternion of the rotation by the rotation vector phi (axis * angle), exact for any angle.
inline Quat quat_from_rotation_vector(const Vec3& phi) {
  const double angle = norm(phi);
  if (angle < 1e-8) {
    // Taylor series of cos(a/2) and sin(a/2)/a; exact to round-off below 1e-8 rad.
    const double half_sinc = 0.5 - angle * angle / 48.0;
    return normalized({1.0 - angle * angle / 8.0, half_sinc * phi[0], half_sinc * phi[1], half_sinc * phi[2]});
  }
  const double s = std::sin(0.5 * angle) / angle;
  return {std::cos(0.5 * angle), s * phi[0], s * phi[1], s * phi[2]};
}

inline Quat quat_from_axis_angle(Vec3 axis, double angle) {
  axis *= 1.0 / norm(axis);
  return quat_from_rotation_vector(angle * axis);
}

// Rotation vector (axis * angle, angle in [0, pi]) of a unit quaternion.
inline Vec3 rotation_vector(Quat q) {
  if (q.w < 0.0) q = {-q.w, -q.x, -q.y, -q.z};
  const Vec3 u{{q.x, q.y, q.z}};
  const double s = norm(u);
  if (s < 1e-12) return 2.0 * u;
  return (2.0 * std::atan2(s, q.w) / s) * u;
}

}  // namespace numfrac

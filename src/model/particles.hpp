// Particle store: structure of arrays, one contiguous array per field.
// Owned particles occupy [0, n_owned), ghosts [n_owned, n_owned + n_ghost).
#pragma once

#include <cstdint>
#include <vector>

#include "model/vec.hpp"

namespace numfrac {

// What differs between 2D discs (x, y, theta) and 3D spheres (x, y, z, unit quaternion).
template <int D>
struct DimTraits;

template <>
struct DimTraits<2> {
  using Orientation = double;  // angle about z, rad
  using AngularVector = double;  // angular velocity, torque: z-components
  static constexpr int rotational_dofs = 1;
  static constexpr Orientation identity() { return 0.0; }
};

template <>
struct DimTraits<3> {
  using Orientation = Quat;
  using AngularVector = Vec3;
  static constexpr int rotational_dofs = 3;
  static constexpr Orientation identity() { return Quat{}; }
};

template <int D>
using Orientation = typename DimTraits<D>::Orientation;
template <int D>
using AngularVector = typename DimTraits<D>::AngularVector;

inline double angular_dot(double a, double b) { return a * b; }
inline double angular_dot(const Vec3& a, const Vec3& b) { return dot(a, b); }

template <int D>
struct Particles {
  using V = Vec<D>;
  using Orient = Orientation<D>;
  using Ang = AngularVector<D>;

  std::size_t n_owned = 0;
  std::size_t n_ghost = 0;

  std::vector<V> position;           // m
  std::vector<V> initial_position;   // m, for displacement output
  std::vector<V> velocity;           // m/s, at the half step t - dt/2 (leapfrog)
  std::vector<Orient> orientation;   // rad (2D) or unit quaternion body->space (3D)
  std::vector<Ang> angular_velocity; // rad/s, space frame, half step
  std::vector<V> force;              // N, at the current step
  std::vector<Ang> torque;           // N m
  std::vector<double> mass;          // kg
  std::vector<double> inertia;       // kg m^2 (isotropic: discs and spheres)
  std::vector<double> radius;        // m
  std::vector<std::uint16_t> material;
  std::vector<std::uint32_t> group_bits;  // bit g set: member of scene group g
  std::vector<std::int64_t> global_id;

  std::size_t size() const { return n_owned + n_ghost; }

  void resize(std::size_t n) {
    position.resize(n);
    initial_position.resize(n);
    velocity.resize(n);
    orientation.resize(n, DimTraits<D>::identity());
    angular_velocity.resize(n);
    force.resize(n);
    torque.resize(n);
    mass.resize(n);
    inertia.resize(n);
    radius.resize(n);
    material.resize(n);
    group_bits.resize(n);
    global_id.resize(n);
  }

  // Bytes per particle held by the fields above (the memory budget `numfrac check` reports).
  static constexpr std::size_t bytes_per_particle() {
    return 4 * sizeof(V) + sizeof(Orient) + 2 * sizeof(Ang) + 3 * sizeof(double) + sizeof(std::uint16_t) +
           sizeof(std::uint32_t) + sizeof(std::int64_t);
  }
};

}  // namespace numfrac

// Particle store: structure of arrays, one contiguous array per field.
// Owned particles occupy [0, n_owned), ghosts [n_owned, n_owned + n_ghost).
#pragma once

#include <cstdint>
#include <vector>

#include "model/fields.hpp"
#include "model/vec.hpp"

namespace numfrac {

// What differs between 2D discs (x, y, theta) and 3D spheres (x, y, z, unit quaternion).
template <int D>
struct DimTraits;

template <>
struct DimTraits<2> {
  using Orientation = double;    // angle about z, rad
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

  std::vector<V> position;            // m
  std::vector<V> initial_position;    // m, for displacement output
  std::vector<V> velocity;            // m/s, at the half step t - dt/2 (leapfrog)
  std::vector<Orient> orientation;    // rad (2D) or unit quaternion body->space (3D)
  std::vector<Ang> angular_velocity;  // rad/s, space frame, half step
  std::vector<V> force;               // N, at the current step
  std::vector<Ang> torque;            // N m
  std::vector<double> mass;           // kg
  std::vector<double> inertia;        // kg m^2 (isotropic: discs and spheres)
  std::vector<double> radius;         // m
  std::vector<std::uint16_t> material;
  std::vector<std::uint32_t> group_set;  // the scene groups it is in: an index into Body::group_sets
  std::vector<std::int64_t> global_id;

  // The fields, declared once (model/fields.hpp): resize, the memory budget, migration, ghost updates, new
  // ghosts, snapshots and checkpoints iterate over this list. Travels: moves with its particle (and is checkpointed);
  // state: sent to ghosts every step; scratch: recomputed every step; written: a snapshot column
  // (io/snapshot_writer.hpp).
  static constexpr auto fields() {
    using P = Particles;
    constexpr unsigned travels = kFieldTravels | kFieldCheckpointed, state = travels | kFieldState,
                       scratch = kFieldScratch, written = kFieldWritten;
    return std::make_tuple(Field<P, V>{"position", "m", state | written, &P::position},
                           Field<P, V>{"initial_position", "m", travels, &P::initial_position},
                           Field<P, V>{"velocity", "m/s", state | written, &P::velocity},
                           Field<P, Orient>{"orientation", D == 2 ? "rad" : "", state | written, &P::orientation},
                           Field<P, Ang>{"angular_velocity", "rad/s", state, &P::angular_velocity},
                           Field<P, V>{"force", "N", scratch, &P::force},
                           Field<P, Ang>{"torque", "N m", scratch, &P::torque},
                           Field<P, double>{"mass", "kg", travels | written, &P::mass},
                           Field<P, double>{"inertia", "kg m^2", travels, &P::inertia},
                           Field<P, double>{"radius", "m", travels, &P::radius},
                           Field<P, std::uint16_t>{"material", "", travels, &P::material},
                           Field<P, std::uint32_t>{"group_set", "", travels, &P::group_set},
                           Field<P, std::int64_t>{"global_id", "", travels | written, &P::global_id});
  }
  using List = FieldList<Particles>;

  std::size_t size() const { return n_owned + n_ghost; }

  // New items are zero, orientations the identity (Orient{}).
  void resize(std::size_t n) {
    List::for_each([&](const auto& field) { (this->*field.member).resize(n); });
  }

  // Bytes per particle held by the fields above (the memory budget `numfrac check` reports).
  static constexpr std::size_t bytes_per_particle() { return List::bytes_per_item(); }
};

}  // namespace numfrac

// Calving<D>: online iceberg detection ([calving], docs/calving.md, docs/models/calving-detection.md). Every
// `every` steps it labels the clusters of the live-bond graph on any rank count without gathering the body:
// each particle starts with its global id (-1 in the glacier group), and the minimum is propagated over the
// live bonds, inside a rank by union-find and across ranks by sharing the labels with the ghosts until no
// ghost's label changes. Each cluster's particles are then summed on one rank (its id modulo the rank count),
// in global-id order, so the catalogue has the same bits on any ranks x threads. Clusters that hold a particle
// of the glacier group are the glacier; other clusters of at least min_particles are icebergs, the rest debris.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "physics/body.hpp"
#include "run/parts/halo.hpp"
#include "run/parts/part_state.hpp"
#include "scene/scene.hpp"

namespace numfrac {

// One cluster found by a detection (every rank holds the same list, in id order).
struct CalvingCluster {
  std::int64_t id = 0;              // 1 + the smallest global id of its particles
  std::int64_t label = 0;           // the particles' new label: id (an iceberg) or kCalvingDebris
  bool is_new = false;              // an iceberg that was not one at the last detection
  std::int64_t parent = 0;          // where a new iceberg came from: 0 the glacier, else the iceberg's id
  std::int64_t particles = 0;       //
  double volume = 0.0;              // m^3: mass / density summed
  double mass = 0.0;                // kg
  Vec3 centroid{};                  // m, volume-weighted mean of the particle centres
  Vec3 low{}, high{};               // m, bounding box of the particles (centres -+ radius)
  Vec3 extents{};                   // m, principal extents sqrt(12 lambda_k) of the second moments, largest first
  double submerged_fraction = 0.0;  // volume share of particles whose centre is below sea level
  bool floating = false;            // submerged_fraction >= calving.floating_fraction
};

inline constexpr std::int64_t kCalvingGlacier = 0;  // the label of glacier particles
inline constexpr std::int64_t kCalvingDebris = -1;  // the label of particles in clusters below min_particles

template <int D>
class Calving {
 public:
  Calving(const Scene& scene, const Body<D>& body);

  bool enabled() const { return enabled_; }
  // Whether a detection is due at the state of `step` (after the bond pass of that step).
  bool due(std::int64_t step) const { return enabled_ && step > 0 && step % every_ == 0; }

  // Labels the clusters of the current state (collective), books new icebergs and a row of calving.csv.
  void detect(const Body<D>& body, Halo<D>& halo, std::int64_t step, double time);

  // Output rows (the same on every rank; the run loop writes rank 0's).
  static std::vector<std::string> iceberg_columns();
  static std::vector<std::string> calving_columns();
  std::vector<std::vector<double>> take_iceberg_rows() { return std::exchange(iceberg_rows_, {}); }
  std::vector<std::vector<double>> take_calving_rows() { return std::exchange(calving_rows_, {}); }
  // calving_front.csv (3D, calving.front_bin_width > 0): per detection, a row per across-flow bin that holds
  // glacier particles: the bin's across-flow range and the largest x . seaward of its glacier particles.
  bool writes_front_bins() const { return enabled_ && front_bin_width_ > 0.0; }
  static std::vector<std::string> front_columns();
  std::vector<std::vector<double>> take_front_rows() { return std::exchange(front_rows_, {}); }

  // Per owned particle: 0 the glacier (or no detection yet), an iceberg's id, or -1 debris.
  const std::vector<std::int64_t>& labels() const { return label_; }
  // The clusters of the last detection, in id order.
  const std::vector<CalvingCluster>& clusters() const { return clusters_; }
  std::int64_t detections() const { return detections_; }
  std::int64_t icebergs_reported() const { return icebergs_reported_; }
  double seconds() const { return seconds_; }  // wall time spent detecting, on this rank

  // The labels travel with their particles (migration, checkpoint rows): one value per owned particle.
  std::size_t travelling_values() const { return enabled_ ? 1 : 0; }
  void pack_travelling(std::size_t a, double* out) const;
  // Called with the owned particles' values in order once the particles have arrived (n_owned values).
  void unpack_travelling(std::size_t n_owned, const std::vector<double>& values);

  // The running totals checkpoints hold (the same on every rank).
  void save_state(PartStateOut& out) const { state_fields(*this, out); }
  void restore_state(PartStateIn& in) { state_fields(*this, in); }

 private:
  template <class Self, class State>
  static void state_fields(Self& self, State& state) {
    if (!self.enabled_) return;
    state.field(self.previous_volume_);
    state.field(self.previous_time_);
    state.field(self.icebergs_reported_);
    state.field(self.detections_);
  }

  bool enabled_ = false;
  std::int64_t every_ = 1;
  std::int64_t min_particles_ = 1;
  std::vector<std::uint8_t> glacier_set_;  // per group set: whether it holds the glacier group
  Vec3 seaward_{};
  double floating_fraction_ = 1.0;
  double front_bin_width_ = 0.0;               // m
  bool front_excludes_glacier_group_ = false;  // the front over the glacier's particles outside its group
  Vec3 across_{};                              // unit, horizontal, across flow: vertical x seaward
  OceanSpec ocean_;
  std::vector<double> density_of_material_;  // kg/m^3

  std::vector<std::int64_t> label_;  // per owned particle
  std::vector<CalvingCluster> clusters_;
  std::vector<std::vector<double>> iceberg_rows_, calving_rows_, front_rows_;
  double previous_volume_ = 0.0;  // m^3, calved at the last detection
  double previous_time_ = 0.0;    // s
  std::int64_t icebergs_reported_ = 0;
  std::int64_t detections_ = 0;
  double seconds_ = 0.0;
};

// The principal extents sqrt(12 lambda_k) of a symmetric second-moment tensor (m^2), largest first: a uniform
// rectangle or box of sides L_k has lambda_k = L_k^2 / 12.
Vec3 principal_extents(const std::array<double, 6>& moments);  // xx, yy, zz, xy, xz, yz

}  // namespace numfrac

#include "run/parts/calving.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <utility>

#include "physics/water_pressure.hpp"

namespace numfrac {
namespace {

// One owned particle outside the glacier, as sent to the rank that sums its cluster.
enum Slot : std::size_t { kLabel, kGid, kPrevious, kVolume, kMass, kX, kY, kZ, kRadius, kSubmerged, kSlots };
// One cluster's summary, as every rank receives it.
constexpr std::size_t kSummarySlots = 24;

struct UnionFind {
  std::vector<std::uint32_t> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
  std::uint32_t find(std::uint32_t a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  }
  void unite(std::uint32_t a, std::uint32_t b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

// What icebergs.csv and the clusters' summaries share: size, centroid, bounding box, extents, floating.
std::vector<double> measures_of(const CalvingCluster& c) {
  return {double(c.particles),
          c.volume,
          c.mass,
          c.centroid[0],
          c.centroid[1],
          c.centroid[2],
          c.low[0],
          c.low[1],
          c.low[2],
          c.high[0],
          c.high[1],
          c.high[2],
          c.extents[0],
          c.extents[1],
          c.extents[2],
          c.submerged_fraction,
          c.floating ? 1.0 : 0.0};
}

// A cluster's summary as every rank receives it (cluster_of reads it back): id, label, new, parent, the
// measures, three values spare.
std::vector<double> summary_of(const CalvingCluster& c) {
  std::vector<double> row = {double(c.id), double(c.label), c.is_new ? 1.0 : 0.0, double(c.parent)};
  const std::vector<double> measures = measures_of(c);
  row.insert(row.end(), measures.begin(), measures.end());
  row.insert(row.end(), {0.0, 0.0, 0.0});
  return row;
}

CalvingCluster cluster_of(const double* s) {
  CalvingCluster c;
  c.id = static_cast<std::int64_t>(s[0]);
  c.label = static_cast<std::int64_t>(s[1]);
  c.is_new = s[2] != 0.0;
  c.parent = static_cast<std::int64_t>(s[3]);
  c.particles = static_cast<std::int64_t>(s[4]);
  c.volume = s[5];
  c.mass = s[6];
  for (int k = 0; k < 3; ++k) {
    c.centroid[k] = s[7 + k];
    c.low[k] = s[10 + k];
    c.high[k] = s[13 + k];
    c.extents[k] = s[16 + k];
  }
  c.submerged_fraction = s[19];
  c.floating = s[20] != 0.0;
  return c;
}

}  // namespace

Vec3 principal_extents(const std::array<double, 6>& m) {
  // Jacobi rotations on the symmetric 3 x 3 matrix (a fixed sweep count: the result is a function of m only).
  double a[3][3] = {{m[0], m[3], m[4]}, {m[3], m[1], m[5]}, {m[4], m[5], m[2]}};
  for (int sweep = 0; sweep < 30; ++sweep) {
    double off = 0.0;
    for (int p = 0; p < 3; ++p)
      for (int q = p + 1; q < 3; ++q) off += a[p][q] * a[p][q];
    if (!(off > 1e-300)) break;
    for (int p = 0; p < 3; ++p)
      for (int q = p + 1; q < 3; ++q) {
        if (a[p][q] == 0.0) continue;
        const double theta = 0.5 * (a[q][q] - a[p][p]) / a[p][q];
        const double t = (theta >= 0.0 ? 1.0 : -1.0) / (std::fabs(theta) + std::sqrt(theta * theta + 1.0));
        const double c = 1.0 / std::sqrt(t * t + 1.0), s = t * c;
        for (int k = 0; k < 3; ++k) {  // columns p, q
          const double akp = a[k][p], akq = a[k][q];
          a[k][p] = c * akp - s * akq;
          a[k][q] = s * akp + c * akq;
        }
        for (int k = 0; k < 3; ++k) {  // rows p, q
          const double apk = a[p][k], aqk = a[q][k];
          a[p][k] = c * apk - s * aqk;
          a[q][k] = s * apk + c * aqk;
        }
      }
  }
  std::array<double, 3> lambda = {a[0][0], a[1][1], a[2][2]};
  std::sort(lambda.begin(), lambda.end(), [](double x, double y) { return x > y; });
  Vec3 extents{};
  for (int k = 0; k < 3; ++k) extents[k] = std::sqrt(std::max(0.0, 12.0 * lambda[static_cast<std::size_t>(k)]));
  return extents;
}

template <int D>
Calving<D>::Calving(const Scene& scene, const Body<D>& body) : enabled_(scene.calving.enabled) {
  if (!enabled_) return;
  const CalvingSpec& c = scene.calving;
  every_ = c.every;
  min_particles_ = c.min_particles;
  std::size_t glacier_group = 0;
  for (std::size_t g = 0; g < scene.groups.size(); ++g)
    if (scene.groups[g].name == c.glacier_group) glacier_group = g;
  // Per set of groups (the table is the same on every rank and for the whole run): whether it holds the group.
  for (std::uint32_t set = 0; set < body.group_sets.size(); ++set)
    glacier_set_.push_back(body.group_sets.contains(set, glacier_group) ? 1 : 0);
  seaward_ = c.seaward;
  floating_fraction_ = c.floating_fraction;
  front_bin_width_ = c.front_bin_width;
  front_excludes_glacier_group_ = c.front_excludes_glacier_group;
  across_ = cross(Vec3{0.0, 0.0, 1.0}, seaward_);  // 3D: z up, so a right-handed (seaward, across, up)
  ocean_ = scene.ocean;
  for (const MaterialSpec& m : scene.materials) density_of_material_.push_back(m.density);
  label_.assign(body.particles.n_owned, kCalvingGlacier);
}

template <int D>
std::vector<std::string> Calving<D>::iceberg_columns() {
  return {"step",    "time",     "id",       "parent",   "particles",
          "volume",  "mass",     "x",        "y",        "z",
          "min_x",   "min_y",    "min_z",    "max_x",    "max_y",
          "max_z",   "extent_1", "extent_2", "extent_3", "submerged_fraction",
          "floating"};
}

template <int D>
std::vector<std::string> Calving<D>::calving_columns() {
  return {
      "step",           "time",          "glacier_particles", "icebergs", "icebergs_calved", "calved_volume",
      "iceberg_volume", "debris_volume", "calving_rate",      "front",    "largest_iceberg", "largest_iceberg_volume"};
}

template <int D>
std::vector<std::string> Calving<D>::front_columns() {
  return {"step", "time", "bin", "across_min", "across_max", "front"};
}

template <int D>
void Calving<D>::pack_travelling(std::size_t a, double* out) const {
  out[0] = static_cast<double>(a < label_.size() ? label_[a] : kCalvingGlacier);
}

template <int D>
void Calving<D>::unpack_travelling(std::size_t n_owned, const std::vector<double>& values) {
  label_.assign(n_owned, kCalvingGlacier);
  for (std::size_t a = 0; a < n_owned && a < values.size(); ++a) label_[a] = static_cast<std::int64_t>(values[a]);
}

template <int D>
void Calving<D>::detect(const Body<D>& body, Halo<D>& halo, std::int64_t step, double time) {
  const auto start = std::chrono::steady_clock::now();
  const Particles<D>& p = body.particles;
  const Bonds<D>& b = body.bonds;
  const std::size_t n = p.size(), owned = p.n_owned;
  label_.resize(owned, kCalvingGlacier);

  // 1. Labels: the minimum over each cluster of (glacier group: -1, else the global id), as doubles (exact
  // below 2^53) so that they travel through the ghost share.
  std::vector<double> label(n);
  for (std::size_t a = 0; a < n; ++a)
    label[a] = glacier_set_[p.group_set[a]] ? -1.0 : static_cast<double>(p.global_id[a]);
  UnionFind local(n);
  for (std::size_t k = 0; k < b.size(); ++k)
    if (b.alive[k]) local.unite(static_cast<std::uint32_t>(b.i[k]), static_cast<std::uint32_t>(b.j[k]));
  std::vector<std::uint32_t> root(n);
  for (std::size_t a = 0; a < n; ++a) root[a] = local.find(static_cast<std::uint32_t>(a));
  std::vector<double> smallest(n);
  for (;;) {
    std::fill(smallest.begin(), smallest.end(), std::numeric_limits<double>::infinity());
    for (std::size_t a = 0; a < n; ++a) smallest[root[a]] = std::min(smallest[root[a]], label[a]);
    for (std::size_t a = 0; a < n; ++a) label[a] = smallest[root[a]];
    if (!halo.distributed()) break;
    const std::vector<double> shared = halo.share_with_ghosts(
        p, std::vector<double>(label.begin(), label.begin() + static_cast<std::ptrdiff_t>(owned)));
    bool changed = false;
    for (std::size_t a = owned; a < n; ++a)
      if (shared[a] < label[a]) {
        label[a] = shared[a];
        changed = true;
      }
    if (!halo.any(changed)) break;
  }

  // 2. Each owned particle outside the glacier goes to the rank that sums its cluster; the glacier's front and
  // particle count are reduced here.
  const int ranks = halo.ranks();
  const int vertical = D - 1;
  const double sea_level =
      ocean_.enabled ? SeaLevel{ocean_.sea_level, ocean_.tide_amplitude, ocean_.tide_period, ocean_.tide_phase}.at(time)
                     : -std::numeric_limits<double>::infinity();
  std::vector<std::vector<double>> send(static_cast<std::size_t>(ranks));
  std::vector<std::pair<int, std::size_t>> sent_from;  // (destination, owned particle), in send order per rank
  double front = -std::numeric_limits<double>::infinity();
  std::map<std::int64_t, double> front_of_bin;  // across-flow bin -> its glacier front
  const auto raise_front = [&](std::int64_t bin, double x) {
    const auto [at, added] = front_of_bin.emplace(bin, x);
    if (!added) at->second = std::max(at->second, x);
  };
  std::int64_t glacier_particles = 0;
  for (std::size_t a = 0; a < owned; ++a) {
    Vec3 x{};
    for (int c = 0; c < D; ++c) x[c] = p.position[a][c];
    if (label[a] < 0.0) {
      ++glacier_particles;
      // The glacier group (a held bed layer) may reach past the ice's front: then it is left out of the front.
      const bool on_front = !front_excludes_glacier_group_ || !glacier_set_[p.group_set[a]];
      if (on_front) front = std::max(front, dot(x, seaward_));
      if (on_front && front_bin_width_ > 0.0) {
        raise_front(static_cast<std::int64_t>(std::floor(dot(x, across_) / front_bin_width_)), dot(x, seaward_));
      }
      label_[a] = kCalvingGlacier;
      continue;
    }
    const auto id = static_cast<std::int64_t>(label[a]);
    const int to = static_cast<int>(id % ranks);
    const double density = density_of_material_[p.material[a]];
    std::vector<double>& out = send[static_cast<std::size_t>(to)];
    out.insert(out.end(),
               {label[a], static_cast<double>(p.global_id[a]), static_cast<double>(label_[a]), p.mass[a] / density,
                p.mass[a], x[0], x[1], x[2], p.radius[a], x[vertical] < sea_level ? 1.0 : 0.0});
    sent_from.emplace_back(to, a);
  }
  const std::vector<std::vector<double>> received = halo.all_to_all(send);

  // 3. Here: the clusters whose id this rank sums, each over its particles in global-id order.
  struct Row {
    const double* values;
    std::size_t from, index;  // source rank, place among that rank's rows
  };
  std::vector<Row> rows;
  for (std::size_t r = 0; r < received.size(); ++r)
    for (std::size_t q = 0; q + kSlots <= received[r].size(); q += kSlots)
      rows.push_back({&received[r][q], r, q / kSlots});
  std::sort(rows.begin(), rows.end(), [](const Row& x, const Row& y) {
    return x.values[kLabel] != y.values[kLabel] ? x.values[kLabel] < y.values[kLabel] : x.values[kGid] < y.values[kGid];
  });
  std::vector<std::vector<double>> reply(received.size());
  for (std::size_t r = 0; r < received.size(); ++r) reply[r].resize(received[r].size() / kSlots);
  std::vector<double> summaries;
  for (std::size_t first = 0; first < rows.size();) {
    std::size_t last = first;
    while (last < rows.size() && rows[last].values[kLabel] == rows[first].values[kLabel]) ++last;
    CalvingCluster c;
    c.id = static_cast<std::int64_t>(rows[first].values[kGid]) + 1;
    c.particles = static_cast<std::int64_t>(last - first);
    c.low = {HUGE_VAL, HUGE_VAL, D == 2 ? 0.0 : HUGE_VAL};
    c.high = {-HUGE_VAL, -HUGE_VAL, D == 2 ? 0.0 : -HUGE_VAL};
    Vec3 moment{};
    double submerged = 0.0;
    for (std::size_t q = first; q < last; ++q) {
      const double* v = rows[q].values;
      c.volume += v[kVolume];
      c.mass += v[kMass];
      submerged += v[kSubmerged] * v[kVolume];
      for (int k = 0; k < D; ++k) {
        moment[k] += v[kVolume] * v[kX + k];
        c.low[k] = std::min(c.low[k], v[kX + k] - v[kRadius]);
        c.high[k] = std::max(c.high[k], v[kX + k] + v[kRadius]);
      }
    }
    c.centroid = (1.0 / c.volume) * moment;
    std::array<double, 6> second{};  // xx, yy, zz, xy, xz, yz about the centroid, per unit volume
    for (std::size_t q = first; q < last; ++q) {
      const double* v = rows[q].values;
      const Vec3 d{v[kX] - c.centroid[0], v[kY] - c.centroid[1], D == 2 ? 0.0 : v[kZ] - c.centroid[2]};
      second[0] += v[kVolume] * d[0] * d[0];
      second[1] += v[kVolume] * d[1] * d[1];
      second[2] += v[kVolume] * d[2] * d[2];
      second[3] += v[kVolume] * d[0] * d[1];
      second[4] += v[kVolume] * d[0] * d[2];
      second[5] += v[kVolume] * d[1] * d[2];
    }
    for (double& s : second) s /= c.volume;
    c.extents = principal_extents(second);
    c.submerged_fraction = submerged / c.volume;
    c.floating = c.submerged_fraction >= floating_fraction_;
    // The cluster's smallest particle says where it was at the last detection: clusters only split, so every
    // particle of it was in that particle's cluster.
    const auto previous = static_cast<std::int64_t>(rows[first].values[kPrevious]);
    if (c.particles < min_particles_) {
      c.label = kCalvingDebris;
    } else {
      c.label = c.id;
      c.is_new = previous != c.id;
      c.parent = previous;
    }
    for (std::size_t q = first; q < last; ++q) reply[rows[q].from][rows[q].index] = static_cast<double>(c.label);
    const std::vector<double> s = summary_of(c);
    summaries.insert(summaries.end(), s.begin(), s.end());
    first = last;
  }

  // 4. The new labels back to the particles' ranks; every cluster's summary to every rank.
  const std::vector<std::vector<double>> labels_back = halo.all_to_all(reply);
  std::vector<std::size_t> taken(static_cast<std::size_t>(ranks), 0);
  for (const auto& [to, a] : sent_from)
    label_[a] =
        static_cast<std::int64_t>(labels_back[static_cast<std::size_t>(to)][taken[static_cast<std::size_t>(to)]++]);
  const std::vector<std::vector<double>> all =
      halo.all_to_all(std::vector<std::vector<double>>(static_cast<std::size_t>(ranks), summaries));
  clusters_.clear();
  for (const std::vector<double>& from : all)
    for (std::size_t q = 0; q + kSummarySlots <= from.size(); q += kSummarySlots)
      clusters_.push_back(cluster_of(&from[q]));
  std::sort(clusters_.begin(), clusters_.end(),
            [](const CalvingCluster& x, const CalvingCluster& y) { return x.id < y.id; });

  // 5. The catalogue's new rows and this detection's row, from the clusters in id order.
  front = halo.max(front);
  glacier_particles = halo.sum(glacier_particles);
  if (front_bin_width_ > 0.0) {
    // Every rank's (bin, front) pairs to every rank; the maximum per bin does not depend on the order.
    std::vector<double> mine;
    for (const auto& [bin, x] : front_of_bin) mine.insert(mine.end(), {double(bin), x});
    if (halo.distributed())
      for (const std::vector<double>& from :
           halo.all_to_all(std::vector<std::vector<double>>(static_cast<std::size_t>(ranks), mine)))
        for (std::size_t q = 0; q + 2 <= from.size(); q += 2)
          raise_front(static_cast<std::int64_t>(from[q]), from[q + 1]);
    for (const auto& [bin, x] : front_of_bin)
      front_rows_.push_back(
          {double(step), time, double(bin), double(bin) * front_bin_width_, double(bin + 1) * front_bin_width_, x});
  }
  double iceberg_volume = 0.0, debris_volume = 0.0;
  std::int64_t icebergs = 0;
  const CalvingCluster* largest = nullptr;
  for (const CalvingCluster& c : clusters_) {
    if (c.label == kCalvingDebris) {
      debris_volume += c.volume;
      continue;
    }
    ++icebergs;
    iceberg_volume += c.volume;
    if (!largest || c.volume > largest->volume) largest = &c;
    if (!c.is_new) continue;
    ++icebergs_reported_;
    std::vector<double> row = {double(step), time, double(c.id), double(c.parent)};
    const std::vector<double> measures = measures_of(c);
    row.insert(row.end(), measures.begin(), measures.end());
    iceberg_rows_.push_back(std::move(row));
  }
  const double calved = iceberg_volume + debris_volume;
  const double rate = time > previous_time_ ? (calved - previous_volume_) / (time - previous_time_) : 0.0;
  calving_rows_.push_back({double(step), time, double(glacier_particles), double(icebergs), double(icebergs_reported_),
                           calved, iceberg_volume, debris_volume, rate, front, largest ? double(largest->id) : 0.0,
                           largest ? largest->volume : 0.0});
  previous_volume_ = calved;
  previous_time_ = time;
  ++detections_;
  seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

template class Calving<2>;
template class Calving<3>;

}  // namespace numfrac

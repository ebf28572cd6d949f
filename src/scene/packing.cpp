#include "scene/packing.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include <Random123/philox.h>
#include <Random123/uniform.hpp>

namespace numfrac {

double packing_uniform(std::uint64_t seed, std::uint64_t index, std::uint64_t stream) {
  r123::Philox2x64 philox;
  const r123::Philox2x64::ctr_type counter = {{index, stream}};
  const r123::Philox2x64::key_type key = {{seed ^ 0x5061636b696e6721ULL}};  // "Packing!": apart from bond draws
  return r123::u01<double>(philox(counter, key)[0]);
}

namespace {

// A uniform grid of cells over a box with a counting sort of particles into them: cell_start[c] ..
// cell_start[c + 1] index `sorted`. Periodic or not; the cell edge is at least `min_edge`.
struct CellGrid {
  std::array<long, 3> count{1, 1, 1};
  Vec3 origin{}, edge{};
  std::vector<std::size_t> cell_start;
  std::vector<std::int32_t> sorted;
  std::vector<std::int64_t> cell_of;

  void build(const std::vector<Vec3>& x, int dims, const Vec3& lo, const Vec3& extent, double min_edge,
             std::size_t max_cells) {
    origin = lo;
    double h = min_edge;
    for (;;) {
      double cells = 1.0;
      for (int k = 0; k < dims; ++k) cells *= std::max(1.0, std::floor(extent[k] / h));
      if (cells <= static_cast<double>(max_cells)) break;
      h *= 1.25;  // coarser cells: still correct, fewer of them
    }
    for (int k = 0; k < 3; ++k) {
      count[k] = k < dims ? std::max(1L, static_cast<long>(std::floor(extent[k] / h))) : 1;
      edge[k] = k < dims ? extent[k] / static_cast<double>(count[k]) : 1.0;
    }
    const std::size_t n_cells = static_cast<std::size_t>(count[0] * count[1] * count[2]);
    cell_of.resize(x.size());
#pragma omp parallel for schedule(static)
    for (std::size_t a = 0; a < x.size(); ++a) {
      std::array<long, 3> c{0, 0, 0};
      for (int k = 0; k < dims; ++k)
        c[k] = std::clamp(static_cast<long>(std::floor((x[a][k] - origin[k]) / edge[k])), 0L, count[k] - 1);
      cell_of[a] = (c[2] * count[1] + c[1]) * count[0] + c[0];
    }
    cell_start.assign(n_cells + 1, 0);
    for (std::size_t a = 0; a < x.size(); ++a) ++cell_start[cell_of[a] + 1];
    std::partial_sum(cell_start.begin(), cell_start.end(), cell_start.begin());
    sorted.resize(x.size());
    std::vector<std::size_t> fill(cell_start.begin(), cell_start.end() - 1);
    for (std::size_t a = 0; a < x.size(); ++a) sorted[fill[cell_of[a]]++] = static_cast<std::int32_t>(a);
  }

  // The stencil of every cell, once per build: stencil_of[c * 27 ..], stencil_size[c] entries.
  std::vector<std::int64_t> stencil_of;
  std::vector<std::uint8_t> stencil_size;
  void precompute_stencils(int dims, bool periodic) {
    const std::size_t n_cells = cell_start.size() - 1;
    stencil_of.resize(27 * n_cells);
    stencil_size.resize(n_cells);
#pragma omp parallel for schedule(static)
    for (std::size_t c = 0; c < n_cells; ++c) {
      std::array<std::int64_t, 27> cells;
      const int n = stencil(static_cast<std::int64_t>(c), dims, periodic, cells);
      std::copy(cells.begin(), cells.begin() + n, stencil_of.begin() + static_cast<std::ptrdiff_t>(27 * c));
      stencil_size[c] = static_cast<std::uint8_t>(n);
    }
  }

  std::array<long, 3> coords(std::int64_t c) const {
    return {c % count[0], (c / count[0]) % count[1], c / (count[0] * count[1])};
  }

  // The distinct cells of the 3^dims stencil around cell c (wrapped when periodic, clipped otherwise).
  int stencil(std::int64_t c, int dims, bool periodic, std::array<std::int64_t, 27>& out) const {
    const auto base = coords(c);
    int n = 0;
    for (long dz = (dims == 3 ? -1 : 0); dz <= (dims == 3 ? 1 : 0); ++dz)
      for (long dy = -1; dy <= 1; ++dy)
        for (long dx = -1; dx <= 1; ++dx) {
          std::array<long, 3> q{base[0] + dx, base[1] + dy, base[2] + dz};
          bool outside = false;
          for (int k = 0; k < 3; ++k) {
            if (q[k] >= 0 && q[k] < count[k]) continue;
            if (periodic) q[k] = (q[k] % count[k] + count[k]) % count[k];
            else outside = true;
          }
          if (outside) continue;
          const std::int64_t id = (q[2] * count[1] + q[1]) * count[0] + q[0];
          if (std::find(out.begin(), out.begin() + n, id) == out.begin() + n) out[n++] = id;
        }
    std::sort(out.begin(), out.begin() + n);
    return n;
  }
};

template <int D>
double particle_volume(double r) {
  return D == 2 ? M_PI * r * r : 4.0 / 3.0 * M_PI * r * r * r;
}

template <int D>
class Jammer {
 public:
  Jammer(const std::vector<double>& radii, const Vec3& box, const JammingOptions& options)
      : r_(radii), box_(box), options_(options) {
    const std::size_t n = r_.size();
    x_.resize(n);
    velocity_.assign(n, Vec3{});
    step_.assign(n, Vec3{});
    volume_.resize(n);
    for (std::size_t a = 0; a < n; ++a) {
      volume_[a] = particle_volume<D>(r_[a]);
      for (int k = 0; k < D; ++k) x_[a][k] = box_[k] * packing_uniform(options.seed, a, 10 + k);
    }
    // Particle order along the cells of the box, so that neighbours are near in memory (the radii stay with
    // their particles: the order is a fixed function of the draws).
    {
      CellGrid g;
      const double edge = 2.0 * *std::max_element(r_.begin(), r_.end());
      g.build(x_, D, Vec3{}, box_, edge, x_.size() + 64);
      std::vector<Vec3> x(n);
      std::vector<double> r(n);
      for (std::size_t k = 0; k < n; ++k) {
        x[k] = x_[g.sorted[k]];
        r[k] = r_[g.sorted[k]];
      }
      x_.swap(x);
      r_.swap(r);
      for (std::size_t a = 0; a < n; ++a) volume_[a] = particle_volume<D>(r_[a]);
    }
    r_max_ = *std::max_element(r_.begin(), r_.end());
    double r_sum = 0.0;
    for (double r : r_) r_sum += r;
    skin_ = 0.3 * r_sum / static_cast<double>(n);
    for (int k = 0; k < D; ++k) inverse_box_[k] = 1.0 / box_[k];
  }

  double fraction_at(double s) const {
    double v = 0.0;
    for (double w : volume_) v += w;
    double box_volume = 1.0;
    for (int k = 0; k < D; ++k) box_volume *= box_[k];
    return v * std::pow(s, D) / box_volume;
  }

  PeriodicPacking run(double s_start) {
    s_ = s_start;
    PeriodicPacking out;
    // Growth is accepted at a looser overlap (cheaper sweeps far from jamming); the jammed state is then
    // relaxed to the tolerance, shrinking a little where it cannot be.
    const double tight = options_.overlap_tolerance, loose = options_.growth_tolerance;
    relax(tight > loose ? tight : loose, 4000);
    double s_ok = s_;
    std::vector<Vec3> x_ok = x_;
    double growth = 0.02;
    const double growth_min = 2e-5, growth_max = 0.05;
    const int max_sweeps = options_.sweeps_per_growth;
    // The growth tolerance tightens from `loose` far from jamming to the final one near it, where the
    // overlaps of the loose phase have long been relaxed away.
    const double start_fraction = fraction_at(s_);
    const double near = options_.expected_fraction * 0.92;
    auto tolerance_now = [&] {
      const double f = fraction_at(s_);
      const double w = std::clamp((near - f) / std::max(near - start_fraction, 1e-12), 0.0, 1.0);
      return tight + (std::max(loose, tight) - tight) * w;
    };
    while (growth >= growth_min) {
      s_ = s_ok * (1.0 + growth);
      const int used = relax(tolerance_now(), max_sweeps);
      if (used >= 0) {
        s_ok = s_;
        x_ok = x_;
        ++out.growth_steps;
        if (used < max_sweeps / 4) growth = std::min(growth * 1.5, growth_max);
      } else {
        x_ = x_ok;
        s_ = s_ok;
        list_valid_ = false;
        growth *= 0.5;
      }
    }
    double worst_ok = 0.0;
    for (;;) {
      const int used = relax(tight, 400);
      if (used >= 0) {
        s_ok = s_;
        x_ok = x_;
        worst_ok = largest_overlap();
        break;
      }
      s_ *= 1.0 - 0.5 * loose;
    }
    // Rescale: radii s r -> r is the box and the positions shrunk by 1 / s.
    out.radius = r_;
    out.position.resize(x_ok.size());
    for (std::size_t a = 0; a < x_ok.size(); ++a) {
      for (int k = 0; k < D; ++k) {
        double v = x_ok[a][k] - box_[k] * std::floor(x_ok[a][k] * inverse_box_[k]);
        if (v >= box_[k]) v -= box_[k];
        out.position[a][k] = v / s_ok;
      }
    }
    for (int k = 0; k < D; ++k) out.box[k] = box_[k] / s_ok;
    out.packing_fraction = fraction_at(s_ok);
    out.max_overlap = worst_ok;
    out.sweeps = sweeps_;
    out.list_builds = builds_;
    return out;
  }

  // Growth on a fixed schedule (docs/models/random-packing.md, "Grown packings"): the radii grow from s_start
  // to s_target in `steps` steps that shrink towards the end, each relaxed by at most `sweeps_per_step`
  // sweeps; then at most `final_sweeps` sweeps towards the tolerance, and the radii are shrunk by exactly what
  // the largest overlap left exceeds it. The sweep count is fixed, so the cost is O(N).
  PeriodicPacking run_scheduled(double s_start, double s_target, int steps, int sweeps_per_step, int final_sweeps) {
    PeriodicPacking out;
    const double tight = options_.overlap_tolerance, loose = std::max(options_.growth_tolerance, tight);
    s_ = s_start;
    relax(loose, sweeps_per_step * 4);
    const double log_start = std::log(s_start), log_span = std::log(s_target) - log_start;
    for (int i = 1; i <= steps; ++i) {
      const double t = static_cast<double>(i) / steps;
      const double u = 1.0 - (1.0 - t) * (1.0 - t);  // equal steps in u: the growth per step falls to 0 at the end
      s_ = std::exp(log_start + u * log_span);
      relax(tight + (loose - tight) * (1.0 - u), sweeps_per_step);
      ++out.growth_steps;
    }
    relax(tight, final_sweeps);
    const double worst = largest_overlap();
    // overlap / contact = 1 - d / (s (r_a + r_b)): at s' = s (1 - worst) / (1 - tight) the worst pair is at tight.
    if (worst > tight) s_ *= (1.0 - worst) / (1.0 - tight) * (1.0 - 1e-12);
    list_valid_ = false;
    out.max_overlap = largest_overlap();
    out.radius = r_;
    out.position.resize(x_.size());
    for (std::size_t a = 0; a < x_.size(); ++a)
      for (int k = 0; k < D; ++k) {
        double v = x_[a][k] - box_[k] * std::floor(x_[a][k] * inverse_box_[k]);
        if (v >= box_[k]) v -= box_[k];
        out.position[a][k] = v / s_;
      }
    for (int k = 0; k < D; ++k) out.box[k] = box_[k] / s_;
    out.packing_fraction = fraction_at(s_);
    out.sweeps = sweeps_;
    out.list_builds = builds_;
    return out;
  }

 private:
  // Sweeps until the largest overlap is below `tolerance`: the number of sweeps it took, or -1 if it did not
  // get there within `max_sweeps` (the positions are then those of the last sweep).
  int relax(double tolerance, int max_sweeps) {
    std::fill(velocity_.begin(), velocity_.end(), Vec3{});
    for (int it = 0; it < max_sweeps; ++it) {
      if (sweep(tolerance)) return it;
      apply();
    }
    return -1;
  }

  Vec3 minimum_image(const Vec3& d) const {
    Vec3 out{};
    for (int k = 0; k < D; ++k) out[k] = d[k] - box_[k] * std::nearbyint(d[k] * inverse_box_[k]);
    return out;
  }

  // Full Verlet list (each pair from both ends, so a particle sums its own pushes: no atomics, thread-count
  // independent), pairs within s (r_a + r_b) + skin.
  void build_list() {
    for (std::size_t a = 0; a < x_.size(); ++a)
      for (int k = 0; k < D; ++k) {
        x_[a][k] -= box_[k] * std::floor(x_[a][k] * inverse_box_[k]);
        if (x_[a][k] >= box_[k]) x_[a][k] -= box_[k];
      }
    for (int code = 0; code < 27; ++code)
      for (int k = 0; k < 3; ++k)
        shift_[code][k] = k < D ? box_[k] * static_cast<double>(code / (k == 0 ? 1 : k == 1 ? 3 : 9) % 3 - 1) : 0.0;
    const double reach = 2.0 * r_max_ * s_ + skin_;
    grid_.build(x_, D, Vec3{}, box_, reach, 4 * x_.size() + 64);
    grid_.precompute_stencils(D, true);
    const std::size_t n = x_.size();
    list_offset_.assign(n + 1, 0);
    auto scan = [&](std::size_t a, auto&& visit) {
      const std::int64_t* cells = grid_.stencil_of.data() + 27 * grid_.cell_of[a];
      const int nc = grid_.stencil_size[grid_.cell_of[a]];
      for (int c = 0; c < nc; ++c)
        for (std::size_t s = grid_.cell_start[cells[c]]; s < grid_.cell_start[cells[c] + 1]; ++s) {
          const std::int32_t b = grid_.sorted[s];
          if (b == static_cast<std::int32_t>(a)) continue;
          const Vec3 raw = x_[b] - x_[a];
          const Vec3 d = minimum_image(raw);
          const double range = s_ * (r_[a] + r_[b]) + skin_;
          double d2 = 0.0;
          for (int k = 0; k < D; ++k) d2 += d[k] * d[k];
          if (d2 >= range * range) continue;
          int code = 0;
          for (int k = 0, weight = 1; k < D; ++k, weight *= 3)
            code += weight * (static_cast<int>(std::lround((d[k] - raw[k]) * inverse_box_[k])) + 1);
          visit(b, static_cast<std::uint8_t>(code));
        }
    };
    // One pass into a fixed number of slots per particle, then compacted (a second, counting pass only if a
    // particle has more candidates than slots).
    const std::size_t slots = 40;
    scratch_.resize(n * slots);
    scratch_shift_.resize(n * slots);
    bool overflow = false;
#pragma omp parallel for schedule(static) reduction(|| : overflow)
    for (std::size_t a = 0; a < n; ++a) {
      std::size_t count = 0;
      scan(a, [&](std::int32_t b, std::uint8_t code) {
        if (count < slots) {
          scratch_[a * slots + count] = b;
          scratch_shift_[a * slots + count] = code;
        }
        ++count;
      });
      overflow = overflow || count > slots;
      list_offset_[a + 1] = count;
    }
    std::partial_sum(list_offset_.begin(), list_offset_.end(), list_offset_.begin());
    list_.resize(list_offset_[n]);
    list_shift_.resize(list_offset_[n]);
    if (!overflow) {
#pragma omp parallel for schedule(static)
      for (std::size_t a = 0; a < n; ++a) {
        const std::size_t count = list_offset_[a + 1] - list_offset_[a];
        std::copy_n(scratch_.begin() + static_cast<std::ptrdiff_t>(a * slots), count,
                    list_.begin() + static_cast<std::ptrdiff_t>(list_offset_[a]));
        std::copy_n(scratch_shift_.begin() + static_cast<std::ptrdiff_t>(a * slots), count,
                    list_shift_.begin() + static_cast<std::ptrdiff_t>(list_offset_[a]));
      }
    } else {
#pragma omp parallel for schedule(static)
      for (std::size_t a = 0; a < n; ++a) {
        std::size_t fill = list_offset_[a];
        scan(a, [&](std::int32_t b, std::uint8_t code) {
          list_shift_[fill] = code;
          list_[fill++] = b;
        });
      }
    }
    x_list_ = x_;
    travelled_max_ = 0.0;
    ++builds_;
    list_s_ = s_;
    list_valid_ = true;
  }

  // Whether every overlap is below tolerance * (r_a + r_b) now, and each particle's push out of its overlaps
  // (stored in step_).
  bool sweep(double tolerance) {
    ++sweeps_;
    if (!list_valid_ || 2.0 * travelled_max_ + 2.0 * r_max_ * (s_ - list_s_) > skin_) build_list();
    double excess = -1.0;
    const std::size_t n = x_.size();
#pragma omp parallel for schedule(static) reduction(max : excess)
    for (std::size_t a = 0; a < n; ++a) {
      Vec3 push{};
      for (std::size_t e = list_offset_[a]; e < list_offset_[a + 1]; ++e) {
        const std::int32_t b = list_[e];
        const Vec3& shift = shift_[list_shift_[e]];
        Vec3 d;
        for (int k = 0; k < D; ++k) d[k] = x_[b][k] + shift[k] - x_[a][k];
        const double contact = s_ * (r_[a] + r_[b]);
        double d2 = 0.0;
        for (int k = 0; k < D; ++k) d2 += d[k] * d[k];
        // Branch-free: most listed pairs do not touch, and the test would mispredict.
        const double distance = std::sqrt(d2);
        const double overlap = std::max(contact - distance, 0.0);
        excess = std::max(excess, overlap - tolerance * contact);
        // The larger particle moves less: each takes the share of the other's volume. Coincident centres
        // (distance 0) would give no direction; the floor on the distance leaves them to their other pairs.
        const double f = overlap * volume_[b] / ((volume_[a] + volume_[b]) * std::max(distance, 1e-9 * contact));
        for (int k = 0; k < D; ++k) push[k] -= f * d[k];
      }
      step_[a] = push;
    }
    return excess <= 0.0;
  }

  // Largest overlap / (r_a + r_b) now (for the report).
  double largest_overlap() {
    if (!list_valid_ || 2.0 * travelled_max_ + 2.0 * r_max_ * (s_ - list_s_) > skin_) build_list();
    double worst = 0.0;
    for (std::size_t a = 0; a < x_.size(); ++a)
      for (std::size_t e = list_offset_[a]; e < list_offset_[a + 1]; ++e) {
        const std::int32_t b = list_[e];
        const Vec3& shift = shift_[list_shift_[e]];
        double d2 = 0.0;
        for (int k = 0; k < D; ++k) d2 += (x_[b][k] + shift[k] - x_[a][k]) * (x_[b][k] + shift[k] - x_[a][k]);
        const double contact = s_ * (r_[a] + r_[b]);
        worst = std::max(worst, (contact - std::sqrt(d2)) / contact);
      }
    return worst;
  }

  // Heavy-ball update: the push plus a share of the last move (faster through the slow modes near jamming).
  void apply() {
    const std::size_t n = x_.size();
    double longest = 0.0;
#pragma omp parallel for schedule(static) reduction(max : longest)
    for (std::size_t a = 0; a < n; ++a) {
      double moved2 = 0.0;
      for (int k = 0; k < D; ++k) {
        velocity_[a][k] = options_.momentum * velocity_[a][k] + step_[a][k];
        x_[a][k] += velocity_[a][k];
        moved2 += (x_[a][k] - x_list_[a][k]) * (x_[a][k] - x_list_[a][k]);
      }
      longest = std::max(longest, moved2);
    }
    travelled_max_ = std::sqrt(longest);
  }

  std::vector<double> r_, volume_;
  Vec3 box_, inverse_box_{};
  JammingOptions options_;
  std::vector<Vec3> x_, velocity_, step_;
  std::vector<Vec3> x_list_;  // positions at the last list build
  long builds_ = 0;
  double travelled_max_ = 0.0;
  std::array<Vec3, 27> shift_{};
  std::vector<std::uint8_t> list_shift_;
  std::vector<std::int32_t> scratch_;
  std::vector<std::uint8_t> scratch_shift_;
  double r_max_ = 0.0, skin_ = 0.0, s_ = 1.0, list_s_ = 0.0;
  bool list_valid_ = false;
  CellGrid grid_;
  std::vector<std::size_t> list_offset_;
  std::vector<std::int32_t> list_;
  long sweeps_ = 0;
};

}  // namespace

PeriodicPacking jam_periodic(int dimension, const std::vector<double>& radii, const Vec3& box_shape,
                             const JammingOptions& options) {
  if (radii.empty()) throw std::invalid_argument("jam_periodic: no particles");
  // Start at a third of the expected jammed fraction: random centres overlap little there.
  const double expected = dimension == 2 ? 0.84 : 0.64;
  JammingOptions with_expected = options;
  with_expected.expected_fraction = expected;
  if (dimension == 2) {
    Jammer<2> j(radii, box_shape, with_expected);
    return j.run(std::sqrt(expected / 3.0 / j.fraction_at(1.0)));
  }
  Jammer<3> j(radii, box_shape, with_expected);
  return j.run(std::cbrt(expected / 3.0 / j.fraction_at(1.0)));
}

PeriodicPacking grow_periodic(int dimension, const std::vector<double>& radii, const Vec3& box_shape,
                              const JammingOptions& options, const GrowthSchedule& schedule) {
  if (radii.empty()) throw std::invalid_argument("grow_periodic: no particles");
  // The target: the jammed fraction of a periodic cube of the first radii (the same distribution), jammed by
  // jam_periodic; its cost does not grow with N.
  const std::size_t sample_size = std::min(radii.size(), schedule.sample_particles);
  const std::vector<double> sample(radii.begin(), radii.begin() + static_cast<std::ptrdiff_t>(sample_size));
  double sample_volume = 0.0;
  for (double r : sample) sample_volume += dimension == 2 ? M_PI * r * r : 4.0 / 3.0 * M_PI * r * r * r;
  const double cube_edge = std::pow(sample_volume / (dimension == 2 ? 0.84 : 0.64), 1.0 / dimension);
  const Vec3 cube{cube_edge, cube_edge, dimension == 2 ? 0.0 : cube_edge};
  const double target = jam_periodic(dimension, sample, cube, options).packing_fraction * schedule.target_factor;
  const double expected = dimension == 2 ? 0.84 : 0.64;
  JammingOptions with_expected = options;
  with_expected.expected_fraction = expected;
  auto run = [&](auto& j) {
    const double f1 = j.fraction_at(1.0);
    return j.run_scheduled(std::pow(expected / 3.0 / f1, 1.0 / dimension), std::pow(target / f1, 1.0 / dimension),
                           schedule.growth_steps, schedule.sweeps_per_step, schedule.final_sweeps);
  };
  PeriodicPacking out;
  if (dimension == 2) {
    Jammer<2> j(radii, box_shape, with_expected);
    out = run(j);
  } else {
    Jammer<3> j(radii, box_shape, with_expected);
    out = run(j);
  }
  out.target_fraction = target;
  return out;
}

std::vector<std::pair<std::int32_t, std::int32_t>> proximity_pairs(const std::vector<Vec3>& x,
                                                                   const std::vector<double>& r, double cutoff) {
  std::vector<std::pair<std::int32_t, std::int32_t>> pairs;
  if (x.empty()) return pairs;
  Vec3 lo = x[0], hi = x[0];
  for (const Vec3& p : x)
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], p[k]);
      hi[k] = std::max(hi[k], p[k]);
    }
  const double r_max = *std::max_element(r.begin(), r.end());
  const double reach = 2.0 * cutoff * r_max;
  Vec3 extent;
  int dims = 0;
  for (int k = 0; k < 3; ++k) {
    extent[k] = hi[k] - lo[k] + 1e-9 * reach;
    if (hi[k] > lo[k]) dims = k + 1;
  }
  dims = std::max(dims, 2);
  CellGrid grid;
  grid.build(x, dims, lo, extent, reach, 4 * x.size() + 64);
  grid.precompute_stencils(dims, false);
  const std::size_t n = x.size();
  std::vector<std::size_t> offset(n + 1, 0);
  auto scan = [&](std::size_t a, auto&& visit) {
    const std::int64_t* cells = grid.stencil_of.data() + 27 * grid.cell_of[a];
    const int nc = grid.stencil_size[grid.cell_of[a]];
    for (int c = 0; c < nc; ++c)
      for (std::size_t s = grid.cell_start[cells[c]]; s < grid.cell_start[cells[c] + 1]; ++s) {
        const std::int32_t b = grid.sorted[s];
        if (b <= static_cast<std::int32_t>(a)) continue;
        const Vec3 d = x[b] - x[a];
        const double range = cutoff * (r[a] + r[b]);
        if (dot(d, d) < range * range) visit(b);
      }
  };
#pragma omp parallel for schedule(static)
  for (std::size_t a = 0; a < n; ++a) {
    std::size_t count = 0;
    scan(a, [&](std::int32_t) { ++count; });
    offset[a + 1] = count;
  }
  std::partial_sum(offset.begin(), offset.end(), offset.begin());
  pairs.resize(offset[n]);
#pragma omp parallel for schedule(static)
  for (std::size_t a = 0; a < n; ++a) {
    std::size_t fill = offset[a];
    scan(a, [&](std::int32_t b) { pairs[fill++] = {static_cast<std::int32_t>(a), b}; });
    std::sort(pairs.begin() + static_cast<std::ptrdiff_t>(offset[a]),
              pairs.begin() + static_cast<std::ptrdiff_t>(fill));
  }
  return pairs;
}

}  // namespace numfrac

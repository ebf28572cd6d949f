#include "scene/raster_geometry.hpp"

#include <algorithm>
#include <limits>

namespace numfrac {
namespace {

// The column from the fields at a map point.
std::optional<IceColumn> column_of(const RasterColumns& c, double x, double y) {
  const std::optional<double> top = c.surface.at(x, y);
  if (!top) return std::nullopt;
  std::optional<double> base;
  if (c.thickness) {
    const std::optional<double> h = c.thickness->at(x, y);
    if (!h) return std::nullopt;
    base = *top - *h;
  }
  if (c.bed) {
    const std::optional<double> b = c.bed->at(x, y);
    if (!b) return std::nullopt;
    base = base ? std::max(*base, *b) : *b;
  }
  if (!(*top > *base)) return std::nullopt;
  return IceColumn{*base, *top};
}

}  // namespace

std::optional<IceColumn> RasterColumns::column(double x, double y) const {
  if (dimension == 3) {
    if (x < window[0] || x > window[2] || y < window[1] || y > window[3]) return std::nullopt;
    return column_of(*this, x, y);
  }
  if (!profile_x.empty()) {
    if (!(x >= profile_x.front() && x <= profile_x.back())) return std::nullopt;
    const auto k = static_cast<std::size_t>(
        std::clamp<std::ptrdiff_t>(std::upper_bound(profile_x.begin(), profile_x.end(), x) - profile_x.begin() - 1, 0,
                                   static_cast<std::ptrdiff_t>(profile_x.size()) - 2));
    const double f = (x - profile_x[k]) / (profile_x[k + 1] - profile_x[k]);
    const double top = (1.0 - f) * profile_top[k] + f * profile_top[k + 1];
    const double base = (1.0 - f) * profile_base[k] + f * profile_base[k + 1];
    if (!(top > base)) return std::nullopt;
    return IceColumn{base, top};
  }
  // Along the line: x is the distance from its first vertex.
  if (!(x >= 0.0 && x <= line_distance.back())) return std::nullopt;
  const auto k = static_cast<std::size_t>(std::clamp<std::ptrdiff_t>(
      std::upper_bound(line_distance.begin(), line_distance.end(), x) - line_distance.begin() - 1, 0,
      static_cast<std::ptrdiff_t>(line_distance.size()) - 2));
  const double f = (x - line_distance[k]) / (line_distance[k + 1] - line_distance[k]);
  return column_of(*this, (1.0 - f) * line[k][0] + f * line[k + 1][0], (1.0 - f) * line[k][1] + f * line[k + 1][1]);
}

void RasterColumns::finish() {
  const int vertical = dimension - 1;
  double low = std::numeric_limits<double>::infinity(), high = -low;
  if (!profile_x.empty()) {
    for (std::size_t k = 0; k < profile_x.size(); ++k) {
      low = std::min(low, profile_base[k]);
      high = std::max(high, profile_top[k]);
    }
    lo[0] = profile_x.front();
    hi[0] = profile_x.back();
  } else {
    // Bilinear values lie between their nodes': the base is at least the lowest bed, and at least the lowest
    // surface less the largest thickness.
    const auto s = surface.range();
    high = s ? s->second : 0.0;
    double base_low = -std::numeric_limits<double>::infinity();
    if (thickness) {
      const auto h = thickness->range();
      base_low = s && h ? s->first - h->second : high;
    }
    if (bed) {
      const auto b = bed->range();
      base_low = std::max(base_low, b ? b->first : high);
    }
    low = base_low;
    if (dimension == 3) {
      lo[0] = window[0];
      lo[1] = window[1];
      hi[0] = window[2];
      hi[1] = window[3];
    } else {
      lo[0] = 0.0;
      hi[0] = line_distance.back();
    }
  }
  lo[vertical] = low;
  hi[vertical] = std::max(high, low);
  if (dimension == 2) lo[2] = hi[2] = 0.0;
}

}  // namespace numfrac

#include "scene/raster_geometry.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>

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

// The point at distance s along the line and the index of its segment; none off the line.
struct LinePoint {
  double x, y;
  std::size_t segment;
};
std::optional<LinePoint> line_point(const RasterColumns& c, double s) {
  if (c.line.size() < 2 || !(s >= 0.0 && s <= c.line_distance.back())) return std::nullopt;
  const auto k = static_cast<std::size_t>(std::clamp<std::ptrdiff_t>(
      std::upper_bound(c.line_distance.begin(), c.line_distance.end(), s) - c.line_distance.begin() - 1, 0,
      static_cast<std::ptrdiff_t>(c.line_distance.size()) - 2));
  const double f = (s - c.line_distance[k]) / (c.line_distance[k + 1] - c.line_distance[k]);
  return LinePoint{(1.0 - f) * c.line[k][0] + f * c.line[k + 1][0], (1.0 - f) * c.line[k][1] + f * c.line[k + 1][1], k};
}

// The table row k with profile_x[k] <= x < profile_x[k + 1] (the last interval at its end) and the fraction.
std::pair<std::size_t, double> profile_interval(const RasterColumns& c, double x) {
  const auto k = static_cast<std::size_t>(
      std::clamp<std::ptrdiff_t>(std::upper_bound(c.profile_x.begin(), c.profile_x.end(), x) - c.profile_x.begin() - 1,
                                 0, static_cast<std::ptrdiff_t>(c.profile_x.size()) - 2));
  return {k, (x - c.profile_x[k]) / (c.profile_x[k + 1] - c.profile_x[k])};
}

}  // namespace

std::optional<IceColumn> RasterColumns::column(double x, double y) const {
  if (dimension == 3) {
    if (x < window[0] || x > window[2] || y < window[1] || y > window[3]) return std::nullopt;
    return column_of(*this, x, y);
  }
  if (!profile_x.empty()) {
    if (!(x >= profile_x.front() && x <= profile_x.back())) return std::nullopt;
    const auto [k, f] = profile_interval(*this, x);
    const double top = (1.0 - f) * profile_top[k] + f * profile_top[k + 1];
    const double base = (1.0 - f) * profile_base[k] + f * profile_base[k + 1];
    if (!(top > base)) return std::nullopt;
    return IceColumn{base, top};
  }
  // Along the line: x is the distance from its first vertex.
  const std::optional<LinePoint> p = line_point(*this, x);
  if (!p) return std::nullopt;
  return column_of(*this, p->x, p->y);
}

std::optional<std::array<double, 2>> RasterColumns::map_point(const Vec3& model) const {
  if (dimension == 3) return std::array<double, 2>{model[0], model[1]};
  const std::optional<LinePoint> p = line_point(*this, model[0]);
  if (!p) return std::nullopt;
  return std::array<double, 2>{p->x, p->y};
}

std::optional<double> RasterColumns::field_at(std::size_t index, const Vec3& model) const {
  const std::optional<std::array<double, 2>> p = map_point(model);
  if (!p) return std::nullopt;
  return fields[index].second.at((*p)[0], (*p)[1]);
}

std::optional<std::size_t> RasterColumns::field_index(const std::string& name) const {
  for (std::size_t k = 0; k < fields.size(); ++k)
    if (fields[k].first == name) return k;
  return std::nullopt;
}

std::optional<RasterColumns::BedPoint> RasterColumns::bed_at(const Vec3& model) const {
  if (dimension == 2 && !profile_x.empty()) {
    const double x = model[0];
    if (profile_bed.empty() || !(x >= profile_x.front() && x <= profile_x.back())) return std::nullopt;
    const auto [k, f] = profile_interval(*this, x);
    const double slope = (profile_bed[k + 1] - profile_bed[k]) / (profile_x[k + 1] - profile_x[k]);
    const double n = std::sqrt(1.0 + slope * slope);
    return BedPoint{(1.0 - f) * profile_bed[k] + f * profile_bed[k + 1], Vec3{{-slope / n, 1.0 / n, 0.0}}};
  }
  if (!bed) return std::nullopt;
  const std::optional<std::array<double, 2>> p = map_point(model);
  if (!p) return std::nullopt;
  const std::optional<double> height = bed->at((*p)[0], (*p)[1]);
  const std::optional<std::array<double, 2>> g = bed->gradient((*p)[0], (*p)[1]);
  if (!height || !g) return std::nullopt;
  if (dimension == 3) {
    const double n = std::sqrt(1.0 + (*g)[0] * (*g)[0] + (*g)[1] * (*g)[1]);
    return BedPoint{*height, Vec3{{-(*g)[0] / n, -(*g)[1] / n, 1.0 / n}}};
  }
  // Along the line: the slope is the gradient along the segment's direction.
  const std::size_t k = line_point(*this, model[0])->segment;
  const double length = line_distance[k + 1] - line_distance[k];
  const double slope = ((*g)[0] * (line[k + 1][0] - line[k][0]) + (*g)[1] * (line[k + 1][1] - line[k][1])) / length;
  const double n = std::sqrt(1.0 + slope * slope);
  return BedPoint{*height, Vec3{{-slope / n, 1.0 / n, 0.0}}};
}

// The model point over (x, y) (BedSurface's horizontal coordinates; 2D: x along the section).
namespace {
Vec3 model_point(const RasterColumns& c, double x, double y) {
  return c.dimension == 3 ? Vec3{{x, y, 0.0}} : Vec3{{x, 0.0, 0.0}};
}
}  // namespace

void RasterBed::height_and_normal(double x, double y, double& h, Vec3& n) const {
  const std::optional<RasterColumns::BedPoint> b = columns_->bed_at(model_point(*columns_, x, y));
  if (!b) {
    h = -std::numeric_limits<double>::infinity();
    n = Vec3{{0.0, 0.0, 1.0}};
    return;
  }
  // bed_at's normal is in model coordinates (2D: x, then the vertical); BedSurface's has the vertical last of three.
  n = columns_->dimension == 3 ? b->normal : Vec3{{b->normal[0], 0.0, b->normal[1]}};
  // Lowered along the normal: a point on the bed lies `lowered` above the contact surface.
  h = b->height - lowered_ / n[2];
}

double RasterBed::height(double x, double y) const {
  double h = 0.0;
  Vec3 n{};
  height_and_normal(x, y, h, n);
  return h;
}

Vec3 RasterBed::normal(double x, double y) const {
  double h = 0.0;
  Vec3 n{};
  height_and_normal(x, y, h, n);
  return n;
}

std::string RasterBed::describe() const {
  std::ostringstream out;
  out << std::setprecision(10);  // map coordinates in metres, whole
  const RasterColumns& c = *columns_;
  if (!c.profile_bed.empty()) {
    const auto [low, high] = std::minmax_element(c.profile_bed.begin(), c.profile_bed.end());
    out << "the flow-line profile's bed column (" << c.profile_x.size() << " rows, x from " << c.profile_x.front()
        << " to " << c.profile_x.back() << " m), heights " << *low << " to " << *high << " m";
  } else if (c.bed) {
    const RasterGrid& g = c.bed->grid;
    out << "raster " << c.bed->source << " (" << g.nx << " x " << g.ny << " nodes, x " << g.x_min() << " to "
        << g.x_max() << " m, y " << g.y_min() << " to " << g.y_max() << " m";
    if (c.dimension == 3)
      out << "; cut to the window x " << c.window[0] << " to " << c.window[2] << ", y " << c.window[1] << " to "
          << c.window[3] << " m";
    out << ")";
    if (const auto range = c.bed->range()) out << ", heights " << range->first << " to " << range->second << " m";
  } else {
    out << "no bed data";
  }
  out << ", lowered " << lowered_ << " m along its normal";
  return out.str();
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

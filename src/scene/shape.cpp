#include <algorithm>

#include "scene/raster_geometry.hpp"
#include "scene/scene.hpp"

namespace numfrac {

bool ShapeSpec::contains(const Vec3& x, double tolerance) const {
  switch (kind) {
    case Kind::box:
      for (int k = 0; k < 3; ++k)
        if (x[k] < min[k] - tolerance || x[k] > max[k] + tolerance) return false;
      return true;
    case Kind::sphere: return norm(x - center) <= radius + tolerance;
    case Kind::cylinder: {
      const Vec3 axis = axis_to - axis_from;
      const double length = norm(axis);
      const double along = dot(x - axis_from, axis) / length;
      if (along < -tolerance || along > length + tolerance) return false;
      const Vec3 off = x - axis_from - (along / length) * axis;
      return norm(off) <= radius + tolerance;
    }
    case Kind::raster: {
      const int vertical = columns->dimension - 1;
      const std::optional<IceColumn> c = columns->column(x[0], x[1]);
      if (!c) return false;
      const double z = x[vertical];
      const double base = layer == Layer::top ? std::max(c->base, c->top - layer_depth) : c->base;
      const double top = layer == Layer::base ? std::min(c->top, c->base + layer_depth) : c->top;
      return z >= base - tolerance && z <= top + tolerance;
    }
  }
  return false;
}

void ShapeSpec::bounding_box(Vec3& lo, Vec3& hi) const {
  switch (kind) {
    case Kind::box:
      lo = min;
      hi = max;
      return;
    case Kind::sphere:
      for (int k = 0; k < 3; ++k) {
        lo[k] = center[k] - radius;
        hi[k] = center[k] + radius;
      }
      return;
    case Kind::cylinder:
      for (int k = 0; k < 3; ++k) {
        lo[k] = std::min(axis_from[k], axis_to[k]) - radius;
        hi[k] = std::max(axis_from[k], axis_to[k]) + radius;
      }
      return;
    case Kind::raster:
      lo = columns->lo;
      hi = columns->hi;
      return;
  }
}

}  // namespace numfrac

// Ice columns from elevation rasters or a flow-line profile ([geometry] raster / profile;
// docs/models/raster-geometry.md): the shape a lattice or packing fills. 3D: at a map point (x, y) the ice
// fills the column from base(x, y) to surface(x, y); 2D: a vertical section, x the distance along the flow
// line and y the elevation.
#pragma once

#include <array>
#include <optional>
#include <vector>

#include "model/raster_field.hpp"
#include "model/vec.hpp"

namespace numfrac {

struct IceColumn {
  double base = 0.0, top = 0.0;  // m, elevations; top > base
};

struct RasterColumns {
  int dimension = 3;
  // 3D, and 2D along a line of the rasters: the surface and the bed and/or the thickness, bilinear between
  // nodes. The base is the bed; with a thickness, surface - thickness, but never below a given bed.
  RasterField surface;
  std::optional<RasterField> bed, thickness;
  // 3D: the map window (x_min, y_min, x_max, y_max; m) the columns are cut to.
  std::array<double, 4> window{};
  // 2D along a polyline of the rasters: its vertices (map x, y; m) and each one's distance along the line
  // from the first (the section's x).
  std::vector<std::array<double, 2>> line;
  std::vector<double> line_distance;
  // 2D from a table: x (m, increasing), surface and base elevations (m), linear between rows.
  std::vector<double> profile_x, profile_top, profile_base;

  // Set by finish(): a box that holds every column (x, y, z; 2D: x along the line, y elevation).
  Vec3 lo{}, hi{};

  // The ice at a point of the map (3D: x, y; 2D: x is the distance along the line, y unused); none where a
  // raster has no data, outside the window, line or table, or where the base is not below the surface.
  std::optional<IceColumn> column(double x, double y) const;
  // Computes lo and hi; call once the members above are set.
  void finish();
};

}  // namespace numfrac

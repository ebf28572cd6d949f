// Raster files (GeoTIFF, NetCDF and any other raster GDAL reads) -> RasterField. GDAL stays inside
// io/raster_reader.cpp; callers see model/raster_field.hpp only.
#pragma once

#include <array>
#include <optional>
#include <string>

#include "model/raster_field.hpp"

namespace numfrac {

struct RasterRequest {
  int band = 1;  // 1-based, as GDAL counts
  // [x_min, y_min, x_max, y_max] (m): read only the nodes that cover it; it must lie inside the nodes' hull.
  std::optional<std::array<double, 4>> window;
  std::string window_name = "the window";  // what the window is, in messages
};

// Reads one band of the raster at `path`. Its coordinate system must be projected in metres (a raster
// without one is taken as metres); a geographic one (degrees) is refused, as is a rotated grid. Nodes without
// data (the band's no-data value or mask, NaN) are invalid. Every problem is an InputError that starts with
// `where` (the scene file and key) and names the file.
RasterField read_raster(const std::string& path, const RasterRequest& request, const std::string& where);

}  // namespace numfrac

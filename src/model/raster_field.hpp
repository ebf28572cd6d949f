// A raster field: values on a regular grid of nodes in a projected plane (m), with a validity mask, and
// bilinear interpolation between the nodes. Read by io/raster_reader (GDAL); used by the raster geometry
// (scene/raster_geometry) and by anything that needs a field over the map plane (a bed height, a friction
// coefficient, a temperature). No GDAL type appears here.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace numfrac {

// Node (i, j) lies at x = x0 + i dx, y = y0 + j dy; i in [0, nx), j in [0, ny). dx > 0; dy may be negative
// (north-up rasters store the top row first). A raster's pixels are areas: the nodes are the pixel centres.
struct RasterGrid {
  double x0 = 0.0, y0 = 0.0;
  double dx = 1.0, dy = 1.0;  // m
  std::int64_t nx = 0, ny = 0;

  double x(std::int64_t i) const { return x0 + static_cast<double>(i) * dx; }
  double y(std::int64_t j) const { return y0 + static_cast<double>(j) * dy; }
  // The nodes' hull (the region where interpolation is defined).
  double x_min() const { return std::min(x(0), x(nx - 1)); }
  double x_max() const { return std::max(x(0), x(nx - 1)); }
  double y_min() const { return std::min(y(0), y(ny - 1)); }
  double y_max() const { return std::max(y(0), y(ny - 1)); }

  // The same nodes, to a millionth of a pixel.
  bool same_nodes(const RasterGrid& o) const {
    const double tol = 1e-6 * std::min(std::abs(dx), std::abs(dy));
    return nx == o.nx && ny == o.ny && std::abs(x0 - o.x0) <= tol && std::abs(y0 - o.y0) <= tol &&
           std::abs(dx - o.dx) * static_cast<double>(nx) <= tol && std::abs(dy - o.dy) * static_cast<double>(ny) <= tol;
  }
};

struct RasterField {
  std::string source;  // the file it was read from (for messages)
  RasterGrid grid;
  std::vector<double> value;        // node (i, j) at j * nx + i
  std::vector<std::uint8_t> valid;  // 0: no data at that node

  std::size_t index(std::int64_t i, std::int64_t j) const { return static_cast<std::size_t>(j * grid.nx + i); }
  bool valid_at(std::int64_t i, std::int64_t j) const { return valid[index(i, j)] != 0; }
  double at_node(std::int64_t i, std::int64_t j) const { return value[index(i, j)]; }

  // The cell around (x, y) and the point's place in it: node (i, j) and fractions (fu, fv) in [0, 1]; none
  // outside the nodes' hull or where any of the cell's four nodes has no data.
  struct Cell {
    std::int64_t i, j;
    double fu, fv;
  };
  std::optional<Cell> cell_at(double x, double y) const {
    if (grid.nx < 2 || grid.ny < 2) return std::nullopt;
    const double u = (x - grid.x0) / grid.dx, v = (y - grid.y0) / grid.dy;
    const double last_u = static_cast<double>(grid.nx - 1), last_v = static_cast<double>(grid.ny - 1);
    constexpr double kEdge = 1e-9;  // a point on the hull's edge, within round-off, is inside
    if (!(u >= -kEdge && u <= last_u + kEdge && v >= -kEdge && v <= last_v + kEdge)) return std::nullopt;
    const auto i = std::clamp<std::int64_t>(static_cast<std::int64_t>(std::floor(u)), 0, grid.nx - 2);
    const auto j = std::clamp<std::int64_t>(static_cast<std::int64_t>(std::floor(v)), 0, grid.ny - 2);
    if (!valid_at(i, j) || !valid_at(i + 1, j) || !valid_at(i, j + 1) || !valid_at(i + 1, j + 1)) return std::nullopt;
    return Cell{i, j, std::clamp(u - static_cast<double>(i), 0.0, 1.0),
                std::clamp(v - static_cast<double>(j), 0.0, 1.0)};
  }

  // Bilinear interpolation of the four nodes around (x, y); none outside the nodes' hull or where any of the
  // four has no data (so a no-data node removes the cells around it, and nothing is extrapolated).
  std::optional<double> at(double x, double y) const {
    const std::optional<Cell> c = cell_at(x, y);
    if (!c) return std::nullopt;
    const double low = (1.0 - c->fu) * at_node(c->i, c->j) + c->fu * at_node(c->i + 1, c->j);
    const double high = (1.0 - c->fu) * at_node(c->i, c->j + 1) + c->fu * at_node(c->i + 1, c->j + 1);
    return (1.0 - c->fv) * low + c->fv * high;
  }

  // The gradient (d/dx, d/dy) of the bilinear interpolant at (x, y) (on a cell edge: the cell at and above
  // the point, as at() picks); none where at() has none.
  std::optional<std::array<double, 2>> gradient(double x, double y) const {
    const std::optional<Cell> c = cell_at(x, y);
    if (!c) return std::nullopt;
    const double v00 = at_node(c->i, c->j), v10 = at_node(c->i + 1, c->j);
    const double v01 = at_node(c->i, c->j + 1), v11 = at_node(c->i + 1, c->j + 1);
    return std::array<double, 2>{((1.0 - c->fv) * (v10 - v00) + c->fv * (v11 - v01)) / grid.dx,
                                 ((1.0 - c->fu) * (v01 - v00) + c->fu * (v11 - v10)) / grid.dy};
  }

  // The smallest and largest valid node value (none if no node is valid).
  std::optional<std::pair<double, double>> range() const {
    std::optional<std::pair<double, double>> r;
    for (std::size_t k = 0; k < value.size(); ++k) {
      if (!valid[k]) continue;
      if (!r) r = std::pair{value[k], value[k]};
      r->first = std::min(r->first, value[k]);
      r->second = std::max(r->second, value[k]);
    }
    return r;
  }
};

}  // namespace numfrac

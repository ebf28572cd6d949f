// Ice columns from elevation rasters or a flow-line profile ([geometry] raster / profile;
// docs/models/raster-geometry.md): the shape a lattice or packing fills. 3D: at a map point (x, y) the ice
// fills the column from base(x, y) to surface(x, y); 2D: a vertical section, x the distance along the flow
// line and y the elevation.
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "model/raster_field.hpp"
#include "model/vec.hpp"
#include "physics/basal_friction.hpp"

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
  // 2D from a table: x (m, increasing), surface and base elevations (m), linear between rows; the bed column
  // if the table has one (else empty).
  std::vector<double> profile_x, profile_top, profile_base, profile_bed;
  // Named map fields ([geometry.fields]: a friction coefficient, a temperature, ...), sampled at a model
  // point's map point.
  std::vector<std::pair<std::string, RasterField>> fields;

  // Set by finish(): a box that holds every column (x, y, z; 2D: x along the line, y elevation).
  Vec3 lo{}, hi{};

  // The ice at a point of the map (3D: x, y; 2D: x is the distance along the line, y unused); none where a
  // raster has no data, outside the window, line or table, or where the base is not below the surface.
  std::optional<IceColumn> column(double x, double y) const;
  // Computes lo and hi; call once the members above are set.
  void finish();

  // The map point (x, y) of a model point: 3D its x and y; 2D along a line, the line's point at distance x;
  // none for a 2D table profile (it has no map) or off the line.
  std::optional<std::array<double, 2>> map_point(const Vec3& model) const;
  // Field `index` of `fields` at a model point; none off the map or where the field has no data.
  std::optional<double> field_at(std::size_t index, const Vec3& model) const;
  // The index of the field of that name in `fields`, or none.
  std::optional<std::size_t> field_index(const std::string& name) const;

  // The bed as a height field under a model point: its elevation and its unit normal, pointing up out of the
  // bed (3D: (-db/dx, -db/dy, 1) normalised; 2D: (-db/ds, 1) along the section). From the bed raster, or a
  // table profile's bed column; none where there is no bed data (or no bed was given).
  struct BedPoint {
    double height = 0.0;
    Vec3 normal{};
  };
  std::optional<BedPoint> bed_at(const Vec3& model) const;
};

// The bed of a raster geometry (or of a flow-line profile's bed column) as a BedSurface ([bed] surface =
// "raster"; docs/models/basal-friction.md): bed_at's surface moved down along its normal by `lowered` (m; the
// particle radius, so that a particle whose centre lies on the bed just touches it), and its normal. Where the bed has
// no data there is no bed (the height is -infinity, so nothing touches it).
class RasterBed final : public BedSurface {
 public:
  RasterBed(std::shared_ptr<const RasterColumns> columns, double lowered)
      : columns_(std::move(columns)), lowered_(lowered) {}
  double height(double x, double y) const override;
  Vec3 normal(double x, double y) const override;
  void height_and_normal(double x, double y, double& h, Vec3& n) const override;
  // What the bed is, for `numfrac check`: the raster file (or the profile's bed column), its extent, the bed
  // heights' range over it and the lowering, in one line without a newline.
  std::string describe() const;

 private:
  std::shared_ptr<const RasterColumns> columns_;
  double lowered_ = 0.0;  // m
};

}  // namespace numfrac

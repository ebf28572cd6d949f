#include "io/raster_reader.hpp"

#include <cmath>
#include <filesystem>
#include <memory>
#include <mutex>
#include <sstream>

#include <cpl_conv.h>
#include <cpl_error.h>
#include <gdal.h>
#include <ogr_srs_api.h>

#include "model/errors.hpp"

namespace numfrac {
namespace {

std::string number_text(double v) {
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

// GDAL reports its own errors to stderr by default; here they become part of the one InputError.
class QuietGdal {
 public:
  QuietGdal() {
    static std::once_flag registered;
    std::call_once(registered, [] { GDALAllRegister(); });
    CPLPushErrorHandler(CPLQuietErrorHandler);
    CPLErrorReset();
  }
  ~QuietGdal() { CPLPopErrorHandler(); }
  QuietGdal(const QuietGdal&) = delete;
  QuietGdal& operator=(const QuietGdal&) = delete;
  static std::string last_error() {
    const char* m = CPLGetLastErrorMsg();
    return m && *m ? std::string(" (GDAL: ") + m + ")" : std::string();
  }
};

struct DatasetCloser {
  void operator()(void* ds) const { GDALClose(static_cast<GDALDatasetH>(ds)); }
};

[[noreturn]] void fail_raster(const std::string& file, const std::string& what) {
  throw InputError(file + ": " + what);
}

// The largest raster read in one piece: 2^28 nodes are 2 GiB of doubles; a window reads less.
constexpr std::int64_t kLargestNodes = std::int64_t(1) << 28;

}  // namespace

RasterField read_raster(const std::string& path, const RasterRequest& request, const std::string& where) {
  const std::string file = where + ": raster '" + path + "'";
  auto fail = [&](const std::string& what) { fail_raster(file, what); };
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) fail("no such file");
  if (std::filesystem::is_directory(path, ec)) fail("is a folder, not a raster file");

  QuietGdal quiet;
  std::unique_ptr<void, DatasetCloser> owner(
      GDALOpenEx(path.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY, nullptr, nullptr, nullptr));
  const auto ds = static_cast<GDALDatasetH>(owner.get());
  if (!ds) fail("not a raster GDAL can read" + QuietGdal::last_error());

  const int bands = GDALGetRasterCount(ds);
  if (bands == 0) {
    std::string variables;
    if (char** sub = GDALGetMetadata(ds, "SUBDATASETS"))
      for (int k = 0; sub[k]; ++k) {
        const std::string entry = sub[k];
        if (entry.find("_NAME=") == std::string::npos) continue;
        variables += (variables.empty() ? "" : ", ") + entry.substr(entry.find('=') + 1);
      }
    fail("holds no raster band" +
         (variables.empty() ? std::string()
                            : "; it holds several variables: give one file per variable (gdal_translate " +
                                  variables.substr(0, variables.find(',')) + " one.tif), here: " + variables));
  }
  if (request.band < 1 || request.band > bands)
    fail("has " + std::to_string(bands) + (bands == 1 ? " band" : " bands") +
         "; key 'band' = " + std::to_string(request.band) + " is not one of them (bands count from 1)");

  double gt[6];
  if (GDALGetGeoTransform(ds, gt) != CE_None) fail("has no georeferencing (no geotransform or coordinate axes)");
  if (gt[2] != 0.0 || gt[4] != 0.0)
    fail("is on a rotated grid (geotransform terms " + number_text(gt[2]) + ", " + number_text(gt[4]) +
         "); warp it to a north-up grid first (gdalwarp)");
  if (gt[1] == 0.0 || gt[5] == 0.0) fail("has a zero pixel size in its geotransform");

  if (OGRSpatialReferenceH srs = GDALGetSpatialRef(ds)) {
    const char* name = OSRGetName(srs);
    const std::string crs = name ? std::string(" '") + name + "'" : std::string();
    if (OSRIsGeographic(srs) || OSRIsGeocentric(srs))
      fail("has the geographic coordinate system" + crs +
           " (degrees); numfrac needs a projected one in metres (reproject it, e.g. gdalwarp -t_srs EPSG:3413)");
    char* unit_name = nullptr;
    const double unit = OSRGetLinearUnits(srs, &unit_name);
    if (std::abs(unit - 1.0) > 1e-12)
      fail("has the coordinate system" + crs + " in " + (unit_name ? unit_name : "an unnamed unit") + " (" +
           number_text(unit) + " m); numfrac needs metres (reproject it with gdalwarp)");
  }

  RasterField field;
  field.source = path;
  RasterGrid full;
  full.nx = GDALGetRasterXSize(ds);
  full.ny = GDALGetRasterYSize(ds);
  full.dx = gt[1];
  full.dy = gt[5];
  full.x0 = gt[0] + 0.5 * gt[1];  // pixel centres
  full.y0 = gt[3] + 0.5 * gt[5];
  if (full.nx < 2 || full.ny < 2)
    fail("has " + std::to_string(full.nx) + " x " + std::to_string(full.ny) +
         " pixels; interpolation needs at least 2 x 2");

  std::int64_t i_lo = 0, i_hi = full.nx - 1, j_lo = 0, j_hi = full.ny - 1;
  if (request.window) {
    const auto& w = *request.window;
    const double tol_x = 1e-9 * std::abs(full.dx), tol_y = 1e-9 * std::abs(full.dy);
    if (w[0] < full.x_min() - tol_x || w[2] > full.x_max() + tol_x || w[1] < full.y_min() - tol_y ||
        w[3] > full.y_max() + tol_y)
      fail(request.window_name + " [" + number_text(w[0]) + ", " + number_text(w[1]) + ", " + number_text(w[2]) + ", " +
           number_text(w[3]) + "] (x_min, y_min, x_max, y_max; m) is not inside the raster's nodes, which span x " +
           number_text(full.x_min()) + " to " + number_text(full.x_max()) + ", y " + number_text(full.y_min()) +
           " to " + number_text(full.y_max()));
    // The nodes around the window: those of the cells it touches.
    auto span = [](double a, double b, double origin, double step, std::int64_t n, std::int64_t& lo, std::int64_t& hi) {
      const double u = (a - origin) / step, v = (b - origin) / step;
      lo = std::clamp<std::int64_t>(static_cast<std::int64_t>(std::floor(std::min(u, v) + 1e-9)), 0, n - 2);
      hi = std::clamp<std::int64_t>(static_cast<std::int64_t>(std::ceil(std::max(u, v) - 1e-9)), lo + 1, n - 1);
    };
    span(w[0], w[2], full.x0, full.dx, full.nx, i_lo, i_hi);
    span(w[1], w[3], full.y0, full.dy, full.ny, j_lo, j_hi);
  }
  field.grid = full;
  field.grid.nx = i_hi - i_lo + 1;
  field.grid.ny = j_hi - j_lo + 1;
  field.grid.x0 = full.x(i_lo);
  field.grid.y0 = full.y(j_lo);
  if (field.grid.nx * field.grid.ny > kLargestNodes)
    fail(std::to_string(field.grid.nx) + " x " + std::to_string(field.grid.ny) +
         " nodes to read: more than numfrac reads at once (give a smaller window)");

  const auto n = static_cast<std::size_t>(field.grid.nx * field.grid.ny);
  field.value.assign(n, 0.0);
  field.valid.assign(n, 1);
  GDALRasterBandH band = GDALGetRasterBand(ds, request.band);
  const int nx = static_cast<int>(field.grid.nx), ny = static_cast<int>(field.grid.ny);
  if (GDALRasterIO(band, GF_Read, static_cast<int>(i_lo), static_cast<int>(j_lo), nx, ny, field.value.data(), nx, ny,
                   GDT_Float64, 0, 0) != CE_None)
    fail("cannot read band " + std::to_string(request.band) + QuietGdal::last_error());
  // The mask covers the no-data value, alpha bands and per-dataset masks alike.
  if (!(GDALGetMaskFlags(band) & GMF_ALL_VALID)) {
    GDALRasterBandH mask = GDALGetMaskBand(band);
    if (!mask || GDALRasterIO(mask, GF_Read, static_cast<int>(i_lo), static_cast<int>(j_lo), nx, ny, field.valid.data(),
                              nx, ny, GDT_Byte, 0, 0) != CE_None)
      fail("cannot read the no-data mask of band " + std::to_string(request.band) + QuietGdal::last_error());
  }
  for (std::size_t k = 0; k < n; ++k)
    if (!std::isfinite(field.value[k])) field.valid[k] = 0;
  return field;
}

}  // namespace numfrac

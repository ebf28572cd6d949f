// Raster geometry: the reader (grid, no-data, band, window, bilinear interpolation, coordinate-system check),
// bodies built from rasters in 3D and along flow lines in 2D (their surface and base against the rasters,
// no-data holes, GeoTIFF against NetCDF), and one clear message for each kind of bad input. The tests write
// their own small rasters with GDAL.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <map>
#include <string>
#include <vector>

#include <cpl_conv.h>
#include <gdal.h>
#include <ogr_srs_api.h>
#include <sys/wait.h>
#include <unistd.h>

#include "io/raster_reader.hpp"
#include "io/scene_reader.hpp"
#include "model/errors.hpp"
#include "scene/builder.hpp"
#include "scene/raster_geometry.hpp"

namespace fs = std::filesystem;

namespace numfrac {
namespace {

// A raster to write: pixel (i, j) (row j from the top) has its centre at (x_left + (i + 0.5) dx,
// y_top - (j + 0.5) dy) and the value value(x, y) (NaN: no data).
struct RasterSpec {
  double x_left = 0.0, y_top = 0.0, dx = 1.0, dy = 1.0;
  int nx = 2, ny = 2;
  int epsg = 3413;  // NSIDC polar stereographic north, metres; 0: no coordinate system
  std::vector<std::function<double(double, double)>> bands;
  double centre_x(int i) const { return x_left + (i + 0.5) * dx; }
  double centre_y(int j) const { return y_top - (j + 0.5) * dy; }
};

constexpr double kNoData = -9999.0;

// Writes `spec` with GDAL's driver `driver` ("GTiff" or "netCDF"), through an in-memory copy.
void write_raster(const fs::path& path, const RasterSpec& spec, const std::string& driver = "GTiff") {
  GDALAllRegister();
  GDALDriverH mem = GDALGetDriverByName("MEM");
  GDALDatasetH ds = GDALCreate(mem, "", spec.nx, spec.ny, static_cast<int>(spec.bands.size()), GDT_Float64, nullptr);
  double gt[6] = {spec.x_left, spec.dx, 0.0, spec.y_top, 0.0, -spec.dy};
  GDALSetGeoTransform(ds, gt);
  if (spec.epsg != 0) {
    OGRSpatialReferenceH srs = OSRNewSpatialReference(nullptr);
    OSRImportFromEPSG(srs, spec.epsg);
    GDALSetSpatialRef(ds, srs);
    OSRDestroySpatialReference(srs);
  }
  for (std::size_t b = 0; b < spec.bands.size(); ++b) {
    std::vector<double> data(static_cast<std::size_t>(spec.nx * spec.ny));
    for (int j = 0; j < spec.ny; ++j)
      for (int i = 0; i < spec.nx; ++i) {
        const double v = spec.bands[b](spec.centre_x(i), spec.centre_y(j));
        data[static_cast<std::size_t>(j * spec.nx + i)] = std::isnan(v) ? kNoData : v;
      }
    GDALRasterBandH band = GDALGetRasterBand(ds, static_cast<int>(b) + 1);
    GDALSetRasterNoDataValue(band, kNoData);
    ASSERT_EQ(GDALRasterIO(band, GF_Write, 0, 0, spec.nx, spec.ny, data.data(), spec.nx, spec.ny, GDT_Float64, 0, 0),
              CE_None);
  }
  GDALDatasetH out =
      GDALCreateCopy(GDALGetDriverByName(driver.c_str()), path.c_str(), ds, FALSE, nullptr, nullptr, nullptr);
  ASSERT_NE(out, nullptr) << "GDAL could not write " << path;
  GDALClose(out);
  GDALClose(ds);
}

// The glacier of these tests: surface and bed bilinear in x and y (so bilinear interpolation on any grid gives
// them exactly), on 21 x 16 pixels of 50 m, from (1000, 5000) at the top left.
double surface_of(double x, double y) {
  return 320.0 + 0.04 * (x - 1000.0) - 0.03 * (5000.0 - y) + 2e-5 * (x - 1000.0) * (5000.0 - y);
}
double bed_of(double x, double y) { return -120.0 + 0.05 * (x - 1000.0) + 1e-5 * (x - 1000.0) * (5000.0 - y); }

RasterSpec glacier_grid(std::function<double(double, double)> f) {
  RasterSpec s;
  s.x_left = 1000.0;
  s.y_top = 5000.0;
  s.dx = s.dy = 50.0;
  s.nx = 21;
  s.ny = 16;
  s.bands = {std::move(f)};
  return s;
}

class RasterGeometry : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("numfrac_raster_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // A scene file in the test's folder; the rasters it names are found next to it.
  fs::path scene_file(const std::string& geometry, int dim = 3, const std::string& lattice = "simple_cubic",
                      const std::string& more = "") {
    const fs::path path = dir_ / "glacier.toml";
    std::ofstream out(path);
    out << "dimension = " << dim
        << "\n[materials.ice]\ndensity = 910.0\nyoung = 1.0e9\npoisson = " << (lattice == "fcc" ? "0.2" : "0.3")
        << "\n";
    if (lattice == "packing")  // a random packing of discs (spheres) of diameter `spacing_`
      out << "[packing]\nradius = " << 0.5 * spacing_ << "\n";
    else out << "[lattice]\ntype = \"" << lattice << "\"\nspacing = " << spacing_ << "\n";
    out << "[geometry]\n" << geometry << "\n" << more << "[time]\ndt = \"auto\"\nsteps = 1\n";
    return path;
  }

  // The message of the InputError that reading (and building) `scene` throws; empty if none.
  std::string error_of(const fs::path& scene) {
    try {
      const Scene s = read_scene_file(scene.string());
      if (s.dimension == 3) build_body<3>(s);
      else build_body<2>(s);
    } catch (const InputError& e) {
      return e.what();
    }
    return {};
  }

  fs::path dir_;
  double spacing_ = 10.0;
};

const std::string kWindow = "window = [1100.0, 4400.0, 1900.0, 4900.0]";

// ---- The reader ----------------------------------------------------------------------------------------------

TEST_F(RasterGeometry, ReaderGivesGridValuesNoDataAndBilinearValues) {
  RasterSpec spec = glacier_grid([](double x, double y) {
    return (std::abs(x - 1525.0) < 1.0 && std::abs(y - 4625.0) < 1.0) ? NAN : surface_of(x, y);
  });
  write_raster(dir_ / "s.tif", spec);
  const RasterField f = read_raster((dir_ / "s.tif").string(), {}, "test");
  EXPECT_EQ(f.grid.nx, 21);
  EXPECT_EQ(f.grid.ny, 16);
  EXPECT_DOUBLE_EQ(f.grid.x0, 1025.0);  // pixel centres
  EXPECT_DOUBLE_EQ(f.grid.y0, 4975.0);
  EXPECT_DOUBLE_EQ(f.grid.dx, 50.0);
  EXPECT_DOUBLE_EQ(f.grid.dy, -50.0);
  // The no-data node (1525, 4625) is column 10, row 7.
  EXPECT_FALSE(f.valid_at(10, 7));
  EXPECT_TRUE(f.valid_at(9, 7));
  // Bilinear: exact for a field bilinear in x and y, anywhere in a cell whose four nodes have data.
  for (double x : {1025.0, 1100.0, 1333.3, 1990.0, 2025.0})
    for (double y : {4225.0, 4301.0, 4800.0, 4975.0}) {
      const auto v = f.at(x, y);
      ASSERT_TRUE(v) << x << ", " << y;
      EXPECT_NEAR(*v, surface_of(x, y), 1e-9) << x << ", " << y;
    }
  // The four cells around the no-data node have no value; the cells beyond do.
  EXPECT_FALSE(f.at(1510.0, 4640.0));
  EXPECT_FALSE(f.at(1540.0, 4610.0));
  EXPECT_TRUE(f.at(1580.0, 4640.0));
  // Outside the nodes' hull: none (nothing is extrapolated).
  EXPECT_FALSE(f.at(1020.0, 4500.0));
  EXPECT_FALSE(f.at(1500.0, 4980.0));
}

TEST_F(RasterGeometry, ReaderWindowAndBand) {
  RasterSpec spec = glacier_grid(surface_of);
  spec.bands.push_back(bed_of);
  write_raster(dir_ / "two.tif", spec);
  RasterRequest request;
  request.band = 2;
  request.window = {1110.0, 4410.0, 1290.0, 4490.0};
  const RasterField f = read_raster((dir_ / "two.tif").string(), request, "test");
  // The nodes of the cells the window touches: x 1075 .. 1325 (6 nodes), y 4525 .. 4375 (4 nodes).
  EXPECT_EQ(f.grid.nx, 6);
  EXPECT_EQ(f.grid.ny, 4);
  EXPECT_DOUBLE_EQ(f.grid.x0, 1075.0);
  EXPECT_DOUBLE_EQ(f.grid.y0, 4525.0);
  EXPECT_NEAR(*f.at(1200.0, 4450.0), bed_of(1200.0, 4450.0), 1e-9);
  request.band = 3;
  try {
    read_raster((dir_ / "two.tif").string(), request, "scene.toml: key 'geometry.raster.surface'");
    FAIL() << "band 3 of a 2-band raster was read";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("scene.toml: key 'geometry.raster.surface': raster '"), std::string::npos) << m;
    EXPECT_NE(m.find("two.tif': has 2 bands; key 'band' = 3"), std::string::npos) << m;
  }
}

TEST_F(RasterGeometry, ReaderRefusesGeographicCoordinatesAndAcceptsNone) {
  RasterSpec spec = glacier_grid(surface_of);
  spec.x_left = -50.0;
  spec.y_top = 70.0;
  spec.dx = spec.dy = 0.01;
  spec.epsg = 4326;
  write_raster(dir_ / "degrees.tif", spec);
  try {
    read_raster((dir_ / "degrees.tif").string(), {}, "test");
    FAIL() << "a raster in degrees was read";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("degrees.tif': has the geographic coordinate system 'WGS 84' (degrees)"),
              std::string::npos)
        << e.what();
  }
  spec = glacier_grid(surface_of);
  spec.epsg = 0;
  write_raster(dir_ / "plain.tif", spec);
  EXPECT_NEAR(*read_raster((dir_ / "plain.tif").string(), {}, "test").at(1500.0, 4500.0), surface_of(1500.0, 4500.0),
              1e-9);
}

// ---- 3D bodies -------------------------------------------------------------------------------------------

// For every column of particles (same x, y), its highest particle's top (z + r) and lowest one's bottom
// (z - r), with the rasters' surface and bed there.
struct ColumnExtent {
  double top = -1e300, bottom = 1e300;
};
std::map<std::pair<long, long>, ColumnExtent> columns_of(const Body<3>& body) {
  std::map<std::pair<long, long>, ColumnExtent> c;
  const Particles<3>& p = body.particles;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    ColumnExtent& e = c[{std::lround(p.position[a][0] * 1e6), std::lround(p.position[a][1] * 1e6)}];
    e.top = std::max(e.top, p.position[a][2] + p.radius[a]);
    e.bottom = std::min(e.bottom, p.position[a][2] - p.radius[a]);
  }
  return c;
}

TEST_F(RasterGeometry, BodySurfaceAndBaseLieWithinHalfASpacingOfTheRasters) {
  write_raster(dir_ / "surface.tif", glacier_grid(surface_of));
  write_raster(dir_ / "bed.tif", glacier_grid(bed_of));
  const Scene scene = read_scene_file(
      scene_file("raster = { surface = \"surface.tif\", bed = \"bed.tif\", " + kWindow + " }").string());
  const Body<3> body = build_body<3>(scene);
  const auto columns = columns_of(body);
  // Simple cubic, spacing 10 m, over the 800 m x 500 m window: 81 x 51 columns.
  EXPECT_EQ(columns.size(), 81u * 51u);
  double worst = 0.0;
  for (const auto& [xy, e] : columns) {
    const double x = xy.first * 1e-6, y = xy.second * 1e-6;
    EXPECT_GE(x, 1100.0 - 1e-6);
    EXPECT_LE(y, 4900.0 + 1e-6);
    worst = std::max({worst, std::abs(e.top - surface_of(x, y)), std::abs(e.bottom - bed_of(x, y))});
    ASSERT_LE(std::abs(e.top - surface_of(x, y)), 0.5 * spacing_) << x << ", " << y;
    ASSERT_LE(std::abs(e.bottom - bed_of(x, y)), 0.5 * spacing_) << x << ", " << y;
  }
  EXPECT_GT(worst, 0.3 * spacing_);  // the bound is not met trivially: columns do end between sites
  // Every particle inside its column.
  for (std::size_t a = 0; a < body.particles.n_owned; ++a) {
    const Vec3& x = body.particles.position[a];
    ASSERT_LE(x[2], surface_of(x[0], x[1]) + 1e-6);
    ASSERT_GE(x[2], bed_of(x[0], x[1]) - 1e-6);
  }
}

TEST_F(RasterGeometry, FccFillsTheColumnsToo) {
  write_raster(dir_ / "surface.tif", glacier_grid(surface_of));
  write_raster(dir_ / "bed.tif", glacier_grid(bed_of));
  spacing_ = 20.0;
  const std::string small_window = "window = [1100.0, 4600.0, 1400.0, 4900.0]";
  const Scene scene = read_scene_file(
      scene_file("raster = { surface = \"surface.tif\", bed = \"bed.tif\", " + small_window + " }", 3, "fcc").string());
  const Body<3> body = build_body<3>(scene);
  // fcc: within the covering radius (0.71 d) of any map point there is a site on each layer (0.71 d apart).
  const Particles<3>& p = body.particles;
  for (double x = 1150.0; x <= 1350.0; x += 37.0)
    for (double y = 4650.0; y <= 4850.0; y += 41.0) {
      double top = -1e300, bottom = 1e300;
      for (std::size_t a = 0; a < p.n_owned; ++a)
        if (std::hypot(p.position[a][0] - x, p.position[a][1] - y) <= 0.71 * spacing_) {
          top = std::max(top, p.position[a][2]);
          bottom = std::min(bottom, p.position[a][2]);
        }
      // Within the disc the surface varies by at most |grad s| 0.71 d = 0.05 * 0.71 d.
      const double slack = 0.05 * 0.71 * spacing_;
      EXPECT_LE(top, surface_of(x, y) + slack);
      EXPECT_GE(top, surface_of(x, y) - 0.71 * spacing_ - slack) << x << ", " << y;
      EXPECT_GE(bottom, bed_of(x, y) - slack);
      EXPECT_LE(bottom, bed_of(x, y) + 0.71 * spacing_ + slack) << x << ", " << y;
    }
}

// lattice.follows_base: the fcc lattice shifted up by the bed's rise, so its lowest layer's centres lie on the
// (sloping) bed, where the plain lattice's staircase leaves them up to a layer (0.71 d) above it; every site
// stays a whole number of layers above the bed, and the bonds, from the shifted sites, keep their count.
TEST_F(RasterGeometry, LatticeFollowingTheBaseRestsItsLowestLayerOnTheBed) {
  write_raster(dir_ / "surface.tif", glacier_grid(surface_of));
  write_raster(dir_ / "bed.tif", glacier_grid(bed_of));
  spacing_ = 20.0;
  const std::string raster =
      "raster = { surface = \"surface.tif\", bed = \"bed.tif\", window = [1100.0, 4600.0, 1400.0, 4900.0] }";
  const Body<3> plain = build_body<3>(read_scene_file(scene_file(raster, 3, "fcc").string()));
  const fs::path path = scene_file(raster, 3, "fcc");
  std::string text;
  {
    std::ifstream in(path);
    text.assign(std::istreambuf_iterator<char>(in), {});
  }
  const std::string key = "spacing = 20\n";
  ASSERT_NE(text.find(key), std::string::npos);
  text.insert(text.find(key) + key.size(), "follows_base = true\n");
  std::ofstream(path) << text;
  const Body<3> shifted = build_body<3>(read_scene_file(path.string()));

  const double layer = spacing_ / std::sqrt(2.0);
  const auto heights = [&](const Body<3>& body, double& lowest_gap, std::size_t& on_bed) {
    lowest_gap = 0.0;
    on_bed = 0;
    std::map<std::pair<long, long>, double> bottom;  // per column of sites: its lowest height above the bed
    for (std::size_t a = 0; a < body.particles.n_owned; ++a) {
      const Vec3& x = body.particles.position[a];
      const double above = x[2] - bed_of(x[0], x[1]);
      EXPECT_GE(above, -1e-6);
      EXPECT_LE(x[2], surface_of(x[0], x[1]) + 1e-6);
      if (std::abs(above) < 1e-6) ++on_bed;
      const std::pair<long, long> column{std::lround(x[0] * 1e3), std::lround(x[1] * 1e3)};
      const auto [at, added] = bottom.emplace(column, above);
      if (!added) at->second = std::min(at->second, above);
    }
    for (const auto& [column, above] : bottom) lowest_gap = std::max(lowest_gap, above);
  };
  double plain_gap = 0.0, shifted_gap = 0.0;
  std::size_t plain_on_bed = 0, shifted_on_bed = 0;
  heights(plain, plain_gap, plain_on_bed);
  heights(shifted, shifted_gap, shifted_on_bed);
  // The staircase: a column of sites (one every two layers) starts up to two layers above the bed.
  EXPECT_GT(plain_gap, 1.5 * layer);
  EXPECT_LT(plain_on_bed, 10u);
  // Shifted: a column's lowest site on the bed or one layer (its other sublattice) above it.
  EXPECT_NEAR(shifted_gap, layer, 1e-6);
  EXPECT_GT(shifted_on_bed, 200u);  // the whole lowest layer: 2 sites per 28.3 m square cell over 300 m x 300 m
  for (std::size_t a = 0; a < shifted.particles.n_owned; ++a) {
    const Vec3& x = shifted.particles.position[a];
    const double layers = (x[2] - bed_of(x[0], x[1])) / layer;
    ASSERT_NEAR(layers, std::round(layers), 1e-6) << x[0] << ", " << x[1];
  }
  // The bed's slope (0.05) shears the lattice a little: every bond within 5 % of d, as many per particle.
  for (std::size_t k = 0; k < shifted.bonds.size(); ++k)
    ASSERT_NEAR(shifted.bonds.rest_length[k], spacing_, 0.05 * spacing_);
  const double plain_per = double(plain.bonds.size()) / double(plain.particles.n_owned);
  const double shifted_per = double(shifted.bonds.size()) / double(shifted.particles.n_owned);
  EXPECT_NEAR(shifted_per, plain_per, 0.02 * plain_per);
}

TEST_F(RasterGeometry, NoDataHolesHoldNoIce) {
  // A no-data block of 3 x 2 surface nodes: x 1425 .. 1525, y 4725 .. 4675.
  auto holed = [](double x, double y) {
    return (x > 1400.0 && x < 1550.0 && y > 4650.0 && y < 4750.0) ? NAN : surface_of(x, y);
  };
  write_raster(dir_ / "surface.tif", glacier_grid(holed));
  write_raster(dir_ / "bed.tif", glacier_grid(bed_of));
  const Scene scene = read_scene_file(
      scene_file("raster = { surface = \"surface.tif\", bed = \"bed.tif\", " + kWindow + " }").string());
  const Body<3> body = build_body<3>(scene);
  std::size_t beside = 0;
  for (std::size_t a = 0; a < body.particles.n_owned; ++a) {
    const Vec3& x = body.particles.position[a];
    // The cells around the no-data nodes (x 1375 .. 1575, y 4625 .. 4775) hold no ice; their edges may.
    const bool in_hole = x[0] > 1375.0 + 1e-6 && x[0] < 1575.0 - 1e-6 && x[1] > 4625.0 + 1e-6 && x[1] < 4775.0 - 1e-6;
    ASSERT_FALSE(in_hole) << x[0] << ", " << x[1];
    if (x[1] > 4625.0 && x[1] < 4775.0 && (x[0] < 1375.0 || x[0] > 1575.0)) ++beside;
  }
  EXPECT_GT(beside, 1000u);  // the rows across the hole do hold ice on both sides
}

TEST_F(RasterGeometry, GeoTiffAndNetCdfGiveTheSameBody) {
  write_raster(dir_ / "surface.tif", glacier_grid(surface_of));
  write_raster(dir_ / "bed.tif", glacier_grid(bed_of));
  write_raster(dir_ / "surface.nc", glacier_grid(surface_of), "netCDF");
  write_raster(dir_ / "bed.nc", glacier_grid(bed_of), "netCDF");
  spacing_ = 20.0;
  const Body<3> tif = build_body<3>(read_scene_file(
      scene_file("raster = { surface = \"surface.tif\", bed = \"bed.tif\", " + kWindow + " }").string()));
  const Body<3> nc = build_body<3>(
      read_scene_file(scene_file("raster = { surface = \"surface.nc\", bed = \"bed.nc\", " + kWindow + " }").string()));
  ASSERT_GT(tif.particles.n_owned, 10000u);
  ASSERT_EQ(tif.particles.n_owned, nc.particles.n_owned);
  ASSERT_EQ(tif.bonds.size(), nc.bonds.size());
  double largest = 0.0;
  for (std::size_t a = 0; a < tif.particles.n_owned; ++a)
    largest = std::max(largest, norm(tif.particles.position[a] - nc.particles.position[a]));
  EXPECT_LE(largest, 1e-9);
}

TEST_F(RasterGeometry, ThicknessGivesAFloatingBaseAboveTheBed) {
  write_raster(dir_ / "surface.tif", glacier_grid(surface_of));
  write_raster(dir_ / "bed.tif", glacier_grid([](double, double) { return -500.0; }));
  write_raster(dir_ / "thickness.tif", glacier_grid([](double x, double y) { return surface_of(x, y) + 150.0; }));
  // Base = max(bed, surface - thickness) = -150 m everywhere.
  const Scene scene = read_scene_file(scene_file("raster = { surface = \"surface.tif\", bed = \"bed.tif\", thickness "
                                                 "= \"thickness.tif\", " +
                                                 kWindow + " }")
                                          .string());
  for (const auto& [xy, e] : columns_of(build_body<3>(scene))) ASSERT_NEAR(e.bottom, -150.0, 0.5 * spacing_);
}

TEST_F(RasterGeometry, BaseLayerRegionSelectsTheIceAboveTheBed) {
  write_raster(dir_ / "surface.tif", glacier_grid(surface_of));
  write_raster(dir_ / "bed.tif", glacier_grid(bed_of));
  const Scene scene = read_scene_file(
      scene_file("raster = { surface = \"surface.tif\", bed = \"bed.tif\", " + kWindow + " }", 3, "simple_cubic",
                 "[groups.base]\nregion = { type = \"base_layer\", depth = 15.0 }\nfixed = true\n")
          .string());
  const Body<3> body = build_body<3>(scene);
  // Each column's sites are 10 m apart: the lowest one or two are within 15 m of the bed.
  const auto columns = columns_of(body);
  EXPECT_GE(body.group_size[0], columns.size());
  EXPECT_LE(body.group_size[0], 2 * columns.size());
  for (std::size_t a = 0; a < body.particles.n_owned; ++a) {
    const Vec3& x = body.particles.position[a];
    const bool in_base = body.group_sets.contains(body.particles.group_set[a], 0);
    ASSERT_EQ(in_base, x[2] <= bed_of(x[0], x[1]) + 15.0 + 1e-6) << x[2] - bed_of(x[0], x[1]);
  }
}

// ---- 2D sections -------------------------------------------------------------------------------------------

TEST_F(RasterGeometry, FlowLineFromACsvProfile) {
  std::ofstream(dir_ / "profile.csv") << "# a flow line\nx,surface,bed\n0,300,-100\n1000,150,-250\n1500,60,-300\n";
  spacing_ = 10.0;
  const Scene scene = read_scene_file(scene_file("profile = \"profile.csv\"", 2, "triangular").string());
  const Body<2> body = build_body<2>(scene);
  auto linear = [](double x, double a, double b, double c) {
    return x <= 1000.0 ? a + (b - a) * x / 1000.0 : b + (c - b) * (x - 1000.0) / 500.0;
  };
  const Particles<2>& p = body.particles;
  for (double x = 5.0; x < 1500.0; x += 23.0) {
    double top = -1e300, bottom = 1e300;
    for (std::size_t a = 0; a < p.n_owned; ++a)
      if (std::abs(p.position[a][0] - x) <= 0.5 * spacing_) {
        top = std::max(top, p.position[a][1] + p.radius[a]);
        bottom = std::min(bottom, p.position[a][1] - p.radius[a]);
      }
    // Triangular rows are 0.87 d apart, each with a site within d/2 of x; the surface slopes by 0.18 at most.
    const double slack = 0.18 * 0.5 * spacing_;
    EXPECT_NEAR(top, linear(x, 300.0, 150.0, 60.0), 0.5 * spacing_ + slack) << x;
    EXPECT_NEAR(bottom, linear(x, -100.0, -250.0, -300.0), 0.5 * spacing_ + slack) << x;
  }
}

TEST_F(RasterGeometry, FlowLineAlongAPolylineOfTheRasters) {
  write_raster(dir_ / "surface.tif", glacier_grid(surface_of));
  write_raster(dir_ / "bed.tif", glacier_grid(bed_of));
  // Two segments: 600 m along x, then 300 m at 45 degrees.
  const double turn_x = 1700.0, turn_y = 4500.0, r2 = 300.0 / std::sqrt(2.0);
  const std::string line = "line = [[1100.0, 4500.0], [1700.0, 4500.0], [" + std::to_string(turn_x + r2) + ", " +
                           std::to_string(turn_y + r2) + "]]";
  const Scene scene = read_scene_file(
      scene_file("raster = { surface = \"surface.tif\", bed = \"bed.tif\", " + line + " }", 2, "triangular").string());
  const Body<2> body = build_body<2>(scene);
  auto map_point = [&](double s) {
    return s <= 600.0 ? std::pair{1100.0 + s, 4500.0}
                      : std::pair{turn_x + (s - 600.0) / std::sqrt(2.0), turn_y + (s - 600.0) / std::sqrt(2.0)};
  };
  const Particles<2>& p = body.particles;
  double largest_x = 0.0;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    largest_x = std::max(largest_x, p.position[a][0]);
    const auto [x, y] = map_point(p.position[a][0]);
    ASSERT_LE(p.position[a][1], surface_of(x, y) + 1e-6);
    ASSERT_GE(p.position[a][1], bed_of(x, y) - 1e-6);
  }
  EXPECT_GT(largest_x, 900.0 - spacing_);
  for (double s = 5.0; s < 895.0; s += 29.0) {
    const auto [x, y] = map_point(s);
    double top = -1e300;
    for (std::size_t a = 0; a < p.n_owned; ++a)
      if (std::abs(p.position[a][0] - s) <= 0.5 * spacing_) top = std::max(top, p.position[a][1] + p.radius[a]);
    EXPECT_NEAR(top, surface_of(x, y), 0.5 * spacing_ + 0.1 * 0.5 * spacing_) << s;
  }
}

TEST_F(RasterGeometry, ARandomPackingFillsTheSectionToo) {
  std::ofstream(dir_ / "profile.csv") << "x,surface,bed\n0,300,-100\n600,200,-150\n";
  const Scene scene = read_scene_file(scene_file("profile = \"profile.csv\"", 2, "packing").string());
  const Body<2> body = build_body<2>(scene);
  const Particles<2>& p = body.particles;
  auto top_of = [](double x) { return 300.0 - x / 6.0; };
  auto base_of = [](double x) { return -100.0 - x / 12.0; };
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    ASSERT_LE(p.position[a][1], top_of(p.position[a][0]) + 1e-6);
    ASSERT_GE(p.position[a][1], base_of(p.position[a][0]) - 1e-6);
  }
  // A jammed packing leaves no gap of a diameter: within one diameter along x of any x, a centre lies within a
  // diameter (plus the slope's 1/6 over a diameter) of the surface and of the base.
  for (double x = 10.0; x < 590.0; x += 17.0) {
    double top = -1e300, bottom = 1e300;
    for (std::size_t a = 0; a < p.n_owned; ++a)
      if (std::abs(p.position[a][0] - x) <= spacing_) {
        top = std::max(top, p.position[a][1]);
        bottom = std::min(bottom, p.position[a][1]);
      }
    EXPECT_GE(top, top_of(x) - spacing_ * (1.0 + 1.0 / 6.0)) << x;
    EXPECT_LE(bottom, base_of(x) + spacing_ * (1.0 + 1.0 / 12.0)) << x;
  }
}

// ---- Map fields and the bed as a height field ------------------------------------------------------------

double friction_of(double x, double y) { return 1e6 + 300.0 * (x - 1000.0) + 100.0 * (5000.0 - y); }

TEST_F(RasterGeometry, MapFieldsAreSampledAtTheParticlesMapPoints) {
  write_raster(dir_ / "surface.tif", glacier_grid(surface_of));
  write_raster(dir_ / "bed.tif", glacier_grid(bed_of));
  RasterSpec two = glacier_grid([](double x, double y) { return friction_of(x, y); });
  two.bands.push_back([](double x, double) { return 260.0 - 0.01 * x; });
  write_raster(dir_ / "friction.tif", two);
  const std::string fields =
      "[geometry.fields]\nbasal_friction = \"friction.tif\"\ntemperature = { file = \"friction.tif\", band = 2 }\n";
  const Scene scene = read_scene_file(
      scene_file("raster = { surface = \"surface.tif\", bed = \"bed.tif\", " + kWindow + " }\n" + fields).string());
  const RasterColumns& c = *scene.shape.columns;
  const std::size_t beta = *c.field_index("basal_friction"), temperature = *c.field_index("temperature");
  EXPECT_FALSE(c.field_index("velocity"));
  const Body<3> body = build_body<3>(scene);
  for (std::size_t a = 0; a < body.particles.n_owned; a += 97) {
    const Vec3& x = body.particles.position[a];
    ASSERT_NEAR(*c.field_at(beta, x), friction_of(x[0], x[1]), 1e-6);
    ASSERT_NEAR(*c.field_at(temperature, x), 260.0 - 0.01 * x[0], 1e-9);
  }
  // 2D along a line: the field at the line's point.
  const Scene section = read_scene_file(
      scene_file("raster = { surface = \"surface.tif\", bed = \"bed.tif\", line = [[1100.0, 4500.0], [1100.0, "
                 "4800.0]] }\n" +
                     fields,
                 2, "triangular")
          .string());
  EXPECT_NEAR(*section.shape.columns->field_at(0, Vec3{{120.0, 0.0, 0.0}}), friction_of(1100.0, 4620.0), 1e-6);
  // A field with no data under the ice is refused, naming it and the point.
  write_raster(dir_ / "holed.tif",
               glacier_grid([](double x, double y) { return x > 1500.0 ? NAN : friction_of(x, y); }));
  const std::string message = error_of(scene_file("raster = { surface = \"surface.tif\", bed = \"bed.tif\", " +
                                                  kWindow + " }\n[geometry.fields]\nbasal_friction = \"holed.tif\"\n"));
  EXPECT_NE(message.find("key 'geometry.fields.basal_friction': raster '"), std::string::npos) << message;
  // Nodes from x = 1525 on have no data, so the cells from the node at 1475 on have none.
  EXPECT_NE(message.find("holed.tif' has no data at the map point (1475, "), std::string::npos) << message;
}

// The laws that read map fields name them: a sliding coefficient (beta, c) or a group's velocity components
// that name no field, a coefficient field with a negative value, a velocity_fields that is not a table.
TEST_F(RasterGeometry, FieldNamesOfTheLawsAreChecked) {
  write_raster(dir_ / "surface.tif", glacier_grid(surface_of));
  write_raster(dir_ / "bed.tif", glacier_grid(bed_of));
  write_raster(dir_ / "beta.tif", glacier_grid([](double x, double y) { return friction_of(x, y); }));
  write_raster(dir_ / "negative.tif", glacier_grid([](double x, double) { return x < 1300.0 ? -5.0 : 1.0; }));
  const std::string geometry = "raster = { surface = \"surface.tif\", bed = \"bed.tif\", " + kWindow +
                               " }\n[geometry.fields]\nbeta = \"beta.tif\"\nnegative = \"negative.tif\"\n";
  const std::string bed = "[contacts]\n[bed]\nsurface = \"raster\"\n";
  struct Row {
    std::string more;
    std::vector<std::string> expected;
  };
  const std::vector<Row> rows = {
      {bed + "friction = { law = \"linear\", beta = \"bta\" }\n",
       {"key 'bed.friction.beta'",
        "the name of a [geometry.fields] map field, got \"bta\" (the fields: beta, negative)"}},
      {bed + "friction = { law = \"weertman\", c = \"negative\" }\n",
       {"key 'bed.friction.c'", "the map field 'negative' (raster '", "negative.tif') holds a negative value, -5",
        "expected values >= 0"}},
      {"[groups.inflow]\nregion = { type = \"box\", min = [0.0, 0.0, -1000.0], max = [1200.0, 9000.0, 1000.0] }\n"
       "velocity_fields = { x = \"speed\" }\n",
       {"key 'groups.inflow.velocity_fields.x'", "map field, got \"speed\""}},
      {"[groups.inflow]\nregion = { type = \"box\", min = [0.0, 0.0, -1000.0], max = [1200.0, 9000.0, 1000.0] }\n"
       "initial_velocity_fields = \"beta\"\n",
       {"key 'groups.inflow.initial_velocity_fields'", "expected a table { x = \"NAME\", ... }"}},
  };
  for (const Row& row : rows) {
    const std::string message = error_of(scene_file(geometry, 3, "simple_cubic", row.more));
    for (const std::string& e : row.expected)
      EXPECT_NE(message.find(e), std::string::npos) << e << " not in: " << message;
  }
  // Without map fields the message says so.
  const std::string message =
      error_of(scene_file("raster = { surface = \"surface.tif\", bed = \"bed.tif\", " + kWindow + " }\n", 3,
                          "simple_cubic", bed + "friction = { law = \"linear\", beta = \"beta\" }\n"));
  EXPECT_NE(message.find("(the scene has no map fields)"), std::string::npos) << message;
}

TEST_F(RasterGeometry, TheBedIsAHeightFieldWithItsNormal) {
  write_raster(dir_ / "surface.tif", glacier_grid(surface_of));
  write_raster(dir_ / "bed.tif", glacier_grid(bed_of));
  const Scene scene = read_scene_file(
      scene_file("raster = { surface = \"surface.tif\", bed = \"bed.tif\", " + kWindow + " }").string());
  const RasterColumns& c = *scene.shape.columns;
  for (double x : {1110.0, 1333.0, 1600.0, 1890.0})
    for (double y : {4410.0, 4555.0, 4890.0}) {
      const auto bed = c.bed_at(Vec3{{x, y, 0.0}});
      ASSERT_TRUE(bed);
      EXPECT_NEAR(bed->height, bed_of(x, y), 1e-9);
      // bed_of is bilinear: its gradient is exact, db/dx = 0.05 + 1e-5 (5000 - y), db/dy = -1e-5 (x - 1000).
      const double gx = 0.05 + 1e-5 * (5000.0 - y), gy = -1e-5 * (x - 1000.0), n = std::sqrt(1.0 + gx * gx + gy * gy);
      EXPECT_NEAR(bed->normal[0], -gx / n, 1e-12);
      EXPECT_NEAR(bed->normal[1], -gy / n, 1e-12);
      EXPECT_NEAR(bed->normal[2], 1.0 / n, 1e-12);
    }
  // 2D: along a 45-degree segment the slope is the gradient along it; from a profile, its bed column's slope.
  const double r2 = 300.0 / std::sqrt(2.0);
  const Scene line = read_scene_file(
      scene_file("raster = { surface = \"surface.tif\", bed = \"bed.tif\", line = [[1200.0, 4500.0], [" +
                     std::to_string(1200.0 + r2) + ", " + std::to_string(4500.0 + r2) + "]] }",
                 2, "triangular")
          .string());
  const double s = 100.0, x = 1200.0 + s / std::sqrt(2.0), y = 4500.0 + s / std::sqrt(2.0);
  const auto bed = line.shape.columns->bed_at(Vec3{{s, 0.0, 0.0}});
  const double slope = (0.05 + 1e-5 * (5000.0 - y) - 1e-5 * (x - 1000.0)) / std::sqrt(2.0);
  EXPECT_NEAR(bed->height, bed_of(x, y), 1e-6);
  EXPECT_NEAR(bed->normal[0], -slope / std::sqrt(1.0 + slope * slope), 1e-9);
  std::ofstream(dir_ / "profile.csv") << "x,surface,bed\n0,300,-100\n1000,150,-300\n";
  const Scene profile = read_scene_file(scene_file("profile = \"profile.csv\"", 2, "triangular").string());
  const auto b = profile.shape.columns->bed_at(Vec3{{250.0, 0.0, 0.0}});
  EXPECT_NEAR(b->height, -150.0, 1e-12);
  EXPECT_NEAR(b->normal[0], 0.2 / std::sqrt(1.04), 1e-12);
  EXPECT_NEAR(b->normal[1], 1.0 / std::sqrt(1.04), 1e-12);
}

// ---- Bad input: one message naming the file and key each, exit status 2 -------------------------------------

TEST_F(RasterGeometry, BadInputNamesTheFileAndKey) {
  write_raster(dir_ / "surface.tif", glacier_grid(surface_of));
  write_raster(dir_ / "bed.tif", glacier_grid(bed_of));
  write_raster(dir_ / "high_bed.tif", glacier_grid([](double x, double y) { return surface_of(x, y) + 1.0; }));
  RasterSpec coarse = glacier_grid(bed_of);
  coarse.dx = coarse.dy = 100.0;
  coarse.nx = 11;
  coarse.ny = 8;
  write_raster(dir_ / "coarse_bed.tif", coarse);
  RasterSpec degrees = glacier_grid(bed_of);
  degrees.epsg = 4326;
  degrees.x_left = -50.0;
  degrees.y_top = 70.0;
  degrees.dx = degrees.dy = 0.01;
  write_raster(dir_ / "degrees.tif", degrees);
  std::ofstream(dir_ / "text.tif") << "not a raster\n";
  const std::string ok = "raster = { surface = \"surface.tif\", bed = \"bed.tif\", " + kWindow + " }";
  auto with = [&](const std::string& from, const std::string& to) {
    std::string s = ok;
    s.replace(s.find(from), from.size(), to);
    return s;
  };
  struct Row {
    std::string geometry;
    std::vector<std::string> expected;
  };
  const std::vector<Row> rows = {
      {with("bed.tif", "missing.tif"), {"glacier.toml:", "key 'geometry.raster.bed'", "missing.tif': no such file"}},
      {with("bed.tif", "text.tif"), {"key 'geometry.raster.bed'", "text.tif': not a raster GDAL can read"}},
      {with(kWindow, "window = [800.0, 4400.0, 1900.0, 4900.0]"),
       {"key 'geometry.raster.surface'", "surface.tif': the window [800, 4400, 1900, 4900]", "not inside"}},
      {with("bed.tif", "high_bed.tif"),
       {"key 'geometry.raster.window'", "the bed is at or above the surface everywhere in the window"}},
      {with("bed.tif", "coarse_bed.tif"),
       {"key 'geometry.raster.bed'", "coarse_bed.tif' and the surface", "different grids"}},
      {with("bed.tif", "degrees.tif"),
       {"key 'geometry.raster.bed'", "degrees.tif': has the geographic coordinate system"}},
      {with(" }", ", band = 2 }"), {"key 'geometry.raster.surface'", "surface.tif': has 1 band; key 'band' = 2"}},
      {"raster = { surface = \"surface.tif\", " + kWindow + " }", {"key 'geometry.raster.bed': missing"}},
      {ok + "\nshape = { type = \"box\", min = [0.0, 0.0, 0.0], max = [1.0, 1.0, 1.0] }",
       {"key 'geometry.shape'", "not both"}},
  };
  for (const Row& row : rows) {
    const std::string message = error_of(scene_file(row.geometry));
    ASSERT_FALSE(message.empty()) << row.geometry;
    for (const std::string& part : row.expected) EXPECT_NE(message.find(part), std::string::npos) << message;
  }
  // Different grids are accepted when resampling is stated.
  EXPECT_EQ(
      error_of(scene_file(with(" }", ", resample = \"bilinear\" }").replace(ok.find("bed.tif"), 7, "coarse_bed.tif"))),
      "");
  // The command line: exit status 2 and the message.
  const fs::path bad = scene_file(with("bed.tif", "missing.tif"));
  const std::string command =
      std::string(NUMFRAC_EXECUTABLE) + " check " + bad.string() + " > " + (dir_ / "out.txt").string() + " 2>&1";
  const int raw = std::system(command.c_str());
  EXPECT_EQ(WIFEXITED(raw) ? WEXITSTATUS(raw) : -1, 2);
  std::ifstream out(dir_ / "out.txt");
  const std::string text((std::istreambuf_iterator<char>(out)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("key 'geometry.raster.bed': raster '"), std::string::npos) << text;
}

TEST_F(RasterGeometry, BadProfilesNameTheFileAndLine) {
  std::ofstream(dir_ / "no_header.csv") << "0,300,-100\n1000,150,-250\n";
  std::ofstream(dir_ / "backwards.csv") << "x,surface,bed\n0,300,-100\n0,150,-250\n";
  std::ofstream(dir_ / "no_ice.csv") << "x,surface,bed\n0,300,300\n10,150,250\n";
  const std::vector<std::pair<std::string, std::string>> rows = {
      {"profile = \"missing.csv\"", "key 'geometry.profile': cannot open the profile file"},
      {"profile = \"no_header.csv\"", "no_header.csv:1: unknown column \"0\""},
      {"profile = \"backwards.csv\"", "backwards.csv:3: x must increase"},
      {"profile = \"no_ice.csv\"", "no_ice.csv: the base is at or above the surface in every row"},
  };
  for (const auto& [geometry, expected] : rows) {
    const std::string message = error_of(scene_file(geometry, 2, "triangular"));
    EXPECT_NE(message.find(expected), std::string::npos) << message;
  }
  EXPECT_NE(error_of(scene_file("profile = \"no_ice.csv\"", 3, "fcc")).find("a profile is a 2D flow-line section"),
            std::string::npos);
}

}  // namespace
}  // namespace numfrac

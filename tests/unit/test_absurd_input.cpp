// Absurd sizes and values are refused before anything large is allocated, with the estimate named: a lattice
// spacing or packing radius far too small for the shape, NaN, infinite or astronomical particles in a file,
// and an HDF5 dataset that declares more values than the machine holds.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

#include "io/particle_file.hpp"
#include "io/scene_reader.hpp"
#include "scene/builder.hpp"
#include "scene/sizing.hpp"
#include "support/scene_text.hpp"

namespace numfrac {
namespace {

namespace fs = std::filesystem;
using testing::auto_steps;
using testing::box_geometry;
using testing::ice;
using testing::lattice_table;
using testing::rock;

// A 1 m x 0.5 m triangular plate of the given spacing (m).
std::string plate(const std::string& spacing) {
  return "dimension = 2\n" + ice() + lattice_table("triangular", spacing) + box_geometry("0.0, 0.0", "1.0, 0.5") +
         auto_steps(1) + testing::no_snapshots();
}

// A 3D block of loose random packing with radii uniform in [r, 1.5 r].
std::string packed_block(const std::string& r, const std::string& r_max) {
  return "dimension = 3\n" + rock() +
         "[packing]\nmode = \"loose\"\npacking_fraction = 0.6\nradius = { distribution = " + "\"uniform\", min = " + r +
         ", max = " + r_max + " }\n" + box_geometry("0.0, 0.0, 0.0", "0.1, 0.05, 0.05") + auto_steps(1) +
         testing::no_snapshots();
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

void expect_all(const std::string& message, std::initializer_list<const char*> pieces) {
  for (const char* piece : pieces) EXPECT_NE(message.find(piece), std::string::npos) << piece << " in: " << message;
}

TEST(SceneSize, LatticeEstimateMatchesTheBuiltCount) {
  const Scene scene = read_scene_text(plate("0.01"), "plate.toml");
  const double built = static_cast<double>(build_body<2>(scene).particles.n_owned);
  // 1 m x 0.5 m over sqrt(3)/2 (1 cm)^2 per site: 5774 sites; the box's edge rows add about 2%.
  EXPECT_NEAR(estimate_scene_size(scene).particles / built, 1.0, 0.03) << built;
}

TEST(SceneSize, PackingEstimateMatchesTheBuiltCount) {
  // A 10 cm x 5 cm plate, area fraction 0.6 of radii uniform in [2, 3] mm: 0.6 * 5e-3 m^2 / (pi 6.33e-6 m^2),
  // about 151 particles.
  const std::string plate_scene = "dimension = 2\n" + ice() +
                                  "[packing]\nmode = \"loose\"\npacking_fraction = 0.6\nradius = { distribution = "
                                  "\"uniform\", min = 0.002, max = 0.003 }\n" +
                                  box_geometry("0.0, 0.0", "0.1, 0.05") + auto_steps(1) + testing::no_snapshots();
  const Scene scene = read_scene_text(plate_scene, "plate.toml");
  const double built = static_cast<double>(build_body<2>(scene).particles.n_owned);
  EXPECT_NEAR(estimate_scene_size(scene).particles / built, 1.0, 0.15) << built;
}

TEST(SceneSize, SpacingFarTooSmallIsRefusedWithTheEstimate) {
  const Scene scene = read_scene_text(plate("1e-4"), "plate.toml");
  // 0.5 m^2 / (sqrt(3)/2 1e-8 m^2) = 5.77e7 particles: above a 1 GiB machine, within a 1 TiB one.
  expect_all(error_of([&] { check_scene_size(scene, 1, 1024.0 * 1024 * 1024); }),
             {"plate.toml: key 'lattice.spacing'", "about 5.77e+07 particles", "bytes per particle",
              "this machine has 1 GiB"});
  EXPECT_NO_THROW(check_scene_size(scene, 1, 1024.0 * 1024 * 1024 * 1024));
  // Shared among 100 ranks it fits 1 GiB each.
  EXPECT_NO_THROW(check_scene_size(scene, 100, 1024.0 * 1024 * 1024));
}

TEST(SceneSize, BuildRefusesAThousandTimesSmallerSpacingAtOnce) {
  // The block's fcc spacing of 1 cm made 1e-5 m: ~3.5e11 sites, far beyond any machine.
  const std::string block = "dimension = 3\n" + rock() + lattice_table("fcc", "1e-5") +
                            box_geometry("0.0, 0.0, 0.0", "0.1, 0.05, 0.05") + auto_steps(1);
  const Scene scene = read_scene_text(block, "block.toml");
  const auto t0 = std::chrono::steady_clock::now();
  expect_all(error_of([&] { build_body<3>(scene); }), {"block.toml: key 'lattice.spacing'", "e+11 particles"});
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 1.0);
}

TEST(SceneSize, BuildRefusesAPackingOfTinyRadiiAtOnce) {
  const Scene scene = read_scene_text(packed_block("1e-7", "1.5e-7"), "block.toml");
  const auto t0 = std::chrono::steady_clock::now();
  expect_all(error_of([&] { build_body<3>(scene); }), {"block.toml: key 'packing.radius'", "e+16 particles"});
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 1.0);
}

TEST(SceneSize, HugeLognormalSigmaNamesTheRadiusKey) {
  // Untruncated, sigma = 50 spans radii over many decades: the reader names the radius, not the time step.
  std::string scene = packed_block("0.002", "0.003");
  const std::string uniform = "{ distribution = \"uniform\", min = 0.002, max = 0.003 }";
  scene.replace(scene.find(uniform), uniform.size(), "{ distribution = \"lognormal\", median = 0.002, sigma = 50.0 }");
  expect_all(error_of([&] { read_scene_text(scene, "block.toml"); }),
             {"block.toml", "key 'packing.radius'", "at most 20"});
  expect_all(error_of([&] { read_scene_text(packed_block("1e-12", "1.5e-12"), "block.toml"); }),
             {"block.toml", "key 'packing.radius'", "from 1e-9 to 1e6 m"});
}

class AbsurdParticleFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("numfrac_absurd_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string csv_error(const std::string& text) {
    const std::string path = (dir_ / "set.csv").string();
    std::ofstream(path) << text;
    return error_of([&] { read_particle_file(path, 3, {"rock"}, "scene.toml: key 'packing.file'"); });
  }
  fs::path dir_;
};

TEST_F(AbsurdParticleFile, CsvNonFiniteOrAstronomicalValuesNameTheLineAndColumn) {
  expect_all(csv_error("x,y,z,radius\n0,0,0,0.001\n0,nan,0,0.001\n"), {"set.csv:3", "column 'y'", "'nan'"});
  expect_all(csv_error("x,y,z,radius\n0,0,inf,0.001\n"), {"set.csv:2", "column 'z'", "within +-1e9"});
  expect_all(csv_error("x,y,z,radius\n1e300,0,0,0.001\n"), {"set.csv:2", "column 'x'", "'1e300'"});
  expect_all(csv_error("x,y,z,radius\n0,0,0,1e300\n"), {"set.csv:2", "column 'radius'", "from 1e-9 to 1e6", "'1e300'"});
  expect_all(csv_error("x,y,z,radius\n0,0,0,nan\n"), {"set.csv:2", "column 'radius'", "'nan'"});
}

TEST_F(AbsurdParticleFile, Hdf5RadiusOfOneE300IsRefused) {
  ParticleSet set;
  set.dimension = 3;
  set.position = {Vec3{{0, 0, 0}}, Vec3{{1.0, 0, 0}}};
  set.radius = {0.001, 1e300};
  const std::string path = (dir_ / "set.h5").string();
  write_particle_file(path, set, {"rock"});
  expect_all(error_of([&] { read_particle_file(path, 3, {"rock"}, "here"); }),
             {"set.h5", "radius of row 1 is 1e+300", "from 1e-9 to 1e6"});
  set.radius[1] = 0.001;
  set.position[1][2] = std::nan("");
  write_particle_file(path, set, {"rock"});
  expect_all(error_of([&] { read_particle_file(path, 3, {"rock"}, "here"); }),
             {"set.h5", "position of row 1 is not finite"});
}

TEST_F(AbsurdParticleFile, Hdf5DatasetDeclaringATrillionParticlesIsRefusedBeforeReading) {
  // A chunked dataset that was never written occupies no space: a few kB of file declare 1e12 x 3 doubles.
  const std::string path = (dir_ / "huge.h5").string();
  const hid_t file = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  const hsize_t dims[2] = {1'000'000'000'000ULL, 3}, chunk[2] = {1024, 3};
  const hid_t space = H5Screate_simple(2, dims, nullptr), plist = H5Pcreate(H5P_DATASET_CREATE);
  H5Pset_chunk(plist, 2, chunk);
  const hid_t dataset = H5Dcreate2(file, "position", H5T_IEEE_F64LE, space, H5P_DEFAULT, plist, H5P_DEFAULT);
  ASSERT_GE(dataset, 0);
  H5Dclose(dataset);
  H5Pclose(plist);
  H5Sclose(space);
  H5Fclose(file);
  ASSERT_LT(fs::file_size(path), 100'000u);
  expect_all(error_of([&] { read_particle_file(path, 3, {"rock"}, "scene.toml: key 'packing.file'"); }),
             {"huge.h5", "dataset 'position' declares 1000000000000 x 3 values", "GiB of memory",
              "scene.toml: key 'packing.file'"});
}

#ifdef NUMFRAC_EXECUTABLE  // not in numfrac_reader_tests, which builds no numfrac
TEST(AbsurdCommandLine, CheckOfASceneTooLargeExitsWithTwoAndNamesTheKey) {
  const fs::path scene = fs::temp_directory_path() / ("numfrac_absurd_cli_" + std::to_string(::getpid()) + ".toml");
  std::ofstream(scene) << "dimension = 3\n" + rock() + lattice_table("fcc", "1e-5") +
                              box_geometry("0.0, 0.0, 0.0", "0.1, 0.05, 0.05") + auto_steps(1);
  const std::string command = std::string(NUMFRAC_EXECUTABLE) + " check " + scene.string() + " 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::string output;
  char buffer[4096];
  while (fgets(buffer, sizeof buffer, pipe)) output += buffer;
  const int status = pclose(pipe);
  fs::remove(scene);
  ASSERT_TRUE(WIFEXITED(status)) << output;
  EXPECT_EQ(WEXITSTATUS(status), 2) << output;
  expect_all(output, {"key 'lattice.spacing'", "particles", "this machine has"});
}
#endif

}  // namespace
}  // namespace numfrac

// Fragments: union-find components of the live bonds, the binned size distribution and its power-law fit,
// the two CSV files `numfrac fragments` writes, and its figure (drawn by python/numfrac_plot, or absent with
// a warning when python3 or matplotlib is missing).
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include <unistd.h>

#include "analysis/fragments.hpp"
#include "io/figure.hpp"
#include "io/snapshot_writer.hpp"
#include "model/errors.hpp"

using namespace numfrac;

namespace {
namespace fs = std::filesystem;

SnapshotData particles(std::size_t n) {
  SnapshotData s;
  s.dimension = 2;
  for (std::size_t a = 0; a < n; ++a) {
    s.global_id().push_back(static_cast<std::int64_t>(100 + a));
    s.position().insert(s.position().end(), {double(a), 0.0, 0.0});
    s.real("mass").push_back(2.0);
  }
  return s;
}

// A fresh folder, removed with its files at the end of the test.
struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& name)
      : path(fs::temp_directory_path() / ("numfrac_" + name + "_" + std::to_string(getpid()))) {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
  std::string str() const { return path.string(); }
};

// Sets an environment variable for the scope of a test, restoring what was there.
struct ScopedEnv {
  std::string name;
  bool had = false;
  std::string old;
  ScopedEnv(const std::string& n, const std::string& value) : name(n) {
    if (const char* v = std::getenv(n.c_str())) had = true, old = v;
    setenv(n.c_str(), value.c_str(), 1);
  }
  ~ScopedEnv() { had ? setenv(name.c_str(), old.c_str(), 1) : unsetenv(name.c_str()); }
};

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// A PNG file, whole: the signature, the header chunk first with a plausible size, the end chunk last, and
// more bytes than an empty canvas compresses to.
void expect_valid_png(const fs::path& path) {
  const std::string bytes = read_file(path);
  ASSERT_GT(bytes.size(), 20000u) << path;
  EXPECT_EQ(bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_EQ(bytes.substr(12, 4), "IHDR");
  const auto be32 = [&](std::size_t at) {
    return (std::uint32_t(std::uint8_t(bytes[at])) << 24) | (std::uint32_t(std::uint8_t(bytes[at + 1])) << 16) |
           (std::uint32_t(std::uint8_t(bytes[at + 2])) << 8) | std::uint32_t(std::uint8_t(bytes[at + 3]));
  };
  EXPECT_GE(be32(16), 600u);  // width, px
  EXPECT_GE(be32(20), 400u);  // height, px
  EXPECT_EQ(bytes.substr(bytes.size() - 8, 4), "IEND");
  EXPECT_FALSE(fs::exists(path.string() + ".tmp"));
}

// When the figure was not drawn, the reason must be a missing interpreter or matplotlib (then the test has
// nothing to check): anything else is a failure of the plotting module.
bool plotting_unavailable(const std::string& message) { return message.find("is not installed") != std::string::npos; }

// 19 fragments of 1 to 11 particles of 0.1 kg (chains bonded to their first particle), 5 single particles,
// with a fitted range of 3 bins: what the command made of it before its figure moved to numfrac_plot.
SnapshotData chains_snapshot() {
  SnapshotData s = particles(0);
  for (const int size : {11, 7, 7, 6, 5, 5, 4, 4, 3, 3, 3, 2, 2, 2, 1, 1, 1, 1, 1}) {
    const std::size_t first = s.global_id().size();
    for (int k = 0; k < size; ++k) {
      const std::size_t a = s.global_id().size();
      s.global_id().push_back(static_cast<std::int64_t>(1000 - 3 * a));
      s.position().insert(s.position().end(), {0.013 * double(a), 0.007 * double(a % 5), 0.0});
      s.real("mass").push_back(0.1);
      if (k > 0) s.bonds.insert(s.bonds.end(), {static_cast<std::int64_t>(first), static_cast<std::int64_t>(a)});
    }
  }
  const std::size_t n = s.global_id().size();
  s.real("velocity").assign(3 * n, 0.0);
  s.real("displacement").assign(3 * n, 0.0);
  s.real("orientation").assign(n, 0.0);
  s.int32("broken_bonds").assign(n, 0);
  s.step = 1234;
  s.time = 0.0125;
  return s;
}

const char* const kChainsFragmentsCsv = R"(rank,particles,mass,x,y,z,smallest_global_id
0,11,1.0999999999999999,0.065000000000000016,0.012727272727272731,0,970
1,7,0.69999999999999996,0.27300000000000002,0.017000000000000001,0,928
2,7,0.69999999999999996,0.18200000000000002,0.013000000000000001,0,949
3,6,0.59999999999999998,0.35749999999999998,0.011666666666666669,0,910
4,5,0.5,0.49399999999999999,0.014000000000000002,0,880
5,5,0.5,0.42899999999999994,0.014000000000000002,0,895
6,4,0.40000000000000002,0.60450000000000004,0.010500000000000001,0,856
7,4,0.40000000000000002,0.55249999999999999,0.017500000000000002,0,868
8,3,0.30000000000000004,0.72799999999999987,0.0070000000000000001,0,829
9,3,0.30000000000000004,0.68899999999999983,0.021000000000000001,0,838
10,3,0.30000000000000004,0.64999999999999991,0.011666666666666667,0,847
11,2,0.20000000000000001,0.8125,0.017500000000000002,0,811
12,2,0.20000000000000001,0.78649999999999998,0.0035000000000000005,0,817
13,2,0.20000000000000001,0.76050000000000006,0.024500000000000001,0,823
14,1,0.10000000000000001,0.88400000000000001,0.021000000000000001,0,796
15,1,0.10000000000000001,0.87100000000000011,0.014000000000000002,0,799
16,1,0.10000000000000001,0.85799999999999998,0.007000000000000001,0,802
17,1,0.10000000000000001,0.84499999999999997,0,0,805
18,1,0.10000000000000001,0.83199999999999996,0.028000000000000004,0,808
)";

const char* const kChainsSizesCsv = R"(mass_low,mass_high,count,density,in_fit
0.079432823472428152,0.12589254117941673,5,50,0
0.12589254117941673,0.19952623149688797,0,0,0
0.19952623149688797,0.316227766016838,6,30,1
0.316227766016838,0.50118723362727247,4,20,1
0.50118723362727247,0.79432823472428182,3,15,1
0.79432823472428182,1.2589254117941677,1,2,0
)";

// A run folder holding chains_snapshot() as snapshots.h5.
void write_chains_run(const TempDir& run) {
  SnapshotWriter writer(run.str());
  writer.write(chains_snapshot());
  writer.close();
}

// Runs `numfrac fragments RUN_DIR` (the function), returns its exit status and what it wrote on stderr.
int fragments_with_stderr(const TempDir& run, std::string* err) {
  ::testing::internal::CaptureStderr();
  const int status = fragments_command(run.str(), -1, 5);
  *err = ::testing::internal::GetCapturedStderr();
  return status;
}

// The module's folder, for the tests that hide matplotlib behind a stand-in.
const fs::path kPythonDir = fs::path(NUMFRAC_SOURCE_DIR) / "python";
}  // namespace

TEST(Fragments, ComponentsOfTheLiveBondGraph) {
  SnapshotData s = particles(7);
  s.bonds = {0, 1, 1, 2, 2, 0, 4, 5, 6, 5};  // {0,1,2} (a loop), {3} alone, {4,5,6}
  s.real("mass")[6] = 4.0;
  const std::vector<Fragment> f = find_fragments(s);
  ASSERT_EQ(f.size(), 3u);
  EXPECT_EQ(f[0].particles, 3);  // {4,5,6}: 8 kg, the heaviest
  EXPECT_DOUBLE_EQ(f[0].mass, 8.0);
  EXPECT_DOUBLE_EQ(f[0].centre[0], (4 * 2.0 + 5 * 2.0 + 6 * 4.0) / 8.0);
  EXPECT_EQ(f[0].smallest_global_id, 104);
  EXPECT_EQ(f[1].particles, 3);
  EXPECT_DOUBLE_EQ(f[1].mass, 6.0);
  EXPECT_DOUBLE_EQ(f[1].centre[0], 1.0);
  EXPECT_EQ(f[2].particles, 1);
  EXPECT_EQ(f[2].smallest_global_id, 103);
}

// Fragments drawn from an exact power law n(s) ~ s^-tau give back tau.
TEST(Fragments, PowerLawFitRecoversTheExponent) {
  for (const double tau : {1.5, 5.0 / 3.0}) {
    std::vector<Fragment> fragments;
    for (int s = 1; s <= 20000; ++s) {
      const auto count = static_cast<long>(std::lround(1.0e6 * std::pow(double(s), -tau)));
      for (long k = 0; k < count; ++k) {
        Fragment f;
        f.particles = s;
        f.mass = 0.5 * s;
        fragments.push_back(f);
      }
    }
    std::sort(fragments.begin(), fragments.end(), [](const Fragment& a, const Fragment& b) { return a.mass > b.mass; });
    const PowerLawFit fit = fit_size_distribution(fragments, 0.5);
    std::printf("synthetic tau %.4f: fitted %.4f over %.2f decades, %d bins\n", tau, fit.exponent, fit.decades,
                fit.fitted_bins);
    EXPECT_NEAR(fit.exponent, tau, 0.02);
    EXPECT_GT(fit.decades, 2.5);
  }
}

TEST(Fragments, TooFewSizesGiveNoFit) {
  std::vector<Fragment> fragments(3);
  for (Fragment& f : fragments) f.particles = 1, f.mass = 1.0;
  const PowerLawFit fit = fit_size_distribution(fragments, 1.0);
  EXPECT_EQ(fit.fitted_bins, 0);
}

// The command writes the two CSV files exactly as before the figure moved to Python, and a whole PNG.
TEST(Fragments, CommandWritesTheCsvFilesAndTheFigure) {
  const TempDir run("fragments_command");
  write_chains_run(run);
  std::string err;
  ASSERT_EQ(fragments_with_stderr(run, &err), 0);
  EXPECT_EQ(read_file(run.path / "fragments.csv"), kChainsFragmentsCsv);
  EXPECT_EQ(read_file(run.path / "fragment_sizes.csv"), kChainsSizesCsv);
  if (!fs::exists(run.path / "fragment_sizes.png")) {
    ASSERT_TRUE(plotting_unavailable(err)) << err;
    GTEST_SKIP() << "no figure to check: " << err;
  }
  EXPECT_EQ(err, "");
  expect_valid_png(run.path / "fragment_sizes.png");
}

// The exponent in the figure's legend is the one the command prints: the module refits the CSV files with
// numfrac's own centres and sums (synthetic n(s) ~ s^-1.5 fragments, 1 to 200 particles).
TEST(Fragments, FigureFitsTheExponentTheCommandPrints) {
  std::vector<Fragment> fragments;
  for (int s = 1; s <= 200; ++s)
    for (long k = 0; k < std::lround(1e4 * std::pow(double(s), -1.5)); ++k) {
      Fragment f;
      f.particles = s;
      f.mass = 0.25 * s;
      fragments.push_back(f);
    }
  std::sort(fragments.begin(), fragments.end(), [](const Fragment& a, const Fragment& b) { return a.mass > b.mass; });
  const PowerLawFit fit = fit_size_distribution(fragments, 0.25);
  ASSERT_GE(fit.fitted_bins, 3);
  const TempDir dir("fragments_fit");
  write_fragment_csvs(dir.str(), fragments, fit);
  std::string message;
  const std::string png = dir.str() + "/sizes.png";
  if (!draw_figure("fragments", dir.str(), png, {"--dimension", "2"}, &message)) {
    ASSERT_TRUE(plotting_unavailable(message)) << message;
    GTEST_SKIP() << "no figure to check: " << message;
  }
  expect_valid_png(png);
  // "wrote PATH: N fragments, tau = T over D decades (B bins)"
  const std::size_t at = message.find("tau = ");
  ASSERT_NE(at, std::string::npos) << message;
  std::printf("numfrac_plot: %s; the command's fit: tau = %.6f over %.2f decades\n", message.c_str(), fit.exponent,
              fit.decades);
  EXPECT_NEAR(std::stod(message.substr(at + 6)), fit.exponent, 1e-6);
  EXPECT_NE(message.find(std::to_string(fragments.size()) + " fragments"), std::string::npos) << message;
  EXPECT_NE(message.find("(" + std::to_string(fit.fitted_bins) + " bins)"), std::string::npos) << message;
}

// matplotlib missing (a stand-in package that fails to import as a missing one does): one warning line
// naming it, the CSV files still written, exit status 0, and no PNG, not even one left from an earlier run.
TEST(Fragments, WithoutMatplotlibTheCsvFilesAreWrittenAndThePngIsAbsent) {
  const TempDir run("fragments_no_matplotlib");
  write_chains_run(run);
  const TempDir modules("fragments_fake_matplotlib");
  fs::create_directory_symlink(kPythonDir / "numfrac_plot", modules.path / "numfrac_plot");
  fs::create_directories(modules.path / "matplotlib");
  std::ofstream(modules.path / "matplotlib" / "__init__.py")
      << "raise ModuleNotFoundError(\"No module named 'matplotlib'\", name=\"matplotlib\")\n";
  std::ofstream(run.path / "fragment_sizes.png") << "a figure of an earlier snapshot";
  const ScopedEnv module_path("NUMFRAC_PLOT", modules.str());
  std::string err;
  ASSERT_EQ(fragments_with_stderr(run, &err), 0);
  EXPECT_EQ(read_file(run.path / "fragments.csv"), kChainsFragmentsCsv);
  EXPECT_EQ(read_file(run.path / "fragment_sizes.csv"), kChainsSizesCsv);
  EXPECT_FALSE(fs::exists(run.path / "fragment_sizes.png"));
  EXPECT_FALSE(fs::exists(run.path / "fragment_sizes.png.tmp"));
  if (err.find("python3 is not installed") != std::string::npos) GTEST_SKIP() << err;
  EXPECT_NE(err.find("fragment_sizes.png not drawn: numfrac_plot: matplotlib is not installed for "), std::string::npos)
      << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
}

// No interpreter, no module: the same warning, naming what is missing.
TEST(Fragments, WithoutPythonOrTheModuleThePngIsAbsentWithAWarning) {
  const TempDir run("fragments_no_python");
  write_chains_run(run);
  {
    const ScopedEnv python("NUMFRAC_PYTHON", (run.path / "no-such-python3").string());
    std::string err;
    ASSERT_EQ(fragments_with_stderr(run, &err), 0);
    EXPECT_EQ(err,
              "numfrac fragments: warning: " + run.str() +
                  "/fragment_sizes.png not drawn: cannot run NUMFRAC_PYTHON=" + run.str() +
                  "/no-such-python3: No such file or directory; fragments.csv and fragment_sizes.csv are written\n");
    EXPECT_EQ(read_file(run.path / "fragment_sizes.csv"), kChainsSizesCsv);
    EXPECT_FALSE(fs::exists(run.path / "fragment_sizes.png"));
  }
  {
    const TempDir empty("fragments_no_module");
    const ScopedEnv module_path("NUMFRAC_PLOT", empty.str());
    std::string err;
    ASSERT_EQ(fragments_with_stderr(run, &err), 0);
    EXPECT_NE(err.find("not drawn: NUMFRAC_PLOT=" + empty.str() + " holds no numfrac_plot/__main__.py"),
              std::string::npos)
        << err;
    EXPECT_EQ(read_file(run.path / "fragments.csv"), kChainsFragmentsCsv);
    EXPECT_FALSE(fs::exists(run.path / "fragment_sizes.png"));
  }
}

// A snapshot whose bond rows point outside its particles (a damaged or foreign file) is one clear error, not a
// crash; so is an index of 2^62.
TEST(Fragments, BondEndOutsideTheParticlesIsAnInputError) {
  for (const std::int64_t bad : {std::int64_t(1000000), std::int64_t(-5), std::int64_t(1) << 62}) {
    const TempDir run("fragments_bad_bond");
    write_chains_run(run);
    // The writer refuses such a row, so the file is damaged afterwards, as a foreign writer or a bad disk would.
    {
      const std::string h5 = run.str() + "/snapshots.h5";
      const hid_t file = H5Fopen(h5.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
      ASSERT_GE(file, 0);
      const hid_t dataset = H5Dopen2(file, "/snapshot_000000/bonds", H5P_DEFAULT);
      ASSERT_GE(dataset, 0);
      const hid_t space = H5Dget_space(dataset);
      const hsize_t start[2] = {1, 1}, count[2] = {1, 1};
      H5Sselect_hyperslab(space, H5S_SELECT_SET, start, nullptr, count, nullptr);
      const hid_t one = H5Screate_simple(2, count, nullptr);
      ASSERT_GE(H5Dwrite(dataset, H5T_NATIVE_INT64, one, space, H5P_DEFAULT, &bad), 0);
      H5Sclose(one);
      H5Sclose(space);
      H5Dclose(dataset);
      H5Fclose(file);
    }
    try {
      fragments_command(run.str(), -1, 5);
      ADD_FAILURE() << "no error for the end " << bad;
    } catch (const numfrac::InputError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("snapshots.h5, snapshot 0: bond 1 has the end " + std::to_string(bad)), std::string::npos)
          << what;
      EXPECT_NE(what.find("not a particle row 0.."), std::string::npos) << what;
    }
  }
}

// Fragments: union-find components of the live bonds, the binned size distribution and its power-law fit,
// and the PNG the command writes.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include <unistd.h>

#include "analysis/fragments.hpp"

using namespace numfrac;

namespace {
SnapshotData particles(std::size_t n) {
  SnapshotData s;
  s.dimension = 2;
  for (std::size_t a = 0; a < n; ++a) {
    s.global_id.push_back(static_cast<std::int64_t>(100 + a));
    s.position.insert(s.position.end(), {double(a), 0.0, 0.0});
    s.mass.push_back(2.0);
  }
  return s;
}
}  // namespace

TEST(Fragments, ComponentsOfTheLiveBondGraph) {
  SnapshotData s = particles(7);
  s.bonds = {0, 1, 1, 2, 2, 0, 4, 5, 6, 5};  // {0,1,2} (a loop), {3} alone, {4,5,6}
  s.mass[6] = 4.0;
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

TEST(Fragments, PngIsAValidImage) {
  std::vector<Fragment> fragments;
  for (int s = 1; s <= 200; ++s)
    for (long k = 0; k < std::lround(1e4 * std::pow(double(s), -1.5)); ++k) {
      Fragment f;
      f.particles = s;
      f.mass = s;
      fragments.push_back(f);
    }
  std::sort(fragments.begin(), fragments.end(), [](const Fragment& a, const Fragment& b) { return a.mass > b.mass; });
  const std::string path = (std::filesystem::temp_directory_path() / ("numfrac_png_" + std::to_string(getpid()) + ".png")).string();
  write_distribution_png(path, fit_size_distribution(fragments, 1.0), "test");
  std::ifstream in(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::filesystem::remove(path);
  ASSERT_GT(bytes.size(), 640u * 480u * 3u);
  EXPECT_EQ(bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_EQ(bytes.substr(12, 4), "IHDR");
  EXPECT_EQ(bytes.substr(bytes.size() - 8, 4), "IEND");
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
}

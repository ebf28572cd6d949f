// The damage measures of a fretting run (measure_damage, src/run/parts/fretting.hpp; docs/fretting.md "Damage")
// on hand-made lattices with known answers: a straight crack (vertical, inclined in 2D and 3D), a bent one, a
// detached platelet and one held by a few bonds.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "io/scene_reader.hpp"
#include "model/errors.hpp"
#include "run/parts/fretting.hpp"
#include "support/scene_text.hpp"

namespace numfrac {
namespace {

constexpr double kSpacing = 1.0e-5;  // m
constexpr double kPi = 3.14159265358979323846;

// A square (2D) or simple cubic (3D) lattice of nx x ny (x nz) sites at spacing s, its top row at y = 0 (2D) or
// z = 0 (3D), bonds to the next site along each axis (and in 2D, with `diagonals`, along both diagonals), all
// alive; the site's volume s^3.
struct Lattice {
  int dimension = 2, nx = 0, ny = 0, nz = 1;
  std::vector<DamageSite> sites;
  std::vector<DamageBond> bonds;
  std::int64_t id(int i, int j, int k = 0) const { return (static_cast<std::int64_t>(k) * ny + j) * nx + i; }
  Vec3 at(std::int64_t gid) const { return sites[static_cast<std::size_t>(gid)].position; }
};

Lattice make_lattice(int dimension, int nx, int ny, int nz = 1, bool diagonals = false) {
  Lattice l;
  l.dimension = dimension, l.nx = nx, l.ny = ny, l.nz = nz;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        DamageSite s;
        s.global_id = l.id(i, j, k);
        s.position =
            dimension == 2 ? Vec3{i * kSpacing, -j * kSpacing, 0.0} : Vec3{i * kSpacing, j * kSpacing, -k * kSpacing};
        s.volume = kSpacing * kSpacing * kSpacing;
        l.sites.push_back(s);
        if (i + 1 < nx) l.bonds.push_back({l.id(i, j, k), l.id(i + 1, j, k), true});
        if (j + 1 < ny) l.bonds.push_back({l.id(i, j, k), l.id(i, j + 1, k), true});
        if (dimension == 3 && k + 1 < nz) l.bonds.push_back({l.id(i, j, k), l.id(i, j, k + 1), true});
        if (diagonals && dimension == 2 && j + 1 < ny) {
          if (i + 1 < nx) l.bonds.push_back({l.id(i, j), l.id(i + 1, j + 1), true});
          if (i > 0) l.bonds.push_back({l.id(i, j), l.id(i - 1, j + 1), true});
        }
      }
  return l;
}

// Breaks every bond whose segment the crack crosses: in 2D the segment from `from` along `direction` for
// `length`; in 3D the band of that segment (in x-z) swept along y.
void cut(Lattice& l, Vec3 from, double angle_degrees, double length) {
  const double a = angle_degrees * kPi / 180.0;
  const int up = l.dimension - 1;
  for (DamageBond& b : l.bonds) {
    const Vec3 p = l.at(b.a), q = l.at(b.b);
    // The crack's line in the (x, vertical) plane: from + t (cos a, -sin a), 0 <= t <= length.
    const double dx = std::cos(a), dv = -std::sin(a);
    const double px = p[0] - from[0], pv = p[up] - from[up], qx = q[0] - from[0], qv = q[up] - from[up];
    const double side_p = dx * pv - dv * px, side_q = dx * qv - dv * qx;  // signed distances to the line
    if ((side_p > 0.0) == (side_q > 0.0)) continue;
    const double w = side_p / (side_p - side_q);
    const double t = (px + w * (qx - px)) * dx + (pv + w * (qv - pv)) * dv;
    if (t >= 0.0 && t <= length) b.alive = false;
  }
}

FrettingDamage measure(const Lattice& l, std::int64_t platelet_bonds = 3) {
  return measure_damage(l.dimension, l.sites, l.bonds, 0.0, 2.0 * kSpacing * 0.5, platelet_bonds);
}

TEST(FrettingDamage, VerticalCrackHasItsDepthLengthAndAngleExactly) {
  Lattice l = make_lattice(2, 20, 12);
  auto column = [](const Vec3& x, int i) { return std::fabs(x[0] - i * kSpacing) < 1e-12 * kSpacing; };
  // The bonds between columns 9 and 10 in the top 5 rows: midpoints at x = 9.5 s, y = 0 ... -4 s.
  for (DamageBond& b : l.bonds)
    if (column(l.at(b.a), 9) && column(l.at(b.b), 10) && l.at(b.a)[1] > -4.5 * kSpacing) b.alive = false;
  const FrettingDamage joined = measure(l);
  ASSERT_EQ(joined.cracks.size(), 1u);  // the midpoints one spacing apart: one crack
  const CrackFigures& c = joined.cracks[0];
  EXPECT_EQ(c.bonds, 5u);
  EXPECT_NEAR(c.depth, 4.0 * kSpacing, 1e-12 * kSpacing);  // the deepest midpoint, row 4
  EXPECT_NEAR(c.length, 4.0 * kSpacing, 1e-9 * kSpacing);  // midpoints from y = 0 to -4 s
  EXPECT_NEAR(c.angle, 90.0, 1e-6);
  EXPECT_LT(c.bend, 1e-6);
  EXPECT_EQ(joined.platelets, 0u);  // nothing is cut out
  EXPECT_EQ(joined.wear_volume, 0.0);
  // Two bonds a spacing apart are no crack (kMinCrackBonds = 3).
  Lattice pair = make_lattice(2, 20, 12);
  for (DamageBond& b : pair.bonds)
    if (column(pair.at(b.a), 9) && column(pair.at(b.b), 10) && pair.at(b.a)[1] > -1.5 * kSpacing) b.alive = false;
  EXPECT_EQ(measure(pair).cracks.size(), 0u);
}

TEST(FrettingDamage, InclinedCrackHasItsAngleAndLengthIn2DAnd3D) {
  for (const double angle : {30.0, 60.0}) {
    const double length = 20.0 * kSpacing;
    Lattice flat = make_lattice(2, 50, 30);
    cut(flat, Vec3{10.3 * kSpacing, 0.0, 0.0}, angle, length);
    const FrettingDamage d = measure(flat);
    ASSERT_GE(d.cracks.size(), 1u) << angle;
    const CrackFigures& c = d.cracks[0];
    // The broken bonds' midpoints lie within half a spacing of the cut: the fit's angle within 1.5 degrees, its
    // extent within a spacing of the cut's length, the deepest midpoint within a spacing of its end.
    EXPECT_NEAR(c.angle, angle, 1.5) << angle;
    EXPECT_NEAR(c.length, length, kSpacing) << angle;
    EXPECT_NEAR(c.depth, length * std::sin(angle * kPi / 180.0), kSpacing) << angle;
    EXPECT_LT(c.bend, 3.0) << angle;
    Lattice block = make_lattice(3, 30, 6, 16);
    cut(block, Vec3{5.3 * kSpacing, 0.0, 0.0}, angle, 12.0 * kSpacing);
    const FrettingDamage d3 = measure(block);
    std::printf(
        "cut at %.0f deg: 2D %zu bonds, angle %.3f, length %.4g s (cut 20), depth %.4g s (cut %.4g), bend %.3f; "
        "3D angle %.3f, bend %.3f\n",
        angle, c.bonds, c.angle, c.length / kSpacing, c.depth / kSpacing, 20.0 * std::sin(angle * kPi / 180.0), c.bend,
        d3.cracks.empty() ? 0.0 : d3.cracks[0].angle, d3.cracks.empty() ? 0.0 : d3.cracks[0].bend);
    ASSERT_EQ(d3.cracks.size(), 1u) << angle;  // one plane across the block's 6 columns along y
    EXPECT_NEAR(d3.cracks[0].angle, angle, 1.5) << angle;
    EXPECT_LT(d3.cracks[0].bend, 3.0) << angle;
  }
}

TEST(FrettingDamage, BentCrackHasTheAngleBetweenItsHalves) {
  // 12 spacings down at 20 degrees, then 12 more at 70: the halves' fits differ by 50 degrees.
  Lattice l = make_lattice(2, 60, 30);
  const double a = 20.0 * kPi / 180.0, leg = 12.0 * kSpacing;
  const Vec3 start{10.3 * kSpacing, 0.0, 0.0};
  cut(l, start, 20.0, leg);
  cut(l, Vec3{start[0] + leg * std::cos(a), -leg * std::sin(a), 0.0}, 70.0, leg);
  const FrettingDamage d = measure(l);
  ASSERT_GE(d.cracks.size(), 1u);
  std::printf("bent cut 20 -> 70 deg: bend %.3f, angle %.3f\n", d.cracks[0].bend, d.cracks[0].angle);
  EXPECT_NEAR(d.cracks[0].bend, 50.0, 6.0);
  EXPECT_GT(d.cracks[0].angle, 20.0);
  EXPECT_LT(d.cracks[0].angle, 70.0);
}

// A 4 x 2 block at the surface of a lattice with diagonal bonds, cut out all round: one platelet of 8 particles,
// detached (wear); left with two bonds holding it, a platelet for k = 3 but not for k = 2, and no wear.
TEST(FrettingDamage, DetachedAndBarelyHeldPlatelets) {
  Lattice l = make_lattice(2, 20, 10, 1, true);
  auto inside = [&](std::int64_t gid) {
    const Vec3 x = l.at(gid);
    return x[0] > 7.5 * kSpacing && x[0] < 11.5 * kSpacing && x[1] > -1.5 * kSpacing;
  };
  std::size_t around = 0;
  for (DamageBond& b : l.bonds)
    if (inside(b.a) != inside(b.b)) b.alive = false, ++around;
  ASSERT_EQ(around, 5u + 5u + 10u);  // each side's 5 (2 straight, 3 diagonal), the bottom's 10 more
  const FrettingDamage detached = measure(l);
  EXPECT_EQ(detached.platelets, 1u);
  EXPECT_EQ(detached.platelet_particles.size(), 8u);
  EXPECT_NEAR(detached.platelet_volume, 8.0 * std::pow(kSpacing, 3), 1e-30);
  EXPECT_NEAR(detached.wear_volume, 8.0 * std::pow(kSpacing, 3), 1e-30);
  EXPECT_EQ(detached.detached_particles.size(), 8u);
  ASSERT_GE(detached.cracks.size(), 1u);  // the cut, one crack round the block
  EXPECT_EQ(detached.cracks[0].bonds, 20u);
  // The straight bonds under columns 9 and 10 stay: their ends keep their broken diagonals.
  for (DamageBond& b : l.bonds)
    if ((b.a == l.id(9, 1) && b.b == l.id(9, 2)) || (b.a == l.id(10, 1) && b.b == l.id(10, 2))) b.alive = true;
  const FrettingDamage held = measure(l, 3);
  EXPECT_EQ(held.platelets, 1u);
  EXPECT_EQ(held.platelet_particles.size(), 8u);
  EXPECT_EQ(held.wear_volume, 0.0);
  EXPECT_EQ(measure(l, 2).platelets, 0u);
  // A subsurface island cut out (rows 5-6) is wear but not a platelet: its top is below the surface layer.
  Lattice deep = make_lattice(2, 20, 10, 1, true);
  for (DamageBond& b : deep.bonds) {
    auto in = [&](std::int64_t gid) {
      const Vec3 x = deep.at(gid);
      return x[0] > 7.5 * kSpacing && x[0] < 11.5 * kSpacing && x[1] < -4.5 * kSpacing && x[1] > -6.5 * kSpacing;
    };
    if (in(b.a) != in(b.b)) b.alive = false;
  }
  const FrettingDamage island = measure(deep);
  EXPECT_EQ(island.platelets, 0u);
  EXPECT_NEAR(island.wear_volume, 8.0 * std::pow(kSpacing, 3), 1e-30);
}

// An anchored site (a live bond out of the damage region) makes its piece the flat even when it is not the
// largest: a region cut in two by a vertical crack, the smaller part anchored, leaves the larger one as wear.
TEST(FrettingDamage, AnchoredPieceIsTheFlat) {
  Lattice l = make_lattice(2, 10, 4);
  for (DamageBond& b : l.bonds)
    if (l.at(b.a)[0] < 2.5 * kSpacing && l.at(b.b)[0] > 2.5 * kSpacing) b.alive = false;
  l.sites[static_cast<std::size_t>(l.id(0, 3))].anchored = true;
  const FrettingDamage d = measure(l);
  EXPECT_EQ(d.detached_particles.size(), 7u * 4u);
  EXPECT_EQ(d.platelets, 1u);  // the detached part reaches the surface
}

TEST(FrettingDamage, PrincipalAxesOfALine) {
  std::vector<Vec3> points;
  for (int k = 0; k < 5; ++k) points.push_back(Vec3{1.0 + 3.0 * k, 2.0 + 4.0 * k, 0.0});
  const PrincipalAxes a = principal_axes(2, points);
  EXPECT_NEAR(a.extent, 20.0, 1e-12);
  EXPECT_NEAR(std::fabs(a.major[0]), 0.6, 1e-12);
  EXPECT_NEAR(std::fabs(a.minor[0]), 0.8, 1e-12);
}

// [fretting] platelet_bonds and damage_region: read, defaulted, and a region outside the body refused naming the
// key.
TEST(FrettingDamage, DamageKeysAreReadAndARegionOutsideTheBodyIsRefused) {
  using namespace testing;
  auto scene = [](const std::string& keys) {
    return "dimension = 2\n" + material_table("flat", "1000.0", "1.0e9", "0.25") +
           lattice_table("triangular", "0.001") + box_geometry("-0.01, 0.0", "0.01, 0.005") +
           "[contacts]\nmodel = \"linear\"\nfriction = 0.5\n[indenters.pad]\nshape = \"disc\"\nradius = 0.5\n"
           "center = [0.0, 0.51]\n[fretting]\nindenter = \"pad\"\namplitude = 1.0e-6\nfrequency = 1.0e3\ncycles = "
           "1\n" +
           keys + auto_steps(10) + no_snapshots();
  };
  const Scene plain = read_scene_text(scene(""), "flat");
  EXPECT_EQ(plain.fretting->platelet_bonds, 3);
  EXPECT_FALSE(plain.fretting->damage_region.has_value());
  const Scene keyed = read_scene_text(
      scene("platelet_bonds = 5\ndamage_region = { type = \"box\", min = [-0.005, 0.002], max = [0.005, 0.01] }\n"),
      "flat");
  EXPECT_EQ(keyed.fretting->platelet_bonds, 5);
  ASSERT_TRUE(keyed.fretting->damage_region.has_value());
  EXPECT_TRUE(keyed.fretting->damage_region->contains(Vec3{0.0, 0.004, 0.0}));
  std::string message;
  try {
    read_scene_text(scene("damage_region = { type = \"box\", min = [0.02, 0.0], max = [0.03, 0.005] }\n"), "flat");
  } catch (const InputError& e) {
    message = e.what();
  }
  EXPECT_NE(message.find("key 'fretting.damage_region': expected a region that overlaps the body"), std::string::npos)
      << message;
  message.clear();
  try {
    read_scene_text(scene("platelet_bonds = 0\n"), "flat");
  } catch (const InputError& e) {
    message = e.what();
  }
  EXPECT_NE(message.find("key 'fretting.platelet_bonds'"), std::string::npos) << message;
}

}  // namespace
}  // namespace numfrac

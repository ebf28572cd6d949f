// A periodic body's per-particle arrays have one entry per particle slot, the image slots included: the
// partitioner copies them for every slot a rank holds (owned, ghost, image). An image carries its origin's
// particle strength factor.
#include <gtest/gtest.h>

#include <string>

#include "io/scene_reader.hpp"
#include "scene/builder.hpp"

using namespace numfrac;

TEST(PeriodicBody, ImageSlotsCarryTheirOriginsParticleStrengthFactor) {
  const Scene scene = read_scene_text(R"(
dimension = 2
[materials.ice]
density = 910.0
young = 1.0e9
poisson = 0.2
tensile_strength = 1.5e6
shear_strength = 1.5e6
strength_disorder = 0.5
[lattice]
type = "triangular"
spacing = 0.05
[geometry]
shape = { type = "box", min = [0.0, 0.0], max = [1.2, 0.606217782649107] }
periodic = ["x", "y"]
[fracture]
criterion = "particle"
[time]
dt = 1.0e-6
steps = 1
)",
                                      "periodic_cell.toml");
  const Body<2> body = build_body<2>(scene);
  ASSERT_GT(body.images.size(), 10u);
  ASSERT_EQ(body.particle_strength_factor.size(), body.particles.size());
  bool disordered = false;
  for (const PeriodicImage& image : body.images) {
    const auto slot = static_cast<std::size_t>(image.slot), origin = static_cast<std::size_t>(image.origin);
    EXPECT_GE(slot, body.particles.n_owned);
    EXPECT_EQ(body.particle_strength_factor[slot], body.particle_strength_factor[origin]);
    disordered = disordered || body.particle_strength_factor[origin] != 1.0;
  }
  EXPECT_TRUE(disordered);  // strength_disorder = 0.5: the factors differ from 1
}

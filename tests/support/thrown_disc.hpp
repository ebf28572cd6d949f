// A disc of brittle, disordered rock (2D triangular lattice) thrown down at a wall just below it: it hits the
// wall at once, contacts touch and bonds break. The checkpoint tests (tests/unit/test_checkpoint.cpp) throw a
// large one; the freezing tests (tests/validation/test_freezing.cpp, tests/mpi) a small one whose crushed pairs
// freeze into new bonds. Values are passed as the TOML text they are written with, so the scene reads back exactly.
#pragma once

#include <string>

namespace numfrac::testing {

struct ThrownDisc {
  std::string tensile_strength, shear_strength;  // Pa
  std::string spacing, radius;                   // m: the lattice's spacing, the disc's radius (centred at 0)
  std::string wall_y;                            // m: the wall's point [0, wall_y], normal +y
  std::string speed;                             // m/s, downwards
  std::string steps;
  std::string output;         // the [output] table's lines
  std::string material_more;  // lines after the material's (a [materials.rock.freezing] table)
};

inline std::string thrown_disc_scene(const ThrownDisc& d) {
  return "dimension = 2\n[materials.rock]\ndensity = 2600.0\nyoung = 2.0e10\npoisson = 0.2\ntensile_strength = " +
         d.tensile_strength + "\nshear_strength = " + d.shear_strength + "\nstrength_disorder = 0.3\n" +
         d.material_more + "[lattice]\ntype = \"triangular\"\nspacing = " + d.spacing +
         "\nthickness = 0.01\n[geometry]\nshape = { type = \"disc\", center = [0.0, 0.0], radius = " + d.radius +
         " }\n[fracture]\nseed = 1\n[contacts]\nmodel = \"linear\"\nrestitution = 0.5\nfriction = 0.3\n"
         "[walls.target]\npoint = [0.0, " +
         d.wall_y +
         "]\nnormal = [0.0, 1.0]\n[groups.thrown]\nregion = { type = \"disc\", center = [0.0, 0.0], radius = 1.0 "
         "}\ninitial_velocity = [0.0, -" +
         d.speed + "]\n[time]\ndt = \"auto\"\nsafety = 0.5\nsteps = " + d.steps + "\n[output]\n" + d.output;
}

// About 140 particles thrown at 40 m/s: by step 200 of 300 contacts touch and bonds keep breaking.
inline std::string checkpoint_disc_scene() {
  return thrown_disc_scene(
      {"5.0e6", "1.5e7", "0.08", "0.5", "-0.545", "40.0", "300", "snapshot_every = 50\ndiagnostics_every = 10\n", ""});
}

// About 230 particles thrown at 10 m/s that freeze at a distance (rate 2e5 1/s): the crushed pairs freeze into new
// bonds (629 set-up bonds, thousands made by step 1000).
inline std::string freezing_disc_scene(const std::string& steps = "2000") {
  return thrown_disc_scene({"2.0e6", "6.0e6", "0.01", "0.08", "-0.0852", "10.0", steps,
                            "snapshots = false\ndiagnostics_every = 50\n",
                            "[materials.rock.freezing]\nrate = 2.0e5\n"});
}

}  // namespace numfrac::testing

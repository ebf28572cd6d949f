// The TOML tables that the tests' small scenes share, as text: materials, lattices, box geometries, fixed
// groups, [time] and [output]. Each returns whole lines, every one ending in a newline. Numbers and arrays are
// passed as the TOML text they are written with, so that a scene reads back exactly as given, and the edits of
// test_bad_scenes.cpp (which find lines by their text) find them.
#pragma once

#include <cstdio>
#include <string>

namespace numfrac::testing {

// [materials.NAME]: density (kg/m^3), young (Pa) and poisson, then the lines in `more` (damping, strengths, ...).
// A TOML float with every digit of v (always with a '.' or an exponent, so that the reader never sees an
// integer).
inline std::string toml_number(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  std::string s = buf;
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

inline std::string material_table(const std::string& name, const std::string& density, const std::string& young,
                                  const std::string& poisson, const std::string& more = "") {
  return "[materials." + name + "]\ndensity = " + density + "\nyoung = " + young + "\npoisson = " + poisson + "\n" +
         more;
}

// The ice of the 2D scenes: 910 kg/m^3, E = 1 GPa and nu = 0.3 unless given.
inline std::string ice(const std::string& young = "1.0e9", const std::string& poisson = "0.3",
                       const std::string& more = "") {
  return material_table("ice", "910.0", young, poisson, more);
}

// The rock of the 3D scenes: 2500 kg/m^3, E = 3 GPa, nu = 0.2.
inline std::string rock(const std::string& more = "") { return material_table("rock", "2500.0", "3.0e9", "0.2", more); }

// [lattice] of the given type ("triangular", "fcc", "simple_cubic") and spacing (m).
inline std::string lattice_table(const std::string& type, const std::string& spacing) {
  return "[lattice]\ntype = \"" + type + "\"\nspacing = " + spacing + "\n";
}

// [geometry] whose shape is the box from `min` to `max` (the arrays' elements, e.g. "0.0, 0.0"), then the
// lines in `more` (a subtract array).
inline std::string box_geometry(const std::string& min, const std::string& max, const std::string& more = "") {
  return "[geometry]\nshape = { type = \"box\", min = [" + min + "], max = [" + max + "] }\n" + more;
}

// [groups.NAME]: the particles inside the box from `min` to `max`, fixed.
inline std::string fixed_group(const std::string& name, const std::string& min, const std::string& max) {
  return "[groups." + name + "]\nregion = { type = \"box\", min = [" + min + "], max = [" + max + "] }\nfixed = true\n";
}

// [time]: the automatic step, `steps` steps.
inline std::string auto_steps(int steps) { return "[time]\ndt = \"auto\"\nsteps = " + std::to_string(steps) + "\n"; }

// [output] without snapshot files.
inline std::string no_snapshots() { return "[output]\nsnapshots = false\n"; }

// A free 2D ice strip (triangular lattice, spacing 1 cm, no damping) cut by `slabs` thin slab groups across x,
// slab g (the lattice's column at x = g cm, even rows) loaded with the force slab_force(g), and a group `all`
// over the whole strip with the force [10, 20] N on top: many groups, and particles in two of them.
inline std::string force_slabs_scene(int slabs) {
  std::string s = "dimension = 2\n" + ice() + lattice_table("triangular", "0.01") +
                  "[geometry]\nshape = { type = " + "\"box\", min = [0.0, 0.0], max = [" +
                  std::to_string(0.01 * slabs - 0.005) + ", 0.05] }\n";
  for (int g = 0; g < slabs; ++g)
    s += "[groups.slab" + std::to_string(g) + "]\nregion = { type = \"box\", min = [" +
         std::to_string(0.01 * g - 0.002) + ", -1.0], max = [" + std::to_string(0.01 * g + 0.002) +
         ", 1.0] }\nforce = [" + std::to_string(1.0 + g) + ", " + std::to_string(-2.0 - 0.5 * g) + "]\n";
  return s + "[groups.all]\nregion = { type = \"box\", min = [-1.0, -1.0], max = [2.0, 1.0] }\nforce = [10.0, 20.0]\n" +
         auto_steps(1) + no_snapshots();
}
inline double slab_force(int g, int component) { return component == 0 ? 1.0 + g : -2.0 - 0.5 * g; }

}  // namespace numfrac::testing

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

}  // namespace numfrac::testing

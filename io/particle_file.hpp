// Particle sets on disk: import for [packing] file = "...", export of any built body (`numfrac packing`).
//
// CSV: '#' comment lines, then a header naming the columns, in any order: x, y, z (3D only), radius, and
// optionally material (a name from packing.materials, or its 0-based index there), the initial velocity vx, vy,
// vz (3D only; m/s), angular velocity wz (2D) or wx, wy, wz (3D; rad/s) and temperature (deg C, for a
// rheology's A(T): -273.15 < T <= 0). One particle a row (m).
// Bond CSV: header i,j; 0-based row numbers of the particle file.
// HDF5: datasets position (N x 3, z = 0 in 2D; N x 2 accepted in 2D), radius (N), optionally material (N,
// integer index into packing.materials), bonds (M x 2, row numbers), velocity (N x 3, or N x 2 in 2D; m/s) and
// angular_velocity (N x 3 in 3D, N in 2D; rad/s) and temperature (N; deg C, as the CSV column).
#pragma once

#include <string>
#include <vector>

#include "scene/packing.hpp"

namespace numfrac {

// Throws InputError naming the file, the line or dataset, and what was expected. `where` prefixes messages
// (the scene file and key that named the file).
ParticleSet read_particle_file(const std::string& path, int dimension, const std::vector<std::string>& material_names,
                               const std::string& where);
std::vector<std::array<std::int64_t, 2>> read_bond_file(const std::string& path, std::size_t particles,
                                                        const std::string& where);

// Writes path (.csv: particles, and the bonds to <stem>.bonds.csv beside it; .h5: one file) through a
// temporary name, so that the files are complete or absent. Returns the paths written.
std::vector<std::string> write_particle_file(const std::string& path, const ParticleSet& set,
                                             const std::vector<std::string>& material_names);

}  // namespace numfrac

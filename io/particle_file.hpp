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

#include <cstdint>
#include <functional>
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

// A particle file read through once (every row checked as read_particle_file checks it, with the same
// messages) without holding its rows: what the scene needs before the body is built. Positions are translated by
// `offset` before they are summarised, as the scene reader translates them.
struct ParticleFileScan {
  std::int64_t rows = 0;
  Vec3 lo{}, hi{};           // the positions' bounding box (m)
  double radius_max = 0.0;   // m
  double radius_sum = 0.0;   // summed in row order (the mean radius, bit for bit as over a read set)
  bool temperature = false;  // has a temperature column or dataset
  bool bonds = false;        // an HDF5 file holding a bonds dataset
};
ParticleFileScan scan_particle_file(const std::string& path, int dimension,
                                    const std::vector<std::string>& material_names, const std::string& where,
                                    const Vec3& offset);

// One of `parts` contiguous blocks of a particle file's rows, checked as read_particle_file checks them (the same
// messages, with the file's line or row numbers). CSV: the data lines whose first byte lies in this part of the
// bytes after the header (cut evenly by bytes, so no rank needs to find row boundaries it does not read); HDF5:
// rows [N part / parts, N (part + 1) / parts) read as hyperslabs. `before(lines, rows)` is given this block's
// count of lines and rows and returns how many lies before it (the caller's prefix sum over the parts); it is
// called exactly once, also when the block cannot be read (then with zeros, and the error is thrown after it),
// so that a collective prefix sum never waits for a part that failed. Positions are translated by `offset`.
struct ParticleBlock {
  ParticleSet set;
  std::int64_t first_row = 0;  // the file's row number of set's first particle
};
ParticleBlock read_particle_block(
    const std::string& path, int dimension, const std::vector<std::string>& material_names, const std::string& where,
    const Vec3& offset, int part, int parts,
    const std::function<std::pair<std::int64_t, std::int64_t>(std::int64_t, std::int64_t)>& before);

// Writes path (.csv: particles, and the bonds to <stem>.bonds.csv beside it; .h5: one file) through a
// temporary name, so that the files are complete or absent. Returns the paths written.
std::vector<std::string> write_particle_file(const std::string& path, const ParticleSet& set,
                                             const std::vector<std::string>& material_names);

}  // namespace numfrac

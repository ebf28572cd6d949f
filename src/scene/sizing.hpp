// The size of a scene's bodies, estimated before any is built, so that a scene too large for the machine is
// refused at once with its estimate (not after minutes of building and a failed allocation).
#pragma once

#include <string>

#include "scene/scene.hpp"

namespace numfrac {

struct SizeEstimate {
  double particles = 0.0;           // all bodies
  double bytes = 0.0;               // particles and their bonds, as the run holds them
  std::string key;                  // the key that sets the largest body's count (e.g. 'lattice.spacing')
  double bytes_per_particle = 0.0;  // with the bonds of a particle
};

// Lattices: the shape's volume (sampled on a grid, notches removed) over the volume per site; generated
// packings: the packing fraction (or the densest packing's) times the volume over the mean particle volume;
// imported sets: their rows. Bonds: half the lattice's (or a dense packing's) coordination per particle.
SizeEstimate estimate_scene_size(const Scene& scene);

// This machine's physical memory in bytes (0 where unknown).
double physical_memory_bytes();

// Throws InputError naming the key, the estimated particles and bytes, when one rank's share (the whole body
// unless `ranks` build parts of it) is above memory_bytes (default: this machine's physical memory).
void check_scene_size(const Scene& scene, int ranks = 1, double memory_bytes = physical_memory_bytes());

}  // namespace numfrac

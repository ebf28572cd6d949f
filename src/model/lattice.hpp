// Regular lattices numfrac packs particles on.
#pragma once

namespace numfrac {

// triangular: 2D close-packed (hexagonal) discs, 6 neighbours; fcc: 3D face-centred cubic, 12 neighbours;
// simple_cubic: 3D, 6 neighbours.
enum class LatticeType { triangular, fcc, simple_cubic };

}  // namespace numfrac

// Shear-beam bond law (NUMFRAC paper, section 1): a harmonic potential in bond stretch plus a harmonic
// potential in each node's rotation away from the bond axis and, in 3D, in the relative twist of the two
// nodes about the bond axis:
//   U = 1/2 k_n (r - L0)^2 + 1/2 k_bend (theta_i^2 + theta_j^2) + 1/2 k_twist phi^2.
// It is the co-rotational Beam with no coupling between the two nodes' rotations (k_bend_cross = 0).
#pragma once

#include "physics/beam.hpp"

namespace numfrac {

using ShearBeam = Beam;

}  // namespace numfrac

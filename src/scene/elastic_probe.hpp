// Static elastic probe of a built body: E and nu of a free block pulled by equal and opposite end forces,
// solved as a linear static problem by conjugate gradients on the linearised bond forces (K v by central
// differences of the bond kernel, as the Lanczos time-step bound does). Used by the measured calibration of
// random packings (docs/models/random-packing.md) and by the elasticity tests.
#pragma once

#include <cstddef>

#include "scene/builder.hpp"

namespace numfrac {

struct ElasticProbe {
  double young = 0.0;      // Pa: end force / section over the fitted axial strain
  double poisson = 0.0;    // minus the fitted lateral strain over the axial one (3D: mean of the two)
  int iterations = 0;      // CG iterations
  std::size_t fitted = 0;  // particles in the strain fit
};

// The body is pulled along x by +-force on the particles within `end_zone` of its lowest and highest centre
// (equal shares); `section` is the loaded cross-section (m^2, 2D: height x thickness). Strains are fitted
// to the particles in the middle half of the length, `margin` away from the lateral faces of the centres'
// bounding box. The body is not changed.
template <int D>
ElasticProbe probe_elasticity(const Body<D>& body, double force, double section, double end_zone, double margin,
                              double relative_residual = 1e-9);

}  // namespace numfrac

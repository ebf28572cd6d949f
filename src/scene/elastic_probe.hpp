// Static elastic probe of a built body: E and nu of a free block pulled by equal and opposite end forces,
// solved as a linear static problem by conjugate gradients on the linearised bond forces (K v by central
// differences of the bond kernel, as the Lanczos time-step bound does). Used by the measured calibration of
// random packings (docs/models/random-packing.md) and by the elasticity tests.
#pragma once

#include <array>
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

// A periodic body's stress under an imposed homogeneous strain (docs/models/periodic.md): the cell is deformed
// by F = I + strain (strain row-major D x D), every particle placed affinely, x -> F x, and then every particle's
// translation and rotation relaxed with the cell held (Newton steps, each solved by conjugate gradients on the
// linearised bond forces, the uniform translations projected out) until the largest force and torque / radius
// is below `tolerance` times the largest bond force. Returns the cell's mean stress, -(1/V) sum r (x) f_j over
// the bonds (V: the deformed cell's volume; 2D: its area times `thickness`). The body is not changed.
template <int D>
struct PeriodicStress {
  std::array<double, D * D> stress{};  // Pa, row-major
  int newton_steps = 0, iterations = 0;
  // The largest remaining force (torque / radius) over the largest bond force. Its floor is round-off: about
  // 1e-16 of the cell's size over the bonds' stretch (1e-11 for a cell 6 spacings wide at a strain of 1e-4).
  double residual = 0.0;
};
template <int D>
PeriodicStress<D> periodic_stress(const Body<D>& body, const std::array<double, D * D>& strain, double thickness,
                                  double tolerance = 1e-10);

}  // namespace numfrac

// Drag of water (and air) on a particle (docs/models/drag.md): F = -A (1/2 rho C_d |v| + lambda) v.
#pragma once

#include "model/vec.hpp"

namespace numfrac {

struct DragLaw {
  double density = 0.0;      // kg/m^3 of the fluid
  double coefficient = 0.0;  // C_d, 1
  double linear = 0.0;       // lambda, kg/(m^2 s)

  // N: the drag on a cross-section `area` (m^2) moving at v (m/s) through the fluid at rest.
  template <int D>
  Vec<D> force(double area, const Vec<D>& v) const {
    return (-area * (0.5 * density * coefficient * norm(v) + linear)) * v;
  }
};

}  // namespace numfrac

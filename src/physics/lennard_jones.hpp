// Lennard-Jones bond: a softening central potential, so no explicit fracture criterion is needed (the
// attraction fades continuously with distance; NUMFRAC paper, section 1). Written with its minimum at the
// bond's rest length L0 and shifted so that U(L0) = 0:
//   U(r) = epsilon [ (L0/r)^12 - 2 (L0/r)^6 + 1 ],   U''(L0) = 72 epsilon / L0^2.
// It carries no moments: torques are zero and node rotations are free.
#pragma once

#include "model/bonds.hpp"
#include "physics/beam.hpp"

namespace numfrac {

struct LennardJones {
  double epsilon = 0.0;  // well depth, J

  BondStiffness stiffness(double rest_length) const {
    BondStiffness s;
    s.axial = 72.0 * epsilon / (rest_length * rest_length);
    return s;
  }

  template <int D, class Orient>
  BondResult<D> evaluate(const Vec<D>& xi, const Vec<D>& xj, const Orient&, const Orient&, const BondFrame<D>&,
                         double rest_length) const {
    BondResult<D> out;
    const Vec<D> d = xj - xi;
    const double r = norm(d);
    const double s6 = std::pow(rest_length / r, 6);
    // dU/dr = 12 epsilon (s6 - s6^2) / r
    const double dU_dr = 12.0 * epsilon * (s6 - s6 * s6) / r;
    out.force_j = (-dU_dr / r) * d;
    out.energy = epsilon * (s6 * s6 - 2.0 * s6 + 1.0);
    out.stretch = r - rest_length;
    return out;
  }
};

// A Lennard-Jones bond with the stretch stiffness k_n of `stiffness` at rest length L0: epsilon = k_n L0^2 / 72
// (per-bond parameters are stored as a Beam; only k_n is read).
inline LennardJones lennard_jones_of(const Beam& stiffness, double rest_length) {
  return LennardJones{stiffness.k_n * rest_length * rest_length / 72.0};
}

}  // namespace numfrac

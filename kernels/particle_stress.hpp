// Particle-averaged stress: the virial of a particle's bonds, S_a = -(1/V_a) sum over its bonds of
// 1/2 r_ij (x) f_j (r_ij = x_j - x_i, f_j the bond's force on end j; each bond gives half to each end), so a
// stretched bond gives tension (positive). V_a = m_a / density x volume_factor: on lattices the volume per
// site (factor 1); in random packings the particle's own volume over the packing fraction (factor 1/phi), its
// share of the space (2D: times the plate thickness, as the forces are).
#pragma once

#include <cstddef>
#include <vector>

#include "kernels/bond_forces.hpp"
#include "physics/fracture.hpp"

namespace numfrac {

template <int D>
void particle_stress(const Particles<D>& p, const Bonds<D>& b, const BondAdjacency& adj, const BondWork<D>& work,
                     const std::vector<double>& density_of_material, std::vector<StressTensor<D>>& out,
                     double volume_factor = 1.0) {
  out.resize(p.n_owned);
#pragma omp parallel for schedule(static)
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    StressTensor<D> s{};
    for (std::size_t e = adj.offset[a]; e < adj.offset[a + 1]; ++e) {
      const auto k = static_cast<std::size_t>(adj.bond[e]);
      if (!b.alive[k]) continue;
      const Vec<D> r = p.position[b.j[k]] - p.position[b.i[k]];
      const Vec<D>& f = work.load[k].force_j;
      for (int row = 0; row < D; ++row)
        for (int col = 0; col < D; ++col) s[row * D + col] -= 0.5 * r[row] * f[col];
    }
    const double volume = p.mass[a] / density_of_material[p.material[a]] * volume_factor;
    for (double& c : s) c /= volume;
    out[a] = s;
  }
}

}  // namespace numfrac

#include "run/parts/plasticity.hpp"

#include <algorithm>

namespace numfrac {

template <int D>
Plasticity<D>::Plasticity(const Scene& scene, const Body<D>& body) {
  for (const MaterialSpec& m : scene.materials) {
    Yield y;
    if (m.plasticity) {
      const PlasticitySpec& s = *m.plasticity;
      y.on = true;
      enabled_ = true;
      y.tensile_fibre = BondStrength{s.yield_tensile, s.yield_shear};
      y.compressive_fibre = BondStrength{s.yield_compressive, s.yield_shear};
    }
    yield_of_material_.push_back(y);
  }
  (void)body;
}

template <int D>
double Plasticity<D>::yield_measure(const Body<D>& body, std::size_t k, const BondLoad<D>& load) const {
  const Particles<D>& p = body.particles;
  const Bonds<D>& b = body.bonds;
  const auto i = static_cast<std::size_t>(b.i[k]), j = static_cast<std::size_t>(b.j[k]);
  // The bond's yield is that of its end with the lower global id (the same end on every rank), as its rheology.
  const Yield& y = yield_of_material_[p.material[p.global_id[i] < p.global_id[j] ? i : j]];
  if (!y.on) return 0.0;
  const Vec<D> d = p.position[j] - p.position[i];
  const Vec<D> e = (1.0 / norm(d)) * d;
  const StressSection& section = body.section_of(k);
  // The fracture criterion's stresses: sigma = N/A + |M_bend| c/I at the tensile fibre, tau.
  const BondStress tensile = bond_stress(load, e, section);
  // The opposite fibre, compression positive: -N/A + |M_bend| c/I = sigma - 2 N/A.
  const double axial = per_area(-dot(load.force_j, e), section);
  const BondStress compressive{tensile.normal - 2.0 * axial, tensile.shear};
  // A disordered material's bond strength factor scales its yield strengths too.
  const double factor = b.strength_factor.empty() ? 1.0 : b.strength_factor[k];
  return std::max(failure_measure(tensile, y.tensile_fibre, factor),
                  failure_measure(compressive, y.compressive_fibre, factor));
}

template <int D>
void Plasticity<D>::find_yielding_bonds(const Body<D>& body, const BondPass<D>& pass, const Melting<D>& melting) {
  const Bonds<D>& b = body.bonds;
  yields_now_.assign(b.size(), 0);
#pragma omp parallel for schedule(static)
  for (std::size_t k = 0; k < b.size(); ++k) {
    if (!b.alive[k] || melting.melts_now(k)) continue;
    if (yield_measure(body, k, pass.load(body, k)) >= 1.0) yields_now_[k] = 1;
  }
  for (std::size_t k = 0; k < b.size(); ++k)
    if (yields_now_[k]) reforming_.pick(body, pass, k);
}

template <int D>
void Plasticity<D>::reform_yielded(Body<D>& body) {
  yields_ += reforming_.reform(body);
}

template <int D>
void Plasticity<D>::book_pending(const Body<D>& body, double dt) {
  reforming_.book_pending(body, dt, plastic_work_);
}

template class Plasticity<2>;
template class Plasticity<3>;

}  // namespace numfrac

// Plasticity<D>: bonds that yield ([materials.NAME.plasticity], docs/models/plasticity.md). A live bond whose
// stresses at x_n reach the yield ellipse, the elliptical criterion of physics/fracture.hpp with yield strengths
// (sigma+/sigma_y)^2 + (tau/tau_y)^2 >= 1 (and its compressive fibre against sigma_yc), re-forms stress-free at
// the geometry of x_n after the step (BondReforming, as a melted bond freezes) instead of breaking; the fracture
// strengths still break bonds for good, and a bond that both breaks and yields in a step breaks. The energy a
// re-formed bond releases goes to the ledger's plastic_work.
#pragma once

#include <cstdint>
#include <vector>

#include "physics/body.hpp"
#include "physics/fracture.hpp"
#include "run/parts/bond_pass.hpp"
#include "run/parts/bond_reform.hpp"
#include "run/parts/melting.hpp"
#include "scene/scene.hpp"

namespace numfrac {

template <int D>
class Plasticity {
 public:
  Plasticity(const Scene& scene, const Body<D>& body);

  // Whether any material yields: the step runs this part only then.
  bool enabled() const { return enabled_; }

  // After the bond pass (and Melting's draw, whose bonds re-form once, as melted): picks the bonds at or beyond
  // their yield ellipse at x_n, with their new rest state at x_n.
  void find_yielding_bonds(const Body<D>& body, const BondPass<D>& pass, const Melting<D>& melting);
  // After the step (and the breaks): the picked bonds that are still alive re-form at their new rest state.
  void reform_yielded(Body<D>& body);
  // Books the energy the re-formed bonds released; needs both ends' v(t + dt/2) (fresh ghosts).
  void book_pending(const Body<D>& body, double dt);

  // The yield measure of bond k with loads `load` at the current positions: the larger of the tensile fibre's
  // (sigma+/sigma_y)^2 + (tau/tau_y)^2 and the compressive fibre's (sigma_c+/sigma_yc)^2 + (tau/tau_y)^2,
  // sigma_c = -N/A + |M_bend| c/I; >= 1 yields. 0 where the bond's material has no plasticity.
  double yield_measure(const Body<D>& body, std::size_t k, const BondLoad<D>& load) const;

  double plastic_work() const { return plastic_work_; }  // J, on this rank (bonds counted at end i)
  std::int64_t yields() const { return yields_; }        // on this rank, bonds counted at end i
  // Checkpoints: this rank's running sums restored.
  void set_totals(double plastic_work, std::int64_t yields) {
    plastic_work_ = plastic_work;
    yields_ = yields;
  }

 private:
  struct Yield {
    bool on = false;
    BondStrength tensile_fibre;      // sigma_y, tau_y
    BondStrength compressive_fibre;  // sigma_yc, tau_y
  };

  bool enabled_ = false;
  std::vector<Yield> yield_of_material_;
  std::vector<std::uint8_t> yields_now_;  // per bond, this step
  BondReforming<D> reforming_;
  double plastic_work_ = 0.0;
  std::int64_t yields_ = 0;
};

}  // namespace numfrac

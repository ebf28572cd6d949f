// Melting<D>: melting and freezing of bonds ([materials.NAME.rheology], docs/models/melting-freezing.md). Each
// live bond melts in a step with probability P = 1 - exp(-lambda dt), lambda = c A(T) E (2 E U / V)^((n-1)/2)
// (for n = 3 the NUMFRAC paper's 2 A (U / a^2) E^2), drawn by Philox from (seed, the ends' global ids, step);
// a melted bond freezes at once, stress-free at the geometry of the step it melted in (new rest length and
// reference frames), so it relaxes its elastic strain and nothing else changes. Its energy goes to the
// ledger's melted_energy, booked like a broken bond's. With refreeze_rate lambda_f a melted bond stays broken
// (Body::bond_melted) and refreezes in a step with probability 1 - exp(-lambda_f dt), stress-free at that step's
// geometry: the bonds reach a balance, a live fraction of lambda_f / (lambda_f + lambda) for a rate lambda.
#pragma once

#include <cstdint>
#include <vector>

#include "physics/body.hpp"
#include "run/parts/bond_pass.hpp"
#include "run/parts/bond_reform.hpp"
#include "run/parts/halo.hpp"
#include "scene/scene.hpp"

namespace numfrac {

// The measured lattice factor c of a lattice (docs/models/melting-freezing.md); 0 where none is measured.
double measured_lattice_factor(LatticeType type);

// Ice's rate factor A(T) (Pa^-3 s^-1) at temperature_celsius: Cuffey & Paterson (2010), eq. 3.35 with
// A* = 3.5e-25 Pa^-3 s^-1 at T* = -10 deg C and Q = 60 kJ/mol below -10 deg C, 115 kJ/mol above.
double ice_rate_factor(double temperature_celsius);

template <int D>
class Melting {
 public:
  // Sizes body.bond_melted where a rheology refreezes at a rate.
  Melting(const Scene& scene, Body<D>& body);

  // Whether any material has a rheology: the step runs this part only then.
  bool enabled() const { return enabled_; }

  // After the bond pass (the state x_n it evaluated): draws which bonds melt and records each one's loads,
  // energy and its new rest state at x_n; with refreeze_rate also which melted bonds refreeze, at x_n.
  void find_melting_bonds(const Body<D>& body, const BondPass<D>& pass, std::int64_t step, double dt);
  // After the step: the picked bonds that are still alive take their new rest state (they freeze), or with
  // refreeze_rate break and wait; the picked melted bonds refreeze.
  void melt_and_freeze(Body<D>& body);
  // Books the energy the melted bonds released; needs both ends' v(t + dt/2) (fresh ghosts), as
  // Fracture::book_pending_breaks.
  void book_pending_melts(const Body<D>& body, double dt);

  // Whether bond k melts after this step (picked by the last find_melting_bonds).
  bool melts_now(std::size_t k) const { return k < melts_now_.size() && melts_now_[k]; }

  // The melting rate lambda (1/s) of bond k at elastic energy U (J).
  double rate(const Body<D>& body, std::size_t k, double energy) const;

  double melted_energy() const { return melted_energy_; }  // J, on this rank (bonds counted at end i)
  std::int64_t melts() const { return melts_; }            // on this rank, bonds counted at end i
  // On this rank, bonds counted at end i, since the Simulation was made (not in checkpoints: a diagnostic).
  std::int64_t refreezes() const { return refreezes_; }
  // Whether a material's melted bonds wait to refreeze (refreeze_rate).
  bool refreezes_at_a_rate() const { return refreeze_at_rate_; }
  // Checkpoints: this rank's running sums restored.
  void set_totals(double melted_energy, std::int64_t melts) {
    melted_energy_ = melted_energy;
    melts_ = melts;
  }

 private:
  struct Law {
    bool on = false;
    double rate_factor = 0.0;  // A x A_scale, Pa^-n s^-1 (constant temperature or given A)
    double exponent = 3.0;
    double young = 0.0;  // Pa
    double lattice_factor = 1.0;
    bool arrhenius = false;       // A from the particles' temperatures
    bool from_particles = false;  // ... read from the particle file (Body::bond_temperature)
    double rate_scale = 1.0;
    double temperature = 0.0, temperature_gradient = 0.0, temperature_height = 0.0;
    std::uint64_t seed = 1;
    double refreeze_rate = 0.0;  // 1/s; 0: a melted bond freezes at once
  };
  // A melted bond that refreezes after this step: its rest state at x_n.
  struct Refreezing {
    std::size_t bond;
    double rest_length;
    BondFrame<D> frame;
  };
  double temperature_of(const Law& law, const Vec<D>& initial_position) const;

  bool enabled_ = false;
  bool refreeze_at_rate_ = false;
  double thickness_ = 1.0;  // 2D: the plate's thickness, m
  std::vector<Law> law_of_material_;
  std::vector<std::uint8_t> melts_now_;  // per bond, this step
  BondReforming<D> reforming_;           // the melted bonds' new rest states, then their energies
  double melted_energy_ = 0.0;
  std::int64_t melts_ = 0;
  std::vector<Refreezing> refreezing_;
  std::int64_t refreezes_ = 0;
};

}  // namespace numfrac

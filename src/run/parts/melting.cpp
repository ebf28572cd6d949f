#include "run/parts/melting.hpp"

#include <Random123/philox.h>
#include <Random123/uniform.hpp>

#include <algorithm>
#include <cmath>

#include "physics/beam.hpp"

namespace numfrac {
namespace {

constexpr std::uint64_t kMeltingStream = 0x6d656c74696e67ULL;   // "melting": apart from other Philox users
constexpr std::uint64_t kRefreezeStream = 0x7265667265657aULL;  // "refreez": a melted bond's refreezing

// Uniform in (0, 1], from the bond's two end ids (lower first) and the step only: every rank that holds the
// bond, and any thread, draws the same number.
double melting_draw(std::uint64_t seed, std::int64_t gid_a, std::int64_t gid_b, std::int64_t step,
                    std::uint64_t stream = kMeltingStream) {
  const auto lo = static_cast<std::uint64_t>(std::min(gid_a, gid_b));
  const auto hi = static_cast<std::uint64_t>(std::max(gid_a, gid_b));
  r123::Philox4x64 philox;
  const r123::Philox4x64::ctr_type counter = {{lo, hi, static_cast<std::uint64_t>(step), stream}};
  const r123::Philox4x64::key_type key = {{seed, 0}};
  return r123::u01<double>(philox(counter, key)[0]);
}

}  // namespace

double measured_lattice_factor(LatticeType type) {
  // c such that a simple-shear creep test of the lattice gives D = A tau^n (docs/models/melting-freezing.md,
  // measured by tests/validation/test_melting.cpp's Glen tests).
  switch (type) {
    case LatticeType::triangular: return 0.55;
    case LatticeType::fcc: return 1.6;
    case LatticeType::simple_cubic: return 0.0;
  }
  return 0.0;
}

double ice_rate_factor(double temperature_celsius) {
  constexpr double kGas = 8.314;             // J/(mol K)
  constexpr double kReference = 263.15;      // K, T* = -10 deg C
  constexpr double kAtReference = 3.5e-25;   // Pa^-3 s^-1, A*
  constexpr double kColdActivation = 6.0e4;  // J/mol, T < T*
  constexpr double kWarmActivation = 1.15e5;
  const double t = temperature_celsius + 273.15;
  const double q = t < kReference ? kColdActivation : kWarmActivation;
  return kAtReference * std::exp(-q / kGas * (1.0 / t - 1.0 / kReference));
}

template <int D>
Melting<D>::Melting(const Scene& scene, Body<D>& body) {
  thickness_ = D == 2 ? scene.lattice.thickness : 1.0;
  const double measured = scene.packing ? 0.0 : measured_lattice_factor(scene.lattice.type);
  for (const MaterialSpec& m : scene.materials) {
    Law law;
    if (m.rheology) {
      const RheologySpec& h = *m.rheology;
      law.on = true;
      enabled_ = true;
      law.exponent = h.exponent;
      law.young = m.young;
      law.rate_scale = h.rate_scale;
      law.seed = h.seed;
      if (h.refreeze_rate) {
        law.refreeze_rate = *h.refreeze_rate;
        refreeze_at_rate_ = true;
      }
      law.arrhenius = !h.rate_factor;
      if (h.rate_factor) law.rate_factor = *h.rate_factor * h.rate_scale;
      else if (h.temperature_from_particles) {
        law.from_particles = true;
        if (body.bond_temperature.size() != body.bonds.size())
          throw InputError(scene.file + ": key 'materials." + m.name +
                           ".rheology.temperature': \"particles\" found no temperature for the body's bonds (" +
                           std::to_string(body.bond_temperature.size()) + " of " + std::to_string(body.bonds.size()) +
                           "); the particle file needs a temperature column");
      } else {
        law.temperature = *h.temperature;
        law.temperature_gradient = h.temperature_gradient;
        law.temperature_height = h.temperature_height;
        if (law.temperature_gradient == 0.0) {
          law.rate_factor = ice_rate_factor(law.temperature) * h.rate_scale;
          law.arrhenius = false;
        }
      }
      if (h.lattice_factor) law.lattice_factor = *h.lattice_factor;
      else if (measured > 0.0) law.lattice_factor = measured;
      else
        throw InputError(
            scene.file + ": key 'materials." + m.name +
            ".rheology.lattice_factor': missing; no lattice factor is measured for this body (" +
            (scene.packing ? std::string("a random packing or particle file") : std::string("a simple cubic lattice")) +
            "): give lattice_factor (1 is the NUMFRAC paper's estimate; "
            "docs/models/melting-freezing.md says how to measure it)");
    }
    law_of_material_.push_back(law);
  }
  if (refreeze_at_rate_ && body.bond_melted.size() != body.bonds.size()) body.bond_melted.assign(body.bonds.size(), 0);
}

template <int D>
double Melting<D>::temperature_of(const Law& law, const Vec<D>& initial_position) const {
  return law.temperature + law.temperature_gradient * (initial_position[D - 1] - law.temperature_height);
}

template <int D>
double Melting<D>::rate(const Body<D>& body, std::size_t k, double energy) const {
  const Particles<D>& p = body.particles;
  const Bonds<D>& b = body.bonds;
  const auto i = static_cast<std::size_t>(b.i[k]), j = static_cast<std::size_t>(b.j[k]);
  // The bond's rheology is that of its end with the lower global id (the same end on every rank).
  const std::size_t first = p.global_id[i] < p.global_id[j] ? i : j;
  const Law& law = law_of_material_[p.material[first]];
  if (!law.on || !(energy > 0.0)) return 0.0;
  double rate_factor = law.rate_factor;
  if (law.from_particles) {
    rate_factor = ice_rate_factor(body.bond_temperature[k]) * law.rate_scale;
  } else if (law.arrhenius) {
    // A bond takes the mean temperature of its ends.
    const double t = 0.5 * (temperature_of(law, p.initial_position[i]) + temperature_of(law, p.initial_position[j]));
    rate_factor = ice_rate_factor(std::min(t, 0.0)) * law.rate_scale;
  }
  // V: the bond's share of volume as the paper writes it, a^2 t in 2D and a^3 in 3D, a the bond's diameter.
  const double a = p.radius[i] + p.radius[j];
  const double volume = D == 2 ? a * a * thickness_ : a * a * a;
  // 2 E U / V: the square of the bond's equivalent stress (sigma^2 = 2 E u for an energy density u).
  const double stress2 = 2.0 * law.young * energy / volume;
  const double power = law.exponent == 3.0 ? stress2 : std::pow(stress2, 0.5 * (law.exponent - 1.0));
  return law.lattice_factor * rate_factor * law.young * power;
}

template <int D>
void Melting<D>::find_melting_bonds(const Body<D>& body, const BondPass<D>& pass, std::int64_t step, double dt) {
  const Particles<D>& p = body.particles;
  const Bonds<D>& b = body.bonds;
  const std::vector<double>& energy = pass.work().energy;
  melts_now_.assign(b.size(), 0);
  if (refreeze_at_rate_) {
    // A melted bond refreezes with probability 1 - exp(-lambda_f dt), whatever its ends' distance.
    for (std::size_t k = 0; k < b.size(); ++k) {
      if (b.alive[k] || !body.bond_melted[k]) continue;
      const std::size_t i = b.i[k], j = b.j[k];
      const Law& law = law_of_material_[p.material[p.global_id[i] < p.global_id[j] ? i : j]];
      if (melting_draw(law.seed, b.gid_i(p, k), b.gid_j(p, k), step, kRefreezeStream) <=
          -std::expm1(-law.refreeze_rate * dt))
        refreezing_.push_back({k, norm(p.position[j] - p.position[i]),
                               make_bond_frame(p.position[i], p.position[j], p.orientation[i], p.orientation[j])});
    }
  }
#pragma omp parallel for schedule(static)
  for (std::size_t k = 0; k < b.size(); ++k) {
    if (!b.alive[k]) continue;
    const double lambda = rate(body, k, energy[k]);
    if (lambda <= 0.0) continue;
    const double probability = -std::expm1(-lambda * dt);
    const std::size_t first = p.global_id[b.i[k]] < p.global_id[b.j[k]] ? b.i[k] : b.j[k];
    if (melting_draw(law_of_material_[p.material[first]].seed, b.gid_i(p, k), b.gid_j(p, k), step) <= probability)
      melts_now_[k] = 1;
  }
  for (std::size_t k = 0; k < b.size(); ++k)
    if (melts_now_[k]) reforming_.pick(body, pass, k);
}

template <int D>
void Melting<D>::melt_and_freeze(Body<D>& body) {
  if (!refreeze_at_rate_) {
    melts_ += reforming_.reform(body);
    return;
  }
  // The melted bonds picked at x_n refreeze stress-free there; nothing is booked (as for a bond made at a
  // distance: stress-free at x_n, it stores at x_n+1 what its own half-step work takes). Then this step's melts
  // break and wait.
  Bonds<D>& b = body.bonds;
  for (const Refreezing& r : refreezing_) {
    b.rest_length[r.bond] = r.rest_length;
    b.frame_index[r.bond] = b.share(r.frame);
    b.alive[r.bond] = 1;
    body.bond_melted[r.bond] = 0;
    if (books_bond_here(body, r.bond)) ++refreezes_;
  }
  refreezing_.clear();
  if (b.frames.size() > 2 * b.size() + 4096) b.compact_frames();
  melts_ += reforming_.melt_apart(body);
}

template <int D>
void Melting<D>::book_pending_melts(const Body<D>& body, double dt) {
  reforming_.book_pending(body, dt, melted_energy_);
}

template class Melting<2>;
template class Melting<3>;

}  // namespace numfrac

// Bond force kernel: the loop over bonds, for any law struct with evaluate(...). Each bond is evaluated
// once and its loads stored per bond; a second loop gathers them per particle over the CSR adjacency in
// partner-global-id order. No atomics, and the sums do not depend on the thread count.
//
// Two variants compute the same thing (docs/performance.md):
//   reference: Beam::evaluate / LennardJones::evaluate one bond at a time (every law, 2D and 3D);
//   lanes:     3D beams (shear beam, Euler-Bernoulli, Timoshenko), kLanes bonds per vector pass
//              (kernels/beam_lanes.hpp), with the fracture measure in the same pass; 2D beams, kLanes2D bonds
//              per pass (kernels/beam_lanes_2d.hpp), the reference's bits.
// tests/kernels/test_bond_kernels.cpp checks lanes against reference on random inputs.
#pragma once

#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <vector>

#include "kernels/beam_lanes.hpp"
#include "kernels/beam_lanes_2d.hpp"
#include "kernels/gather.hpp"
#include "kernels/reduce.hpp"
#include "model/bonds.hpp"
#include "model/particles.hpp"
#include "physics/bond_type.hpp"

namespace numfrac {

template <int D>
struct BondWork {
  std::vector<BondLoad<D>> load;  // per bond (zero for broken bonds)
  std::vector<double> energy;     // per bond, J
  std::vector<double> failure;    // per bond, the elliptical criterion's left-hand side (0: broken or
                                  // unbreakable); empty when the pass was asked for none

  void resize(std::size_t bonds, bool with_failure) {
    load.resize(bonds);
    energy.resize(bonds);
    if (with_failure) failure.resize(bonds);
    else failure.clear();
  }
};

enum class BondKernel { reference, lanes };

struct BondPassOptions {
  bool threaded = true;  // false: on the calling thread only (an OpenMP task's block; work is sized)
  bool failure = false;  // also compute the fracture measure per bond
  // Keep each bond's energy in work.energy. Only the streamed pass may leave it out (it then leaves
  // work.energy empty; bond_energy_sum gives the total on the steps that need it).
  bool energy = true;
  BondKernel kernel = BondKernel::lanes;  // lanes where the law has them, else reference
};

// How a pass evaluates a bond of `type`, the one choice every pass makes through this function
// (evaluate_bonds here, the listed passes of kernels/bond_listed.hpp: the streamed pass, bond_load_of and
// bond_energy_sum): the lanes for the beams when the pass asks for them, else the reference law. (The 2D
// listed passes evaluate by the reference law: the 2D lanes give its bits, so the choice does not show.)
template <int D>
bool evaluates_in_lanes(const BondType& type, const BondPassOptions& options) {
  return options.kernel == BondKernel::lanes && type.is_beam();
}

// Bonds are stored grouped by type; each range of one type is evaluated with that type's concrete law.
struct BondTypeRange {
  std::uint16_t type;
  std::size_t begin, end;
};

template <int D>
std::vector<BondTypeRange> bond_type_ranges(const Bonds<D>& b) {
  std::vector<BondTypeRange> ranges;
  for (std::size_t k = 0; k < b.size(); ++k) {
    if (ranges.empty() || ranges.back().type != b.type[k]) {
      for (const BondTypeRange& r : ranges)
        if (r.type == b.type[k]) throw std::logic_error("bonds are not grouped by type");
      ranges.push_back({b.type[k], k, k});
    }
    ranges.back().end = k + 1;
  }
  return ranges;
}

namespace detail {

template <int D>
void store_result(const BondResult<D>& r, std::size_t k, BondWork<D>& work) {
  work.load[k] = {r.force_j, r.torque_i, r.torque_j};
  work.energy[k] = r.energy;
}

// The failure measure of live bond k from its loads (fracture.hpp).
template <int D>
double failure_of(const Particles<D>& p, const Bonds<D>& b, const BondLawTable& laws, std::uint16_t type, std::size_t k,
                  const BondLoad<D>& load) {
  const BondStrength& strength = laws.strength_of(type, k);
  if (!strength.breakable()) return 0.0;
  const Vec<D> d = p.position[b.j[k]] - p.position[b.i[k]];
  const BondStress stress = bond_stress(load, (1.0 / norm(d)) * d, laws.section_of(type, k));
  return failure_measure(stress, strength, b.strength_factor.empty() ? 1.0 : b.strength_factor[k]);
}

template <int D, class LawOf>
void reference_one(const Particles<D>& p, const Bonds<D>& b, const BondLawTable& laws, std::uint16_t type,
                   const LawOf& law_of, std::size_t k, BondWork<D>& work, bool failure) {
  if (!b.alive[k]) {
    work.load[k] = BondLoad<D>{};
    work.energy[k] = 0.0;
    if (failure) work.failure[k] = 0.0;
    return;
  }
  const auto i = b.i[k], j = b.j[k];
  store_result(law_of(k).evaluate(p.position[i], p.position[j], p.orientation[i], p.orientation[j], b.frame_of(k),
                                  b.rest_length[k]),
               k, work);
  if (failure) work.failure[k] = failure_of(p, b, laws, type, k, work.load[k]);
}

// Calls f(law_of) with the law of each bond of a range of `type`: one law for the range, or the bond's own.
template <class F>
void with_range_law(const BondLawTable& laws, std::uint16_t type, const std::vector<double>& rest_length, F&& f) {
  const BondType& t = laws.types[type];
  if (laws.per_bond_law.empty())
    t.with_law([&](const auto& law) { f([&law](std::size_t) -> const auto& { return law; }); });
  else if (t.is_beam()) f([&laws](std::size_t k) -> const Beam& { return laws.per_bond_law[k]; });
  else f([&laws, &rest_length](std::size_t k) { return lennard_jones_of(laws.per_bond_law[k], rest_length[k]); });
}

inline void set_law_lane(BeamLanes& lanes, int l, const Beam& law) {
  lanes.k_n[l] = law.k_n;
  lanes.k_bend[l] = law.k_bend;
  lanes.k_twist[l] = law.k_twist;
  lanes.k_bend_cross[l] = law.k_bend_cross;
}

inline void set_failure_lane(BeamLanes& lanes, int l, const StressSection& s, const BondStrength& strength,
                             double factor) {
  lanes.inv_area[l] = 1.0 / s.area;
  lanes.bend_modulus[l] = s.inertia > 0.0 ? s.fiber / s.inertia : 0.0;
  lanes.twist_modulus[l] = s.torsion > 0.0 ? s.fiber / s.torsion : 0.0;
  lanes.inv_tensile[l] = 1.0 / (factor * strength.tensile);
  lanes.inv_shear[l] = 1.0 / (factor * strength.shear);
  lanes.tensile_strength[l] = strength.tensile;
  lanes.shear_strength[l] = strength.shear;
}

// The arrays the lanes read (no per-bond outputs: lanes_range adds its own; the listed passes take the results from the
// lanes).
inline BeamBondArrays beam_arrays_of(const Particles<3>& p, const Bonds<3>& b, const BondLawTable& laws, bool failure) {
  return {p.position.data(),
          p.orientation.data(),
          b.i.data(),
          b.j.data(),
          b.frames.data(),
          b.frame_index.data(),
          b.rest_length.data(),
          b.alive.data(),
          laws.per_bond_law.empty() ? nullptr : laws.per_bond_law.data(),
          failure && !b.strength_factor.empty() ? b.strength_factor.data() : nullptr,
          nullptr,
          nullptr,
          nullptr};
}

// Chunks a thread takes at a time in the threaded bond pass: 512 bonds, some microseconds of work, so that
// taking them costs little, while a thread slowed by another process on its core takes fewer of them instead
// of holding up the pass (a static halving waits for the slower half). A chunk's results are its bonds' own,
// so the bits do not depend on which thread takes it.
inline constexpr int kLanesChunksPerTake = 64;

// Runs chunk(c, lanes) for every chunk c, over the threads (taken kLanesChunksPerTake at a time) or on this
// one: each thread keeps its own lanes, set up once by shared_lanes with what every chunk of the range shares.
template <class Lanes, class Shared, class Chunk>
void for_each_lanes_chunk(std::size_t chunks, bool threaded, Shared&& shared_lanes, Chunk&& chunk) {
  if (threaded) {
#pragma omp parallel
    {
      Lanes lanes;
      shared_lanes(lanes);
#pragma omp for schedule(dynamic, kLanesChunksPerTake)
      for (std::size_t c = 0; c < chunks; ++c) chunk(c, lanes);
    }
  } else {
    Lanes lanes;
    shared_lanes(lanes);
    for (std::size_t c = 0; c < chunks; ++c) chunk(c, lanes);
  }
}

// 3D beams, kLanes bonds per pass; lanes outside the small-angle series fall back to the reference law.
// Parameters the range shares (one law, one section and strength) are set once, not per bond.
inline void lanes_range(const Particles<3>& p, const Bonds<3>& b, const BondLawTable& laws, std::uint16_t type,
                        std::size_t begin, std::size_t end, BondWork<3>& work, bool failure, bool threaded) {
  const std::size_t chunks = (end - begin + kLanes - 1) / kLanes;
  const bool per_bond_law = !laws.per_bond_law.empty();
  // Per-bond sections or strengths set the failure lanes bond by bond; a per-bond strength factor alone is
  // applied in the gather (BeamBondArrays::strength_factor).
  const bool per_bond_failure = failure && (!laws.per_bond_section.empty() || !laws.per_bond_strength.empty());
  const Beam& type_law = laws.types[type].beam;
  auto shared_lanes = [&](BeamLanes& lanes) {
    for (int l = 0; l < kLanes; ++l) {
      set_law_lane(lanes, l, type_law);
      if (failure) set_failure_lane(lanes, l, laws.types[type].stress_section, laws.types[type].strength, 1.0);
      else set_failure_lane(lanes, l, StressSection{1.0, 0.0, 0.0, 0.0}, BondStrength{}, 1.0);
    }
  };
  BeamBondArrays arrays = beam_arrays_of(p, b, laws, failure);
  arrays.load = work.load.data();
  arrays.energy = work.energy.data();
  arrays.failure = failure ? work.failure.data() : nullptr;
  auto chunk = [&](std::size_t c, BeamLanes& lanes) {
    const std::size_t first = begin + c * kLanes;
    if (per_bond_failure)
      for (int l = 0; l < kLanes; ++l) {
        const std::size_t k = first + l < end ? first + l : first;
        set_failure_lane(lanes, l, laws.section_of(type, k), laws.strength_of(type, k), 1.0);
      }
    // Broken bonds come back zero; unbreakable ones have zero inverse strengths, so measure 0.
    unsigned fallback = evaluate_beam_chunk(arrays, first, end, lanes);
    while (fallback) {
      const int l = __builtin_ctz(fallback);
      fallback &= fallback - 1;
      const std::size_t k = first + l;
      const Beam& law = per_bond_law ? laws.per_bond_law[k] : type_law;
      reference_one(
          p, b, laws, type, [&law](std::size_t) -> const Beam& { return law; }, k, work, failure);
    }
  };
  for_each_lanes_chunk<BeamLanes>(chunks, threaded, shared_lanes, chunk);
}

// The 2D lanes' failure lanes for one section and strength (the reference's StressSection and BondStrength
// as they are: the lanes divide as the reference does).
inline void set_failure_lane_2d(BeamLanes2D& lanes, int l, const StressSection& s, const BondStrength& strength) {
  lanes.area[l] = s.area;
  lanes.inertia[l] = s.inertia;
  lanes.torsion[l] = s.torsion;
  lanes.fiber[l] = s.fiber;
  lanes.tensile[l] = strength.tensile;
  lanes.shear[l] = strength.shear;
  lanes.breakable[l] = strength.breakable() ? 1 : 0;
  lanes.factor[l] = 1.0;
}

// 2D beams, kLanes2D bonds per pass; every bond is the lanes' (no range to fall back from).
inline void lanes_range_2d(const Particles<2>& p, const Bonds<2>& b, const BondLawTable& laws, std::uint16_t type,
                           std::size_t begin, std::size_t end, BondWork<2>& work, bool failure, bool threaded) {
  const std::size_t chunks = (end - begin + kLanes2D - 1) / kLanes2D;
  const bool per_bond_failure = failure && (!laws.per_bond_section.empty() || !laws.per_bond_strength.empty());
  const BondType& t = laws.types[type];
  auto shared_lanes = [&](BeamLanes2D& lanes) {
    for (int l = 0; l < kLanes2D; ++l) {
      lanes.k_n[l] = t.beam.k_n;
      lanes.k_bend[l] = t.beam.k_bend;
      lanes.k_bend_cross[l] = t.beam.k_bend_cross;
      set_failure_lane_2d(lanes, l, t.stress_section, t.strength);
    }
  };
  const BeamBondArrays2D arrays{p.position.data(),
                                p.orientation.data(),
                                b.i.data(),
                                b.j.data(),
                                b.frames.data(),
                                b.frame_index.data(),
                                b.rest_length.data(),
                                b.alive.data(),
                                laws.per_bond_law.empty() ? nullptr : laws.per_bond_law.data(),
                                failure && !b.strength_factor.empty() ? b.strength_factor.data() : nullptr,
                                work.load.data(),
                                work.energy.data(),
                                failure ? work.failure.data() : nullptr};
  auto chunk = [&](std::size_t c, BeamLanes2D& lanes) {
    const std::size_t first = begin + c * kLanes2D;
    if (per_bond_failure)
      for (int l = 0; l < kLanes2D; ++l) {
        const std::size_t k = first + l < end ? first + l : first;
        set_failure_lane_2d(lanes, l, laws.section_of(type, k), laws.strength_of(type, k));
      }
    evaluate_beam_chunk_2d(arrays, first, end, lanes);
  };
  for_each_lanes_chunk<BeamLanes2D>(chunks, threaded, shared_lanes, chunk);
}

}  // namespace detail

// Evaluates the bonds of `ranges` into work (broken bonds get zero loads).
template <int D>
void evaluate_bonds(const Particles<D>& p, const Bonds<D>& b, const BondLawTable& laws,
                    const std::vector<BondTypeRange>& ranges, BondWork<D>& work, const BondPassOptions& options = {}) {
  if (options.threaded) work.resize(b.size(), options.failure);
  if (work.load.size() < b.size() || (options.failure && work.failure.size() < b.size()))
    throw std::logic_error("evaluate_bonds: a task's block needs its work sized (BondWork::resize) beforehand");
  for (const BondTypeRange& r : ranges) {
    if constexpr (D == 3) {
      if (evaluates_in_lanes<D>(laws.types[r.type], options)) {
        detail::lanes_range(p, b, laws, r.type, r.begin, r.end, work, options.failure, options.threaded);
        continue;
      }
    } else {
      if (evaluates_in_lanes<D>(laws.types[r.type], options)) {
        detail::lanes_range_2d(p, b, laws, r.type, r.begin, r.end, work, options.failure, options.threaded);
        continue;
      }
    }
    detail::with_range_law(laws, r.type, b.rest_length, [&](const auto& law_of) {
      if (options.threaded) {
#pragma omp parallel for schedule(static)
        for (std::size_t k = r.begin; k < r.end; ++k)
          detail::reference_one(p, b, laws, r.type, law_of, k, work, options.failure);
      } else {
        for (std::size_t k = r.begin; k < r.end; ++k)
          detail::reference_one(p, b, laws, r.type, law_of, k, work, options.failure);
      }
    });
  }
}

// force[a] and torque[a] = sum of a's bond loads, for the particles [0, n_particles).
template <int D>
void gather_bond_forces(Particles<D>& p, const BondAdjacency& adj, const BondWork<D>& work, std::size_t n_particles) {
  gather_pair_loads<D>(adj.offset, adj.bond, adj.is_end_j, work.load, n_particles, p.force, p.torque);
}

template <int D>
double total_bond_energy(const BondWork<D>& work) {
  return deterministic_sum<1>(work.energy.size(),
                              [&](std::size_t k, std::array<double, 1>& acc) { acc[0] += work.energy[k]; })[0];
}

}  // namespace numfrac

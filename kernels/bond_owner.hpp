// Owner-computes bond pass ([bonding] loads = "recomputed"): each owned particle evaluates every one of its
// bonds itself and sums the loads on itself in its adjacency order (partner global id), so no per-bond
// loads are kept (BondLoad: 72 bytes per bond in 3D, about 425 bytes per particle of an FCC solid). Every
// bond is therefore evaluated at both ends: about twice the arithmetic of evaluate_bonds +
// gather_bond_forces, whose sums it reproduces bit for bit (a bond's lanes result does not depend on its
// lane or on the bonds beside it, and the sums run in the same order). The failure measure is still stored
// per bond, and the energy unless options.energy is false, each written once, by the bond's first owned end
// (i, or j where i is a ghost).
//
// Two variants, as for evaluate_bonds: the lanes (3D beams, kLanes adjacency entries per vector pass, which
// may belong to several particles) and the reference law one entry at a time (every law, 2D and 3D).
// tests/kernels/test_bond_kernels.cpp checks both against evaluate_bonds + gather_bond_forces.
#pragma once

#include <algorithm>
#include <cstddef>
#include <stdexcept>
#include <type_traits>
#include <vector>

#include "kernels/bond_forces.hpp"

namespace numfrac {

namespace detail {

// The particle whose entry s is the one that writes bond k's energy and failure measure.
inline bool writes_bond(const BondAdjacency& adj, std::size_t s, std::int32_t end_i, std::size_t n_owned) {
  return adj.is_end_j[s] == 0 || static_cast<std::size_t>(end_i) >= n_owned;
}

// What a pass without per-bond loads keeps: the failure measure (options.failure) and the energy
// (options.energy), one entry per bond.
template <int D>
void size_work_without_loads(BondWork<D>& work, std::size_t bonds, const BondPassOptions& options) {
  work.load.clear();
  if (options.energy) work.energy.resize(bonds);
  else work.energy.clear();
  if (options.failure) work.failure.resize(bonds);
  else work.failure.clear();
}

// Bond k's energy and measure, by the one entry that writes them.
template <int D>
void write_bond_results(BondWork<D>& work, std::size_t k, double energy, double measure, bool failure) {
  if (!work.energy.empty()) work.energy[k] = energy;
  if (failure) work.failure[k] = measure;
}

template <int D>
struct LoadSum {
  Vec<D> force{};
  AngularVector<D> torque{};
  // gather_pair_loads' arithmetic, in its order.
  void add(bool is_end_j, const Vec<D>& force_j, const AngularVector<D>& torque_i, const AngularVector<D>& torque_j) {
    if (is_end_j) {
      force += force_j;
      torque += torque_j;
    } else {
      force -= force_j;
      torque += torque_i;
    }
  }
};

// Bond k by the reference law, with its failure measure when wanted: evaluate_bonds' reference_one.
template <int D>
BondResult<D> reference_result(const Particles<D>& p, const Bonds<D>& b, const BondLawTable& laws, std::size_t k,
                               bool failure, double& measure) {
  measure = 0.0;
  BondResult<D> r{};
  if (!b.alive[k]) return r;
  const std::uint16_t type = b.type[k];
  const auto i = b.i[k], j = b.j[k];
  with_range_law(laws, type, b.rest_length, [&](const auto& law_of) {
    r = law_of(k).evaluate(p.position[i], p.position[j], p.orientation[i], p.orientation[j], b.frame_of(k), b.rest_length[k]);
  });
  if (failure) measure = failure_of(p, b, laws, type, k, BondLoad<D>{r.force_j, r.torque_i, r.torque_j});
  return r;
}

template <int D>
void owner_reference_block(Particles<D>& p, const Bonds<D>& b, const BondAdjacency& adj, const BondLawTable& laws,
                           std::size_t a0, std::size_t a1, std::size_t n_owned, BondWork<D>& work, bool failure) {
  for (std::size_t a = a0; a < a1; ++a) {
    LoadSum<D> sum;
    for (std::size_t s = adj.offset[a]; s < adj.offset[a + 1]; ++s) {
      const auto k = static_cast<std::size_t>(adj.bond[s]);
      const bool writes = writes_bond(adj, s, b.i[k], n_owned);
      double measure = 0.0;
      const BondResult<D> r = reference_result(p, b, laws, k, failure && writes, measure);
      sum.add(adj.is_end_j[s] != 0, r.force_j, r.torque_i, r.torque_j);
      if (writes) write_bond_results(work, k, r.energy, measure, failure);
    }
    p.force[a] = sum.force;
    p.torque[a] = sum.torque;
  }
}

// What the lanes pass needs to know of the bonds' laws.
struct OwnerLanesPlan {
  bool single_law = false;      // one beam type and no per-bond law: the k_* lanes are set once
  bool single_failure = false;  // one type and no per-bond section or strength: failure lanes once (a per-bond
                                // strength factor is applied in the gather, BeamBondArrays::strength_factor)
  std::uint16_t type = 0;       // the type when single_law
};

// The lanes plan of a pass over the bond-type ranges `ranges`.
inline OwnerLanesPlan lanes_plan_of(const std::vector<BondTypeRange>& ranges, const BondLawTable& laws) {
  OwnerLanesPlan plan;
  plan.single_law = ranges.size() == 1 && laws.per_bond_law.empty();
  plan.single_failure = ranges.size() == 1 && laws.per_bond_section.empty() && laws.per_bond_strength.empty();
  plan.type = ranges.empty() ? 0 : ranges.front().type;
  return plan;
}

// Whether a pass runs the lanes: 3D, some beam type, and the lanes kernel asked for.
template <int D>
bool pass_runs_lanes(const std::vector<BondTypeRange>& ranges, const BondLawTable& laws, const BondPassOptions& options) {
  bool lanes = false;
  if constexpr (D == 3) {
    for (const BondTypeRange& r : ranges) lanes = lanes || laws.types[r.type].is_beam();
    lanes = lanes && options.kernel == BondKernel::lanes;
  }
  return lanes;
}

template <class Lanes>
void set_lanes_of_type(Lanes& lanes, const BondLawTable& laws, std::uint16_t type, bool failure) {
  for (int l = 0; l < kLanes; ++l) {
    set_law_lane(lanes, l, laws.types[type].beam);
    if (failure) set_failure_lane(lanes, l, laws.types[type].stress_section, laws.types[type].strength, 1.0);
    else set_failure_lane(lanes, l, StressSection{1.0, 0.0, 0.0, 0.0}, BondStrength{}, 1.0);
  }
}

// The arrays the lanes read (no per-bond outputs: the callers take the results from the lanes).
inline BeamBondArrays beam_arrays_of(const Particles<3>& p, const Bonds<3>& b, const BondLawTable& laws, bool failure) {
  return {p.position.data(), p.orientation.data(), b.i.data(), b.j.data(), b.frames.data(), b.frame_index.data(),
          b.rest_length.data(), b.alive.data(), laws.per_bond_law.empty() ? nullptr : laws.per_bond_law.data(),
          failure && !b.strength_factor.empty() ? b.strength_factor.data() : nullptr, nullptr, nullptr, nullptr};
}

template <int D>
struct EvaluatedBond {
  BondLoad<D> load;
  double energy = 0.0, failure = 0.0;
};

// Evaluates bonds[0..n) into out[0..n) by the reference law.
template <int D>
void evaluate_listed_reference(const Particles<D>& p, const Bonds<D>& b, const BondLawTable& laws,
                               const std::size_t* bonds, std::size_t n, EvaluatedBond<D>* out, bool failure) {
  for (std::size_t m = 0; m < n; ++m) {
    const BondResult<D> r = reference_result(p, b, laws, bonds[m], failure, out[m].failure);
    out[m].load = {r.force_j, r.torque_i, r.torque_j};
    out[m].energy = r.energy;
  }
}

// Evaluates bonds[0..n) into out[0..n): the lanes (3D beams) or the reference law, as evaluate_bonds would.
template <class Lanes>
void evaluate_listed_lanes(const Particles<3>& p, const Bonds<3>& b, const BondLawTable& laws,
                           const OwnerLanesPlan& plan, const std::size_t* bonds, std::size_t n,
                           EvaluatedBond<3>* out, bool failure, Lanes& lanes) {
  const bool per_bond_law = !laws.per_bond_law.empty();
  const BeamBondArrays arrays = beam_arrays_of(p, b, laws, failure);
  alignas(64) std::size_t bond_of[kLanes];
  for (std::size_t first = 0; first < n; first += kLanes) {
    const int count = static_cast<int>(std::min<std::size_t>(kLanes, n - first));
    for (int l = 0; l < kLanes; ++l) bond_of[l] = bonds[first + static_cast<std::size_t>(std::min(l, count - 1))];
    for (int l = 0; l < kLanes; ++l) {
      const std::size_t k = bond_of[l];
      const std::uint16_t type = b.type[k];
      if (!plan.single_law && !per_bond_law) set_law_lane(lanes, l, laws.types[type].beam);
      if (failure && !plan.single_failure)
        set_failure_lane(lanes, l, laws.section_of(type, k), laws.strength_of(type, k), 1.0);
    }
    const unsigned outside = evaluate_beam_lanes(arrays, bond_of, lanes);
    for (int l = 0; l < count; ++l) {
      const std::size_t k = bond_of[l];
      EvaluatedBond<3>& e = out[first + static_cast<std::size_t>(l)];
      const bool live = b.alive[k] != 0;
      if (!laws.types[b.type[k]].is_beam() || (live && (outside >> l & 1u))) {
        const BondResult<3> r = reference_result(p, b, laws, k, failure, e.failure);
        e.load = {r.force_j, r.torque_i, r.torque_j};
        e.energy = r.energy;
        continue;
      }
      for (int c = 0; c < 3; ++c) {
        e.load.force_j[c] = live ? static_cast<double>(lanes.force_j[c][l]) : 0.0;
        e.load.torque_i[c] = live ? static_cast<double>(lanes.torque_i[c][l]) : 0.0;
        e.load.torque_j[c] = live ? static_cast<double>(lanes.torque_j[c][l]) : 0.0;
      }
      e.energy = live ? static_cast<double>(lanes.energy[l]) : 0.0;
      e.failure = live && failure ? static_cast<double>(lanes.failure[l]) : 0.0;
    }
  }
}

// The particles [a0, a1): their entries' bonds evaluated as one list, then summed per particle.
template <class Lanes>
void owner_lanes_block(Particles<3>& p, const Bonds<3>& b, const BondAdjacency& adj, const BondLawTable& laws,
                       const OwnerLanesPlan& plan, std::size_t a0, std::size_t a1, std::size_t n_owned,
                       BondWork<3>& work, bool failure, Lanes& lanes) {
  thread_local std::vector<std::size_t> listed;
  thread_local std::vector<EvaluatedBond<3>> evaluated;
  const std::size_t e0 = adj.offset[a0], e1 = adj.offset[a1];
  listed.assign(adj.bond.begin() + static_cast<std::ptrdiff_t>(e0), adj.bond.begin() + static_cast<std::ptrdiff_t>(e1));
  evaluated.resize(listed.size());
  evaluate_listed_lanes(p, b, laws, plan, listed.data(), listed.size(), evaluated.data(), failure, lanes);
  for (std::size_t a = a0; a < a1; ++a) {
    LoadSum<3> sum;
    for (std::size_t s = adj.offset[a]; s < adj.offset[a + 1]; ++s) {
      const std::size_t k = listed[s - e0];
      const EvaluatedBond<3>& e = evaluated[s - e0];
      sum.add(adj.is_end_j[s] != 0, e.load.force_j, e.load.torque_i, e.load.torque_j);
      if (writes_bond(adj, s, b.i[k], n_owned)) write_bond_results(work, k, e.energy, e.failure, failure);
    }
    p.force[a] = sum.force;
    p.torque[a] = sum.torque;
  }
}

}  // namespace detail

// Bond k's loads (and, with energy given, its energy) with the bits the pass of `options` gives them (zero
// for a broken bond): for the few bonds that break, whose loads the recomputed pass does not keep.
template <int D>
BondLoad<D> bond_load_of(const Particles<D>& p, const Bonds<D>& b, const BondLawTable& laws, std::size_t k,
                         const BondPassOptions& options, double* energy = nullptr) {
  if (energy) *energy = 0.0;
  if (!b.alive[k]) return {};
  if constexpr (D == 3) {
    if (options.kernel == BondKernel::lanes && laws.types[b.type[k]].is_beam()) {
      auto by_lanes = [&](auto* precision_tag, BondLoad<3>& load) {
        using Lanes = std::remove_pointer_t<decltype(precision_tag)>;
        Lanes lanes;
        detail::set_lanes_of_type(lanes, laws, b.type[k], false);
        const BeamBondArrays arrays = detail::beam_arrays_of(p, b, laws, false);
        alignas(64) std::size_t bond_of[kLanes];
        for (std::size_t& bond : bond_of) bond = k;
        if (evaluate_beam_lanes(arrays, bond_of, lanes) & 1u) return false;  // outside the series: reference
        for (int c = 0; c < 3; ++c) {
          load.force_j[c] = static_cast<double>(lanes.force_j[c][0]);
          load.torque_i[c] = static_cast<double>(lanes.torque_i[c][0]);
          load.torque_j[c] = static_cast<double>(lanes.torque_j[c][0]);
        }
        if (energy) *energy = static_cast<double>(lanes.energy[0]);
        return true;
      };
      BondLoad<3> load;
      const bool done = options.precision == BondPrecision::float32 ? by_lanes(static_cast<BeamLanesFloat*>(nullptr), load)
                                                                    : by_lanes(static_cast<BeamLanes*>(nullptr), load);
      if (done) return load;
    }
  }
  double measure = 0.0;
  const BondResult<D> r = detail::reference_result(p, b, laws, k, false, measure);
  if (energy) *energy = r.energy;
  return {r.force_j, r.torque_i, r.torque_j};
}

// The elastic energy of the bonds whose end i is owned, evaluated again at the current positions with the
// pass's arithmetic and summed as deterministic_sum sums a stored pass's work.energy (blocks of
// kReductionBlock bonds in bond order, each in index order, then the blocks in order): the same bits, with no
// per-bond energy kept. One bond evaluation per bond, on the steps that measure the ledger only.
template <int D>
double bond_energy_sum(const Particles<D>& p, const Bonds<D>& b, const BondLawTable& laws, std::size_t n_owned,
                       const BondPassOptions& options) {
  const std::size_t n = b.size();
  const std::size_t blocks = (n + kReductionBlock - 1) / kReductionBlock;
  std::vector<double> partial(blocks, 0.0);
  auto add_block = [&](std::size_t block, const std::size_t* listed, const detail::EvaluatedBond<D>* evaluated) {
    double acc = 0.0;
    const std::size_t first = block * kReductionBlock, count = std::min(n, first + kReductionBlock) - first;
    for (std::size_t m = 0; m < count; ++m)
      if (static_cast<std::size_t>(b.i[listed[m]]) < n_owned) acc += evaluated[m].energy;
    partial[block] = acc;
  };
  auto run = [&](auto evaluate) {
#pragma omp parallel
    {
      std::vector<std::size_t> listed(kReductionBlock);
      std::vector<detail::EvaluatedBond<D>> evaluated(kReductionBlock);
      auto evaluate_here = evaluate();
#pragma omp for schedule(static)
      for (std::size_t block = 0; block < blocks; ++block) {
        const std::size_t first = block * kReductionBlock, count = std::min(n, first + kReductionBlock) - first;
        for (std::size_t m = 0; m < count; ++m) listed[m] = first + m;
        evaluate_here(listed.data(), count, evaluated.data());
        add_block(block, listed.data(), evaluated.data());
      }
    }
  };
  auto reference = [&] {
    return [&](const std::size_t* bonds, std::size_t count, detail::EvaluatedBond<D>* out) {
      detail::evaluate_listed_reference(p, b, laws, bonds, count, out, false);
    };
  };
  bool lanes = false;
  if constexpr (D == 3) {
    for (std::size_t t = 0; t < laws.types.size(); ++t) lanes = lanes || laws.types[t].is_beam();
    lanes = lanes && options.kernel == BondKernel::lanes;
  }
  if (!lanes) {
    run(reference);
  } else if constexpr (D == 3) {
    const detail::OwnerLanesPlan plan;  // the law lanes set per bond: a measure step's pass, not worth a plan
    auto by_lanes = [&](auto* precision_tag) {
      using Lanes = std::remove_pointer_t<decltype(precision_tag)>;
      run([&] {
        Lanes lanes_here;
        detail::set_lanes_of_type(lanes_here, laws, 0, false);
        return [&, lanes_here](const std::size_t* bonds, std::size_t count, detail::EvaluatedBond<3>* out) mutable {
          detail::evaluate_listed_lanes(p, b, laws, plan, bonds, count, out, false, lanes_here);
        };
      });
    };
    if (options.precision == BondPrecision::float32) by_lanes(static_cast<BeamLanesFloat*>(nullptr));
    else by_lanes(static_cast<BeamLanes*>(nullptr));
  }
  double total = 0.0;
  for (const double block_sum : partial) total += block_sum;
  return total;
}

// force[a], torque[a] (overwritten) = the bond loads on each owned particle a < n_owned; work.energy and
// work.failure (when options.failure) per bond; work.load is left empty. Threaded over blocks of particles.
template <int D>
void evaluate_bond_forces_by_owner(Particles<D>& p, const Bonds<D>& b, const BondAdjacency& adj,
                                   const BondLawTable& laws, const std::vector<BondTypeRange>& ranges,
                                   std::size_t n_owned, BondWork<D>& work, const BondPassOptions& options = {}) {
  if (!options.threaded) throw std::logic_error("evaluate_bond_forces_by_owner runs threaded only");
  detail::size_work_without_loads(work, b.size(), options);
  // Blocks of particles, so that a lanes pass seldom straddles two threads' work.
  constexpr std::size_t kParticleBlock = 256;
  const std::size_t blocks = (n_owned + kParticleBlock - 1) / kParticleBlock;
  if (!detail::pass_runs_lanes<D>(ranges, laws, options)) {
#pragma omp parallel for schedule(static)
    for (std::size_t block = 0; block < blocks; ++block)
      detail::owner_reference_block(p, b, adj, laws, block * kParticleBlock,
                                    std::min(n_owned, (block + 1) * kParticleBlock), n_owned, work, options.failure);
    return;
  }
  if constexpr (D == 3) {
    const detail::OwnerLanesPlan plan = detail::lanes_plan_of(ranges, laws);
    auto run = [&](auto* precision_tag) {
      using Lanes = std::remove_pointer_t<decltype(precision_tag)>;
#pragma omp parallel
      {
        Lanes lanes_here;
        detail::set_lanes_of_type(lanes_here, laws, plan.type, options.failure);
#pragma omp for schedule(static)
        for (std::size_t block = 0; block < blocks; ++block)
          detail::owner_lanes_block(p, b, adj, laws, plan, block * kParticleBlock,
                                    std::min(n_owned, (block + 1) * kParticleBlock), n_owned, work, options.failure,
                                    lanes_here);
      }
    };
    if (options.precision == BondPrecision::float32) run(static_cast<BeamLanesFloat*>(nullptr));
    else run(static_cast<BeamLanes*>(nullptr));
  }
}

}  // namespace numfrac

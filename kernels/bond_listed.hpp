// Bonds evaluated from a list rather than range by range: the streamed pass (kernels/bond_stream.hpp) evaluates
// each segment's bonds as one list, bond_load_of evaluates one bond again, bond_energy_sum every bond once more
// on the steps that measure the ledger. All three go through one BondListEvaluator, which evaluates each bond
// as evaluate_bonds would (evaluates_in_lanes, kernels/bond_forces.hpp, decides for both): in the lanes (3D
// beams, kLanes listed bonds per vector pass, of any types) or by the reference law one bond at a time (every
// law, 2D and 3D). So a bond's results are the same bits by either route (a bond's lanes result does not
// depend on its lane or on the bonds beside it).
#pragma once

#include <algorithm>
#include <cstddef>
#include <stdexcept>
#include <type_traits>
#include <vector>

#include "kernels/bond_forces.hpp"

namespace numfrac {

namespace detail {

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
    r = law_of(k).evaluate(p.position[i], p.position[j], p.orientation[i], p.orientation[j], b.frame_of(k),
                           b.rest_length[k]);
  });
  if (failure) measure = failure_of(p, b, laws, type, k, BondLoad<D>{r.force_j, r.torque_i, r.torque_j});
  return r;
}

// What the lanes pass needs to know of the bonds' laws.
struct ListedLanesPlan {
  bool single_law = false;      // one beam type and no per-bond law: the k_* lanes are set once
  bool single_failure = false;  // one type and no per-bond section or strength: failure lanes once (a per-bond
                                // strength factor is applied in the gather, BeamBondArrays::strength_factor)
  std::uint16_t type = 0;       // the type when single_law
};

// The lanes plan of a pass over the bond-type ranges `ranges`.
inline ListedLanesPlan lanes_plan_of(const std::vector<BondTypeRange>& ranges, const BondLawTable& laws) {
  ListedLanesPlan plan;
  plan.single_law = ranges.size() == 1 && laws.per_bond_law.empty();
  plan.single_failure = ranges.size() == 1 && laws.per_bond_section.empty() && laws.per_bond_strength.empty();
  plan.type = ranges.empty() ? 0 : ranges.front().type;
  return plan;
}

inline void set_lanes_of_type(BeamLanes& lanes, const BondLawTable& laws, std::uint16_t type, bool failure) {
  for (int l = 0; l < kLanes; ++l) {
    set_law_lane(lanes, l, laws.types[type].beam);
    if (failure) set_failure_lane(lanes, l, laws.types[type].stress_section, laws.types[type].strength, 1.0);
    else set_failure_lane(lanes, l, StressSection{1.0, 0.0, 0.0, 0.0}, BondStrength{}, 1.0);
  }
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

// Evaluates bonds[0..n) into out[0..n), each as evaluate_bonds would: the lanes where evaluates_in_lanes
// says so (kLanes listed bonds per vector pass), else the reference law.
inline void evaluate_listed_lanes(const Particles<3>& p, const Bonds<3>& b, const BondLawTable& laws,
                                  const BondPassOptions& options, const ListedLanesPlan& plan, const std::size_t* bonds,
                                  std::size_t n, EvaluatedBond<3>* out, BeamLanes& lanes) {
  const bool failure = options.failure;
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
      if (!evaluates_in_lanes<3>(laws.types[b.type[k]], options) || (live && (outside >> l & 1u))) {
        const BondResult<3> r = reference_result(p, b, laws, k, failure, e.failure);
        e.load = {r.force_j, r.torque_i, r.torque_j};
        e.energy = r.energy;
        continue;
      }
      for (int c = 0; c < 3; ++c) {
        e.load.force_j[c] = live ? lanes.force_j[c][l] : 0.0;
        e.load.torque_i[c] = live ? lanes.torque_i[c][l] : 0.0;
        e.load.torque_j[c] = live ? lanes.torque_j[c][l] : 0.0;
      }
      e.energy = live ? lanes.energy[l] : 0.0;
      e.failure = live && failure ? lanes.failure[l] : 0.0;
    }
  }
}

// Evaluates lists of bonds (any bonds of any types, repeats allowed), each as evaluate_bonds would: the
// streamed pass, bond_load_of and bond_energy_sum all evaluate through it, so the choice between the lanes
// and the reference law (evaluates_in_lanes) is made in one place. One per thread: it holds the lanes.
template <int D>
class BondListEvaluator {
 public:
  // options.failure: compute the failure measure too. plan: what the listed bonds' laws share.
  BondListEvaluator(const Particles<D>& p, const Bonds<D>& b, const BondLawTable& laws, const BondPassOptions& options,
                    const ListedLanesPlan& plan = {})
      : p_(p), b_(b), laws_(laws), options_(options), plan_(plan) {
    if constexpr (D == 3) {
      for (const BondType& t : laws.types) any_lanes_ = any_lanes_ || evaluates_in_lanes<D>(t, options);
      if (any_lanes_) set_lanes_of_type(lanes_, laws, plan.type, options.failure);
    }
  }

  void evaluate(const std::size_t* bonds, std::size_t n, EvaluatedBond<D>* out) {
    if constexpr (D == 3) {
      if (any_lanes_) {
        evaluate_listed_lanes(p_, b_, laws_, options_, plan_, bonds, n, out, lanes_);
        return;
      }
    }
    evaluate_listed_reference(p_, b_, laws_, bonds, n, out, options_.failure);
  }

 private:
  struct NoLanes {};
  const Particles<D>& p_;
  const Bonds<D>& b_;
  const BondLawTable& laws_;
  const BondPassOptions options_;
  const ListedLanesPlan plan_;
  bool any_lanes_ = false;  // some bond type evaluates in the lanes
  std::conditional_t<D == 3, BeamLanes, NoLanes> lanes_;
};

}  // namespace detail

// Bond k's loads (and, with energy given, its energy) with the bits the pass of `options` gives them (zero
// for a broken bond): for the few bonds that break, whose loads the streamed pass does not keep.
template <int D>
BondLoad<D> bond_load_of(const Particles<D>& p, const Bonds<D>& b, const BondLawTable& laws, std::size_t k,
                         const BondPassOptions& options, double* energy = nullptr) {
  if (energy) *energy = 0.0;
  if (!b.alive[k]) return {};
  BondPassOptions loads_only = options;
  loads_only.failure = false;
  detail::ListedLanesPlan plan;
  plan.type = b.type[k];
  detail::BondListEvaluator<D> evaluator(p, b, laws, loads_only, plan);
  detail::EvaluatedBond<D> e;
  evaluator.evaluate(&k, 1, &e);
  if (energy) *energy = e.energy;
  return e.load;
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
  BondPassOptions energy_only = options;
  energy_only.failure = false;
#pragma omp parallel
  {
    std::vector<std::size_t> listed(kReductionBlock);
    std::vector<detail::EvaluatedBond<D>> evaluated(kReductionBlock);
    // The law lanes set per bond: a measure step's pass, not worth a plan.
    detail::BondListEvaluator<D> evaluator(p, b, laws, energy_only);
#pragma omp for schedule(static)
    for (std::size_t block = 0; block < blocks; ++block) {
      const std::size_t first = block * kReductionBlock, count = std::min(n, first + kReductionBlock) - first;
      for (std::size_t m = 0; m < count; ++m) listed[m] = first + m;
      evaluator.evaluate(listed.data(), count, evaluated.data());
      add_block(block, listed.data(), evaluated.data());
    }
  }
  double total = 0.0;
  for (const double block_sum : partial) total += block_sum;
  return total;
}

}  // namespace numfrac

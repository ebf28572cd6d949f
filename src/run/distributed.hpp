// Set-up and gathers of a run on one or many MPI ranks (docs/parallel.md).
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "io/snapshot_writer.hpp"
#include "partition/communicator.hpp"
#include "partition/decomposition.hpp"
#include "run/simulation.hpp"

namespace numfrac {

template <int D>
struct DistributedSetup {
  std::unique_ptr<Simulation<D>> sim;
  StepBound bound;             // of the whole body (computed on rank 0, the same on every rank)
  PartitionResult partition;   // owner per particle (every rank holds it at set-up)
  double build_seconds = 0.0;  // the body (every rank builds the whole body: docs/parallel.md)
  double bound_seconds = 0.0;
  // The most particles this rank held at once while setting up: the whole body where every rank builds it,
  // else its block of a file's rows or its part with the layer around it (docs/parallel.md).
  std::int64_t setup_particles_held = 0;
};

// Lattice scenes on several ranks are cut by cells of this side (m) before any particle is built: cells of
// about 64 sites, at least 32 per rank, never thinner than the bonds' reach.
double census_cell_side(const Scene& scene, int ranks);

struct SetupOptions {
  bool with_lanczos = true;  // the Lanczos bound too (else the Gershgorin bounds only)
  // The distributed path (partitioned body, Domain with its ghost plans, the distributed step) even on one
  // rank, where it gives the same bits as the one-rank path (tested in tests/mpi): for testing it there.
  bool distributed = false;
};

// Builds the scene's body, its time-step bound (without the rotations-held Lanczos bound, which a run does not
// use) and, on several ranks or with options.distributed, the partition and this rank's part (the Simulation
// then has a domain()).
// The same on any rank count: every result of a run depends only on the scene.
template <int D>
DistributedSetup<D> set_up_simulation(const Scene& scene, const Communicator& comm, const SetupOptions& options = {});

// This rank's block of the whole body's snapshot, for a collective write: rows in global-id order, rank r
// holding rows [N r / R, N (r + 1) / R); the live bonds in the body's bond order, cut into blocks likewise.
// On one rank: the whole snapshot. A selection limits the columns and the particles (then the rows are the
// kept particles in global-id order, cut likewise).
// What [output] snapshot_fields and snapshot_region keep of this rank's particles (the region by initial
// position, as groups are): an empty selection (everything) without them.
template <int D>
SnapshotSelection snapshot_selection(const Scene& scene, const Particles<D>& p);

template <int D>
SnapshotData block_snapshot(const Simulation<D>& sim, const Communicator& comm,
                            const SnapshotSelection& selection = {});

// Rank 0: per particle in global-id order, position (D), velocity (D), orientation (1 or 4), angular velocity
// (1 or 3): the state the determinism contract compares bit for bit. Empty on the other ranks.
template <int D>
std::vector<double> gather_state(const Simulation<D>& sim, const Communicator& comm);

// Rank 0: the broken bonds as (gid_i, gid_j) pairs, sorted.
template <int D>
std::vector<std::int64_t> gather_broken_bonds(const Simulation<D>& sim, const Communicator& comm);

// The rebalancing rule of [parallel] (docs/parallel.md, "Rebalancing"). Every balance_every steps it measures
// the modelled imbalance I = max/mean over ranks of the summed particle costs, and extrapolates it to the next
// check by the largest rise per interval of the last 10 checks. It repartitions when that predicted imbalance
// exceeds the threshold and the predicted saving over the horizon, H * t_step * (1 - I_after / I) with t_step
// the measured seconds per step since the last check, H the steps left in the run (balance_every when not
// known) and I_after what the partitioner reaches (1.03, or the last repartition's result if worse), exceeds
// the measured cost of a repartition (the last one's wall time; before the first, 10 steps' time).
// Collective; does nothing on one rank unless the body is distributed, nor for a periodic body (which keeps
// its partition).
template <int D>
class Rebalancer {
 public:
  Rebalancer(const Scene& scene, Simulation<D>& sim);
  bool active() const { return active_; }
  // Between steps, at step n (after steps_done steps of the loop and loop_seconds of wall time, this rank's):
  // returns whether it repartitioned.
  bool check(std::int64_t n, std::int64_t steps_done, double loop_seconds);
  // Records the cost of a repartition made by other means (--repartition-every).
  void repartitioned(double seconds) { repartition_seconds_ = seconds; }
  // The run's last step: the saving of a repartition is counted over the steps left (a repartition keeps
  // paying until the end, since a fragmenting body's imbalance does not go away by itself).
  void set_end_step(std::int64_t end_step) { end_step_ = end_step; }

  struct Check {
    std::int64_t step = 0;
    double imbalance = 1.0;            // modelled, before any repartition at this step
    double predicted_imbalance = 1.0;  // extrapolated to the next check
    std::vector<double> rank_costs;    // modelled cost per rank (summed), before
    // Per rank, its owned particles, live bond ends, contact-pair ends and ghost copies sent per step (the
    // cost model's terms, for fitting its weights to measured times).
    std::vector<double> rank_terms;
    double step_seconds = 0.0;                              // measured, slowest rank, since the last check
    double predicted_saving = 0.0, repartition_cost = 0.0;  // s
    bool repartitioned = false;
    double imbalance_after = 1.0;  // modelled (the partitioner's), when repartitioned
    std::int64_t moved = 0;
  };
  const std::vector<Check>& checks() const { return checks_; }
  std::int64_t repartitions() const;
  double repartition_seconds_total() const { return repartition_seconds_total_; }

 private:
  Simulation<D>* sim_;
  bool active_ = false;
  std::int64_t every_ = 100;
  double threshold_ = 1.1;
  double tolerance_ = 1.03;
  double repartition_seconds_ = -1.0;  // < 0: none measured yet
  double repartition_seconds_total_ = 0.0;
  std::int64_t last_steps_ = 0;
  std::int64_t end_step_ = -1;      // < 0: not known
  double last_imbalance_ = -1.0;    // at the last check, after any repartition there; < 0: none yet
  double reached_imbalance_ = 0.0;  // the last repartition's result
  double last_seconds_ = 0.0;
  std::vector<Check> checks_;
};

// Rank 0: every rank's events, in the order one rank records them (step, then bond order).
std::vector<BreakEvent> gather_events(const std::vector<BreakEvent>& local, const Communicator& comm);

}  // namespace numfrac

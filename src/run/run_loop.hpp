// The run loop (`numfrac run`) and the scene report (`numfrac check`).
#pragma once

#include <cstdint>
#include <iosfwd>
#include <optional>
#include <string>

#include "partition/communicator.hpp"
#include "scene/scene.hpp"

namespace numfrac {

struct RunOptions {
  std::string out_dir;                 // created if missing
  std::optional<std::int64_t> steps;   // overrides time.steps / time.end_time
  bool progress = true;                // progress lines on stderr
  std::int64_t repartition_every = 0;  // steps between repartitions on several ranks; 0: never
  bool distributed = false;            // the distributed path even on one rank (SetupOptions::distributed)
  // Checkpoints (docs/checkpoint-restart.md), into out_dir/checkpoints: every this many steps (0: the scene's
  // output.checkpoint_every), every this many wall-clock seconds (0: the scene's output.checkpoint_seconds).
  std::int64_t checkpoint_every = 0;
  double checkpoint_seconds = 0.0;
  // The scene as a checkpoint records it: its text, file and the --set overrides (one per line).
  std::string scene_text, scene_file, scene_overrides;
  std::string restart;  // a checkpoint to continue from (empty: a new run)
};

// The exit status after SIGUSR1: a checkpoint was written and the run wants to be requeued
// (docs/checkpoint-restart.md).
inline constexpr int kExitRequeue = 99;

// Exit status of a run: 0 completed, 3 stopped as unstable, 128 + the signal when interrupted by SIGINT (130),
// SIGTERM (143) or SIGHUP (129), and kExitRequeue (99) for SIGUSR1, after writing a checkpoint, a final snapshot
// and the summary.
// From now on SIGINT, SIGTERM, SIGHUP and SIGUSR1 ask a run to stop at the end of its current step (the first
// signal is the one reported); a signal during set-up stops the run before its first step. `numfrac run` calls
// this first thing, so that an early signal is not fatal; run_scene calls it too. The handlers stay installed,
// so a second signal cannot cut the final writes short.
void catch_stop_signals();

int run_scene(const Scene& scene, const RunOptions& options, const Communicator& comm);

// Prints what the scene makes: particles, bonds, memory, the time-step bounds and the chosen dt, and the
// measured cost per step. Returns 0.
int check_scene(const Scene& scene, std::ostream& out);

// Partitions the scene's body into `ranks` parts as a run would (METIS on the bond graph) without running, and
// prints per-rank particles, bonds, ghosts, the edge cut, the imbalance and the halo bytes per step. Returns 0.
int partition_scene(const Scene& scene, int ranks, std::size_t coarsen_above, std::ostream& out);
// The same, and then what the repartitioner ([parallel] repartitioner, Zoltan) makes of that cut for `ranks`
// parts in this process (comm: one process) under the cost model: its cut, imbalance and migrated share.
int partition_scene(const Scene& scene, int ranks, std::size_t coarsen_above, std::ostream& out,
                    const Communicator& comm);

// Builds the scene's body and writes its particles (positions, radii, materials) and bonds to path (.csv, with
// the bonds beside it in <stem>.bonds.csv, or .h5), in the format [packing] file = "..." reads. Returns 0.
int export_packing(const Scene& scene, const std::string& path, std::ostream& out);

}  // namespace numfrac

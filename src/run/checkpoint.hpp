// Checkpoints of a run (docs/checkpoint-restart.md): the complete state between two steps, written by global id
// so that it does not depend on the rank count, and restored into a Simulation set up from the same scene, after
// which the run continues with the same bits as one never interrupted.
//
// What a checkpoint holds, and where it comes from:
// - table "particles", one row per global id: every particle field declared kFieldCheckpointed
//   (Particles::fields()), the particle strength factor where the body has one, and the contacts' springs with
//   the walls and indenters (Contacts::pack_travelling, as a migration carries them);
// - table "bonds", one row per bond of the whole body: every bond field declared kFieldCheckpointed (Bonds::fields()
//   and Body::bond_fields(), as BondRecord packs them for a migration: the ends as global ids, the frame by value);
// - table "springs": the touching contacts' springs (Contacts::touching_springs);
// - table "parts", one row: the parts' own state that is the same on every rank (save_state of Boundaries,
//   RigidBoundaries, Contacts; the recorded ledger and the contact warning's overlap);
// - table "ranks", one row per rank: the sums each rank keeps (LedgerBook, the released energy, the shearing cell's
//   work), which a restart on the same rank count takes back row by row and on another rank count sums into rank 0;
// - table "run": the step, dt and the planned step count; strings: the scene's text, file, --set overrides and hash.
#pragma once

#include <cstdint>
#include <string>

#include "io/checkpoint_file.hpp"
#include "partition/communicator.hpp"
#include "run/simulation.hpp"

namespace numfrac {

// What a checkpoint records about the run besides the simulation's state.
struct CheckpointRun {
  std::string scene_text, scene_file, scene_overrides;  // overrides: the --set strings, one per line
  std::int64_t planned_steps = 0;
};

// The scene's identity in a checkpoint: the hash of its text and overrides.
std::string scene_identity_hash(const std::string& text, const std::string& overrides);

// Collective: writes the state after the last completed step to checkpoint_path(directory, step) and keeps the
// newest `keep` checkpoints there. Books the energy of bonds broken in the last step first (which the next step
// would book, with the same bits). Returns the file written.
template <int D>
std::string write_checkpoint(Simulation<D>& sim, const Communicator& comm, const std::string& directory,
                             const CheckpointRun& run, int keep);

// What a restore gives back to the run loop.
struct RestoredRun {
  std::int64_t step = 0, planned_steps = 0;
  double dt = 0.0;
};

// Restores a checkpoint (read_checkpoint_file) into sim, set up from the checkpoint's scene on any rank count,
// before its first step. Throws InputError naming the file when it does not fit the scene's body.
template <int D>
RestoredRun restore_checkpoint(Simulation<D>& sim, const Communicator& comm, const CheckpointContents& contents,
                               const std::string& file);

// Reads of a checkpoint what this rank's part of sim (set up from the checkpoint's scene) needs to restore: the
// rows of its particles, of the bonds between them and of the contact springs touching them, and the small tables
// whole; every checksum verified over the whole file (read_checkpoint_file with row filters). Collective. Throws
// InputError naming the file.
template <int D>
CheckpointContents read_checkpoint_for(const Simulation<D>& sim, const Communicator& comm, const std::string& file);

}  // namespace numfrac

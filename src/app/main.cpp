// numfrac command line: run and check scenes, analyse fragments, calving and fretting runs.
#include <omp.h>

#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "analysis/calving.hpp"
#include "analysis/fragments.hpp"
#include "analysis/fretting.hpp"
#include "io/checkpoint_file.hpp"
#include "io/scene_reader.hpp"
#include "numfrac/version.hpp"
#include "partition/communicator.hpp"
#include "partition/decomposition.hpp"
#include "run/run_loop.hpp"

namespace {

// An integer option's check, with a message that says what was expected (CLI11's own range checks print the
// range of a double).
CLI::Validator integer_at_least(long long lowest, const std::string& expected) {
  return CLI::Validator(
      [lowest, expected](std::string& text) -> std::string {
        long long value = 0;
        const char* end = text.data() + text.size();
        const auto [ptr, ec] = std::from_chars(text.data(), end, value);
        if (ec != std::errc() || ptr != end || value < lowest) return "expected " + expected + ", got '" + text + "'";
        return std::string();
      },
      expected);
}

// The output directory must be one that can be made or written, known before the (possibly long) set-up:
// the nearest existing folder on its path is a writable directory.
void check_output_directory(const std::string& dir) {
  namespace fs = std::filesystem;
  fs::path path = fs::absolute(fs::path(dir));
  std::error_code ec;
  while (!fs::exists(path, ec) && path.has_parent_path() && path.parent_path() != path) path = path.parent_path();
  if (!fs::is_directory(path, ec))
    throw numfrac::InputError("--out " + dir + ": " + path.string() + " exists and is not a directory");
  if (access(path.c_str(), W_OK | X_OK) != 0)
    throw numfrac::InputError("--out " + dir + ": cannot write in " + path.string() + " (" + std::strerror(errno) +
                              ")");
}

std::string file_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

std::string joined_lines(const std::vector<std::string>& lines) {
  std::string text;
  for (const std::string& line : lines) text += line + "\n";
  return text;
}

// OpenMP threads wait at barriers by sleeping unless the user chose a policy (OMP_WAIT_POLICY or
// GOMP_SPINCOUNT): on a machine where other processes keep the cores busy, spinning waiters took the cores from
// the threads with work, and two threads ran several times slower than one (docs/performance.md, Threads).
// libgomp reads the variable when it loads, before main, so numfrac sets it and runs itself again; if that
// fails it runs on with the default policy.
void wait_passively_unless_chosen(char** argv) {
  if (std::getenv("OMP_WAIT_POLICY") != nullptr || std::getenv("GOMP_SPINCOUNT") != nullptr) return;
  if (setenv("OMP_WAIT_POLICY", "passive", 0) != 0) return;
  execv("/proc/self/exe", argv);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace numfrac;
  wait_passively_unless_chosen(argv);
  const CLI::Validator positive_integer = integer_at_least(1, "a positive integer");
  const CLI::Validator non_negative_integer = integer_at_least(0, "a non-negative integer");
  CLI::App app{"numfrac: fracture, fragmentation and flow of bonded-particle solids"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("numfrac ") + kVersion);
  std::string scene_path, out_dir;
  std::vector<std::string> overrides;
  std::int64_t steps = 0;
  int threads = 0;
  bool quiet = false;

  CLI::App* run = app.add_subcommand("run", "run a scene");
  run->add_option("scene", scene_path, "scene file (TOML); with --restart, the checkpoint's scene unless given");
  run->add_option(
      "--out", out_dir,
      "output directory (default: out/<scene name>; with --restart, the run directory the checkpoint is in)");
  run->add_option("--steps", steps, "number of steps (overrides the scene's time.steps / time.end_time)")
      ->check(positive_integer);
  run->add_option("--threads", threads, "OpenMP threads (default: OMP_NUM_THREADS, else all cores)")
      ->check(positive_integer);
  run->add_option("--set", overrides, "override a scene key: key.path=value (repeatable)");
  run->add_flag("--quiet", quiet, "no progress lines");
  std::int64_t repartition_every = 0;
  run->add_option("--repartition-every", repartition_every,
                  "on several MPI ranks: cut the live-bond graph anew and migrate every N steps (default 0: never)")
      ->check(non_negative_integer);
  std::int64_t checkpoint_every = 0;
  double checkpoint_seconds = 0.0;
  std::string restart;
  bool allow_scene_change = false;
  run->add_option("--checkpoint-every", checkpoint_every,
                  "write a checkpoint every N steps into OUT/checkpoints (overrides output.checkpoint_every)")
      ->check(positive_integer);
  run->add_option("--checkpoint-seconds", checkpoint_seconds,
                  "write a checkpoint every S seconds of wall-clock time (overrides output.checkpoint_seconds)")
      ->check(CLI::PositiveNumber);
  run->add_option("--restart", restart, "continue the run a checkpoint file holds (docs/checkpoint-restart.md)");
  run->add_flag("--allow-scene-change", allow_scene_change,
                "with --restart and a scene file: continue although the scene differs from the checkpoint's");
  bool distributed = false;
  run->add_flag("--distributed", distributed,
                "take the distributed code path (partition, ghosts, halo exchanges) even on one rank; the same "
                "results (for testing that path)");

  CLI::App* check =
      app.add_subcommand("check", "validate a scene and print what it makes, the time-step bound and the cost");
  check->add_option("scene", scene_path, "scene file (TOML)")->required();
  check->add_option("--threads", threads, "OpenMP threads")->check(positive_integer);
  check->add_option("--set", overrides, "override a scene key: key.path=value (repeatable)");
  std::string packing_out;
  CLI::App* packing = app.add_subcommand(
      "packing", "build a scene's particles and bonds (e.g. a random packing) and write them to a .csv or .h5 file");
  packing->add_option("scene", scene_path, "scene file (TOML)")->required();
  packing->add_option("--out", packing_out, "output file: NAME.csv (bonds in NAME.bonds.csv) or NAME.h5")->required();
  packing->add_option("--threads", threads, "OpenMP threads")->check(positive_integer);
  packing->add_option("--set", overrides, "override a scene key: key.path=value (repeatable)");
  int ranks = 0;
  std::size_t coarsen_above = PartitionOptions{}.coarsen_above;
  CLI::App* partition = app.add_subcommand(
      "partition",
      "partition a scene's bond graph for R ranks without running: per-rank particles, ghosts, edge cut, halo bytes");
  partition->add_option("scene", scene_path, "scene file (TOML)")->required();
  partition->add_option("--ranks", ranks, "number of MPI ranks (parts)")->required()->check(CLI::Range(1, 1000000));
  partition->add_option("--coarsen-above", coarsen_above,
                        "particles above which the graph is coarsened onto grid cells first (default 2000000)");
  partition->add_option("--set", overrides, "override a scene key: key.path=value (repeatable)");
  std::string run_dir;
  long long snapshot = -1;
  int bins_per_decade = 5;
  CLI::App* fragments = app.add_subcommand(
      "fragments",
      "fragments (connected bond clusters) of a run's snapshot: fragments.csv, fragment_sizes.csv and .png");
  fragments->add_option("run_dir", run_dir, "output directory of a run (holds snapshots.h5)")->required();
  fragments->add_option("--snapshot", snapshot,
                        "snapshot index, 0-based; negative counts from the end (default -1: the last)");
  fragments->add_option("--bins-per-decade", bins_per_decade, "logarithmic bins per decade of mass (default 5)")
      ->check(CLI::Range(1, 50));
  CLI::App* calving = app.add_subcommand(
      "calving", "iceberg statistics of a calving run: calving_sizes.csv, calving_fit.csv and the figures");
  calving->add_option("run_dir", run_dir, "output directory of a run with [calving] (holds icebergs.csv)")->required();
  calving->add_option("--bins-per-decade", bins_per_decade, "logarithmic bins per decade of volume (default 5)")
      ->check(CLI::Range(1, 50));

  CLI::App* fretting = app.add_subcommand(
      "fretting",
      "plots of a fretting run ([fretting]): fretting_loops.png and fretting_cycles.png from its CSV files");
  fretting->add_option("run_dir", run_dir, "output directory of a run (holds fretting.csv, fretting_loops.csv)")
      ->required();

  // A first word that is no command: say which ones there are (CLI11 would only say one is required).
  if (argc > 1 && argv[1][0] != '-') {
    const std::string word = argv[1];
    std::string names;
    bool known = false;
    for (const CLI::App* command : app.get_subcommands([](const CLI::App*) { return true; })) {
      known = known || command->get_name() == word;
      names += (names.empty() ? "" : ", ") + command->get_name();
    }
    if (!known) {
      std::fprintf(stderr, "numfrac: error: unknown command '%s'; the commands are %s (numfrac --help)\n",
                   word.substr(0, 80).c_str(), names.c_str());
      return 2;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (*run) catch_stop_signals();  // before the scene is read and the body built: an early signal is not fatal
  if (*run && run->count("--out") && out_dir.empty()) {
    std::fprintf(stderr, "numfrac: error: --out: expected a directory, got an empty name\n");
    return 2;
  }

  // On several ranks an error on one of them ends them all (the others would wait in the next collective).
  // The session outlives the world communicator (declared first, destroyed last).
  std::unique_ptr<MpiSession> session;
  std::unique_ptr<Communicator> world;
  auto fail = [&](int code) {
    if (world && world->size() > 1) world->abort(code);
    return code;
  };
  try {
    if (*fragments) return fragments_command(run_dir, snapshot, bins_per_decade);
    if (*calving) return calving_command(run_dir, bins_per_decade);
    if (*fretting) return fretting_command(run_dir);
    session = std::make_unique<MpiSession>(&argc, &argv);
    world = std::make_unique<Communicator>(session->world());
    const Communicator& comm = *world;
    if (threads > 0) {
      if (threads > omp_get_num_procs() && comm.is_root())
        std::fprintf(stderr,
                     "numfrac: warning: --threads %d is more than the %d processors this process may use; threads "
                     "then share cores and the run is slower, not faster\n",
                     threads, omp_get_num_procs());
      omp_set_num_threads(threads);
    }
    if (*run && scene_path.empty() && restart.empty())
      throw InputError(
          "command line: a scene is required: numfrac run SCENE.toml, or numfrac run --restart CHECKPOINT");
    // A restart runs the scene its checkpoint holds; a scene file given with it must be that scene.
    std::string scene_text = scene_path.empty() ? std::string() : file_text(scene_path);
    std::string scene_file = scene_path, scene_overrides = joined_lines(overrides);
    if (*run && !restart.empty()) {
      const CheckpointContents stored = read_checkpoint_strings(restart);
      auto stored_string = [&](const char* name) {
        const std::string* s = stored.string(name);
        if (!s) throw InputError(restart + ": not a usable numfrac checkpoint: it holds no " + name);
        return *s;
      };
      if (scene_path.empty()) {
        scene_text = stored_string("scene_text");
        scene_file = stored_string("scene_file");
        scene_overrides = stored_string("scene_overrides");
        overrides.clear();
        std::istringstream lines(scene_overrides);
        for (std::string line; std::getline(lines, line);) overrides.push_back(line);
      } else {
        const std::string old_text = stored_string("scene_text"), old_overrides = stored_string("scene_overrides");
        if (text_hash(scene_text + '\0' + scene_overrides) != stored_string("scene_hash")) {
          std::vector<std::string> changed = changed_toml_keys(old_text, scene_text);
          if (old_overrides != scene_overrides) changed.push_back("--set " + joined_lines(overrides));
          std::string keys;
          for (const std::string& k : changed) keys += (keys.empty() ? "" : ", ") + k;
          if (keys.empty()) keys = "(formatting or comments only)";
          if (!allow_scene_change)
            throw InputError(restart + ": the scene " + scene_path + " differs from the checkpoint's in " + keys +
                             "; restart without the scene file to run the checkpoint's, or pass --allow-scene-change");
          std::fprintf(stderr, "numfrac: warning: restarting with a changed scene (%s)\n", keys.c_str());
        }
      }
    }
    // A distributed run reads a particle file by blocks at set-up (docs/parallel.md): the reader only checks it.
    SceneReadOptions read_options;
    read_options.defer_particle_files = *run && (comm.size() > 1 || distributed);
    const Scene scene = scene_path.empty() ? read_scene_text(scene_text, scene_file, overrides, read_options)
                                           : read_scene_file(scene_path, overrides, read_options);
    if (*check) return check_scene(scene, std::cout);
    if (*packing) return export_packing(scene, packing_out, std::cout);
    if (*partition) return partition_scene(scene, ranks, coarsen_above, std::cout, comm);
    RunOptions options;
    options.out_dir = out_dir.empty() ? "out/" + std::filesystem::path(scene_file).stem().string() : out_dir;
    // A restart writes into the run directory its checkpoint lies in (RUN/checkpoints/checkpoint_*.h5).
    if (!restart.empty() && out_dir.empty())
      options.out_dir = std::filesystem::absolute(restart).parent_path().parent_path().string();
    options.restart = restart;
    options.checkpoint_every = checkpoint_every;
    options.checkpoint_seconds = checkpoint_seconds;
    options.scene_text = scene_text;
    options.scene_file = scene_file;
    options.scene_overrides = scene_overrides;
    check_output_directory(options.out_dir);
    if (steps > 0) options.steps = steps;
    options.progress = !quiet;
    options.repartition_every = repartition_every;
    options.distributed = distributed;
    return run_scene(scene, options, comm);
  } catch (const InputError& e) {
    // Every rank reads the same scene and meets the same input error: rank 0 reports it (should one rank alone
    // meet it, its non-zero exit makes mpiexec end the others).
    if (!world || world->is_root()) std::fprintf(stderr, "numfrac: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "numfrac: error%s: %s\n",
                 world && world->size() > 1 ? (" on rank " + std::to_string(world->rank())).c_str() : "", e.what());
    return fail(1);
  }
}

// Checkpoint and restart end to end (docs/checkpoint-restart.md): a disc thrown at a wall shatters (fracture,
// contacts, a wall); a run restarted from a checkpoint taken while contacts touch and bonds break ends in the same
// bits as the run never interrupted (summary, events, diagnostics, every snapshot), its output files carry on with
// no duplicated or missing row; bad checkpoints and changed scenes are refused with one message (exit 2); signals
// leave a checkpoint to continue from; and a run killed at random moments always leaves one.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <hdf5.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "io/checkpoint_file.hpp"
#include "io/snapshot_writer.hpp"
#include "support/command.hpp"
#include "support/thrown_disc.hpp"

namespace fs = std::filesystem;

namespace {

using Result = numfrac::testing::CommandResult;
Result run(const std::string& arguments) { return numfrac::testing::run_numfrac(arguments); }

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// summary.json without what measures the process rather than the run: timings, memory, threads and ranks.
std::string summary_results(const fs::path& dir) {
  std::istringstream in(read_text(dir / "summary.json"));
  std::string kept, line;
  int depth_skipped = 0;
  for (std::string l; std::getline(in, l);) {
    if (depth_skipped > 0) {
      if (l.find('}') != std::string::npos) --depth_skipped;
      continue;
    }
    if (l.find("\"timings_seconds\"") != std::string::npos ||
        l.find("\"timings_per_rank_seconds\"") != std::string::npos ||
        l.find("\"setup_memory\"") != std::string::npos) {
      depth_skipped = 1;
      continue;
    }
    bool process = false;
    for (const char* key : {"\"wall_seconds\"", "\"ns_per_particle_step", "\"bytes_", "\"threads\"", "\"ranks\""})
      process = process || l.find(key) != std::string::npos;
    if (!process) kept += l + "\n";
  }
  return kept;
}

// diagnostics.csv without the wall-clock columns, the contact list's build count (a restart builds the list once
// more, at its first step) and the energy in the contact springs (a sum over the list's pairs in the list's order,
// which its builds set: information only, the last bits may differ after a restart).
std::vector<std::string> diagnostics_results(const fs::path& dir) {
  std::istringstream in(read_text(dir / "diagnostics.csv"));
  std::string header;
  std::getline(in, header);
  std::vector<bool> keep;
  std::istringstream names(header);
  for (std::string name; std::getline(names, name, ',');)
    keep.push_back(name != "wall_seconds" && name.rfind("seconds_", 0) != 0 && name != "contact_list_builds" &&
                   name != "contact_elastic");
  std::vector<std::string> rows;
  for (std::string line; std::getline(in, line);) {
    std::istringstream cells(line);
    std::string row;
    std::size_t c = 0;
    for (std::string cell; std::getline(cells, cell, ','); ++c)
      if (c < keep.size() && keep[c]) row += cell + ",";
    rows.push_back(row);
  }
  return rows;
}

// A column of diagnostics.csv at the row of `step`.
double diagnostics_value(const fs::path& dir, const std::string& column, long long step) {
  std::istringstream in(read_text(dir / "diagnostics.csv"));
  std::string header;
  std::getline(in, header);
  std::istringstream names(header);
  std::size_t at = 0;
  for (std::string name; std::getline(names, name, ',') && name != column;) ++at;
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> cells;
    std::istringstream s(line);
    for (std::string cell; std::getline(s, cell, ',');) cells.push_back(cell);
    if (std::stoll(cells[0]) == step) return std::stod(cells.at(at));
  }
  return -1.0;
}

// Every snapshot's positions, velocities and live bonds, bit for bit.
void expect_same_snapshots(const fs::path& a, const fs::path& b) {
  const std::string fa = (a / "snapshots.h5").string(), fb = (b / "snapshots.h5").string();
  const std::size_t n = numfrac::snapshot_count(fa);
  ASSERT_EQ(numfrac::snapshot_count(fb), n);
  for (std::size_t k = 0; k < n; ++k) {
    const numfrac::SnapshotData x = numfrac::read_snapshot(fa, k), y = numfrac::read_snapshot(fb, k);
    EXPECT_EQ(x.step, y.step);
    EXPECT_EQ(x.position(), y.position()) << "snapshot " << k;
    EXPECT_EQ(x.real("velocity"), y.real("velocity")) << "snapshot " << k;
    EXPECT_EQ(x.bonds, y.bonds) << "snapshot " << k;
  }
}

// About 140 particles of brittle, disordered rock thrown at a wall at 40 m/s (tests/support/thrown_disc.hpp).
const std::string kScene = numfrac::testing::checkpoint_disc_scene();

class Checkpoint : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("numfrac_checkpoint_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    scene_ = dir_ / "disc.toml";
    std::ofstream(scene_) << kScene;
  }
  void TearDown() override { fs::remove_all(dir_); }
  // The uninterrupted run, with checkpoints every `every` steps.
  fs::path reference(const std::string& extra = "") {
    const fs::path out = dir_ / "whole";
    const Result r = run("run " + scene_.string() + " --out " + out.string() + " --quiet " + extra);
    EXPECT_EQ(r.status, 0) << r.output;
    return out;
  }
  fs::path dir_, scene_;
};

TEST_F(Checkpoint, RestartContinuesBitForBitAndItsOutputsCarryOn) {
  const fs::path whole = reference("--checkpoint-every 100");
  // Keeps the newest two (checkpoint_keep's default).
  std::vector<std::string> kept;
  for (const auto& e : fs::directory_iterator(whole / "checkpoints")) kept.push_back(e.path().filename().string());
  std::sort(kept.begin(), kept.end());
  EXPECT_EQ(kept, (std::vector<std::string>{"checkpoint_000000000200.h5", "checkpoint_000000000300.h5"}));
  // At the checkpoint's step contacts touch and bonds break after it: springs, breaks and the ledger's sums are
  // all in play.
  EXPECT_GT(diagnostics_value(whole, "contacts", 200), 0.0);
  const std::string events = read_text(whole / "events.csv");
  EXPECT_NE(events.find("\n25"), std::string::npos) << "no break in steps 250..259";

  // Restarted in a copy of the run's directory, which holds every row and snapshot to step 300: cut back to
  // step 200, then continued.
  const fs::path again = dir_ / "again";
  fs::copy(whole, again, fs::copy_options::recursive);
  const Result r = run("run --restart " + (again / "checkpoints" / "checkpoint_000000000200.h5").string() + " --quiet");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(summary_results(again), summary_results(whole));
  EXPECT_EQ(read_text(again / "events.csv"), events);
  EXPECT_EQ(diagnostics_results(again), diagnostics_results(whole));
  EXPECT_EQ(read_text(again / "snapshots.xdmf"), read_text(whole / "snapshots.xdmf"));
  expect_same_snapshots(again, whole);

  // Into a new directory: the files start at the checkpoint's step, the final state is the same.
  const fs::path fresh = dir_ / "fresh";
  const Result f = run("run --restart " + (whole / "checkpoints" / "checkpoint_000000000200.h5").string() + " --out " +
                       fresh.string() + " --quiet");
  ASSERT_EQ(f.status, 0) << f.output;
  EXPECT_EQ(summary_results(fresh), summary_results(whole));
  const std::string h5 = (whole / "snapshots.h5").string(), fresh_h5 = (fresh / "snapshots.h5").string();
  const numfrac::SnapshotData last = numfrac::read_snapshot(h5, numfrac::snapshot_count(h5) - 1);
  const numfrac::SnapshotData fresh_last = numfrac::read_snapshot(fresh_h5, numfrac::snapshot_count(fresh_h5) - 1);
  EXPECT_EQ(fresh_last.step, 300);
  EXPECT_EQ(fresh_last.position(), last.position());
}

// Melting and freezing (scenes/glen_shear_2d.toml, a creeping layer, its melting 1000 times faster): bonds
// melt in most steps around the checkpoint, so its bonds' rest state, the melts booked at the write and the melting
// sums must all carry over.
TEST_F(Checkpoint, RestartWithMeltingContinuesBitForBit) {
  const std::string scene = std::string(NUMFRAC_SOURCE_DIR) + "/scenes/glen_shear_2d.toml";
  const std::string common =
      " --set output.diagnostics_every=50 --set materials.ice.rheology.A_scale=4e8 --steps 600 --quiet";
  const fs::path whole = dir_ / "whole";
  const Result w = run("run " + scene + " --out " + whole.string() + " --checkpoint-every 300" + common);
  ASSERT_EQ(w.status, 0) << w.output;
  EXPECT_GT(diagnostics_value(whole, "bonds_melted", 300), 100.0);
  EXPECT_GT(diagnostics_value(whole, "bonds_melted", 550), diagnostics_value(whole, "bonds_melted", 300));
  const fs::path again = dir_ / "again";
  fs::copy(whole, again, fs::copy_options::recursive);
  const Result r = run("run --restart " + (again / "checkpoints" / "checkpoint_000000000300.h5").string() + " --quiet");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(summary_results(again), summary_results(whole));
  EXPECT_EQ(diagnostics_results(again), diagnostics_results(whole));
  EXPECT_EQ(read_text(again / "probes.csv"), read_text(whole / "probes.csv"));
}

// Water pressure, drag and a bed (scenes/floating_slab_2d.toml): each force field's work sums carry over.
TEST_F(Checkpoint, RestartWithOceanForcesContinuesBitForBit) {
  const std::string scene = std::string(NUMFRAC_SOURCE_DIR) + "/scenes/floating_slab_2d.toml";
  const std::string common = " --set output.diagnostics_every=50 --steps 600 --quiet";
  const fs::path whole = dir_ / "whole";
  const Result w = run("run " + scene + " --out " + whole.string() + " --checkpoint-every 300" + common);
  ASSERT_EQ(w.status, 0) << w.output;
  EXPECT_NE(diagnostics_value(whole, "work_water_pressure", 550), 0.0);
  const fs::path again = dir_ / "again";
  fs::copy(whole, again, fs::copy_options::recursive);
  const Result r = run("run --restart " + (again / "checkpoints" / "checkpoint_000000000300.h5").string() + " --quiet");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(summary_results(again), summary_results(whole));
  EXPECT_EQ(diagnostics_results(again), diagnostics_results(whole));
}

// A sheared periodic cell that shatters (scenes/periodic_shear_2d.toml, made brittle and sheared fast, with
// contacts): at the checkpoint contacts touch across the periodic faces and bonds still break after it; the
// cell's shear, its work and the contacts' springs carry over.
TEST_F(Checkpoint, RestartOfAPeriodicCellWithContactsContinuesBitForBit) {
  const std::string scene = std::string(NUMFRAC_SOURCE_DIR) + "/scenes/periodic_shear_2d.toml";
  const std::string common =
      " --threads 1 --steps 600 --set materials.solid.tensile_strength=2e5 --set materials.solid.shear_strength=6e5"
      " --set geometry.shear_rate=2.0 --set geometry.shear_until=1.0 --set contacts.model=\"linear\""
      " --set contacts.friction=0.3 --set fracture.seed=3 --set output.diagnostics_every=50"
      " --set output.checkpoint_keep=3 --quiet";
  const fs::path whole = dir_ / "whole";
  const Result w = run("run " + scene + " --out " + whole.string() + " --checkpoint-every 200" + common);
  ASSERT_EQ(w.status, 0) << w.output;
  EXPECT_GT(diagnostics_value(whole, "contacts", 200), 0.0);
  EXPECT_GT(diagnostics_value(whole, "bonds_broken", 550), diagnostics_value(whole, "bonds_broken", 200));
  const fs::path again = dir_ / "again";
  fs::copy(whole, again, fs::copy_options::recursive);
  const Result r =
      run("run --restart " + (again / "checkpoints" / "checkpoint_000000000200.h5").string() + " --threads 1 --quiet");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(summary_results(again), summary_results(whole));
  EXPECT_EQ(read_text(again / "events.csv"), read_text(whole / "events.csv"));
  EXPECT_EQ(diagnostics_results(again), diagnostics_results(whole));
}

TEST_F(Checkpoint, BadCheckpointsAreRefusedWithOneMessageNamingTheFile) {
  const fs::path whole = reference("--checkpoint-every 100");
  const fs::path good = whole / "checkpoints" / "checkpoint_000000000200.h5";
  const std::string bytes = read_text(good);
  const fs::path truncated = dir_ / "truncated.h5", damaged = dir_ / "damaged.h5", missing = dir_ / "none.h5";
  std::ofstream(truncated, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  // A flipped bit in the particle rows (the bulk of the file, after its metadata).
  std::string flipped = bytes;
  flipped[flipped.size() * 3 / 4] ^= 0x10;
  std::ofstream(damaged, std::ios::binary) << flipped;
  for (const fs::path& bad : {truncated, damaged, missing}) {
    const Result r = run("run --restart " + bad.string() + " --out " + (dir_ / "bad").string() + " --quiet");
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_NE(r.output.find("numfrac: error: " + bad.string()), std::string::npos) << r.output;
  }
  const Result r = run("run --restart " + damaged.string() + " --out " + (dir_ / "bad").string() + " --quiet");
  EXPECT_NE(r.output.find("checksum"), std::string::npos) << r.output;
}

TEST_F(Checkpoint, AChangedSceneIsRefusedUnlessAllowedAndNamesTheKeys) {
  const fs::path whole = reference("--checkpoint-every 100");
  const std::string checkpoint = (whole / "checkpoints" / "checkpoint_000000000200.h5").string();
  std::string text = kScene;
  text.replace(text.find("friction = 0.3"), 14, "friction = 0.4");
  const fs::path changed = dir_ / "changed.toml";
  std::ofstream(changed) << text;
  const Result refused = run("run " + changed.string() + " --restart " + checkpoint + " --out " +
                             (dir_ / "changed").string() + " --quiet");
  EXPECT_EQ(refused.status, 2) << refused.output;
  EXPECT_NE(refused.output.find("contacts.friction"), std::string::npos) << refused.output;
  EXPECT_NE(refused.output.find("--allow-scene-change"), std::string::npos) << refused.output;
  const Result allowed = run("run " + changed.string() + " --restart " + checkpoint + " --allow-scene-change --out " +
                             (dir_ / "changed").string() + " --quiet");
  EXPECT_EQ(allowed.status, 0) << allowed.output;
  // The same scene file is no change.
  const Result same =
      run("run " + scene_.string() + " --restart " + checkpoint + " --out " + (dir_ / "same").string() + " --quiet");
  EXPECT_EQ(same.status, 0) << same.output;
}

// A string attribute of an HDF5 object, replaced.
void put_string_attribute(hid_t where, const std::string& name, const std::string& value) {
  if (H5Aexists(where, name.c_str()) > 0) H5Adelete(where, name.c_str());
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, value.size());
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t attr = H5Acreate2(where, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT);
  H5Awrite(attr, type, value.data());
  H5Aclose(attr);
  H5Sclose(space);
  H5Tclose(type);
}

// Replaces table `name` of a checkpoint by `table` (its rows, width and layout) with a right checksum, as a
// foreign or forged file could hold it, so that the checks behind the checksum are what refuse it. With
// declared_rows > 0 the dataset is chunked, declares that many rows and holds none (it takes no space on disk).
void replace_table(const std::string& path, const numfrac::CheckpointTable& table, hsize_t declared_rows = 0) {
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  ASSERT_GE(file, 0) << path;
  H5Ldelete(file, table.name.c_str(), H5P_DEFAULT);
  const hsize_t dims[2] = {declared_rows > 0 ? declared_rows : table.rows(), table.width};
  const hid_t space = H5Screate_simple(2, dims, nullptr);
  const hid_t create = H5Pcreate(H5P_DATASET_CREATE);
  const hsize_t chunk[2] = {1024, table.width};
  if (declared_rows > 0) H5Pset_chunk(create, 2, chunk);
  const hid_t dataset = H5Dcreate2(file, table.name.c_str(), H5T_STD_U64LE, space, H5P_DEFAULT, create, H5P_DEFAULT);
  ASSERT_GE(dataset, 0);
  if (declared_rows == 0) H5Dwrite(dataset, H5T_NATIVE_UINT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, table.values.data());
  put_string_attribute(dataset, "layout", table.layout);
  put_string_attribute(dataset, "checksum",
                       numfrac::checkpoint_checksum_text(
                           numfrac::checkpoint_rows_checksum(table.values.data(), table.rows(), table.width, 0)));
  H5Dclose(dataset);
  H5Pclose(create);
  H5Sclose(space);
  H5Fclose(file);
}

// Checkpoints whose checksums are right but whose contents are not what numfrac wrote (files of the kind the
// checkpoint fuzz target, tests/fuzz/fuzz_checkpoint_reader.cpp, writes): each refused with one message naming
// the file, exit 2, and none read past a table's end or allocates what a dataset merely declares.
TEST_F(Checkpoint, ACheckpointThatPassesItsChecksumsButNotItsShapesIsRefused) {
  const fs::path whole = reference("--checkpoint-every 100 --steps 100");
  const fs::path good = whole / "checkpoints" / "checkpoint_000000000100.h5";
  const numfrac::CheckpointContents contents = numfrac::read_checkpoint_file(good.string());
  const numfrac::CheckpointTable particles = *contents.table("particles");
  auto copy = [&](const std::string& name) {
    const fs::path bad = dir_ / (name + ".h5");
    fs::copy_file(good, bad);
    return bad.string();
  };
  // A word less per particle row, the layout as before: the last rows were read past the table's end before the
  // width was checked.
  numfrac::CheckpointTable narrower = particles;
  narrower.width = particles.width - 1;
  narrower.values.clear();
  for (std::size_t r = 0; r < particles.rows(); ++r)
    narrower.values.insert(narrower.values.end(), particles.row(r), particles.row(r) + narrower.width);
  const std::string narrowed = copy("narrower");
  replace_table(narrowed, narrower);
  // 10^12 particle rows declared, none stored: refused before the rows are allocated.
  const std::string declared = copy("declared");
  replace_table(declared, particles, hsize_t{1000000000000});
  // Another format version.
  const std::string version = copy("version");
  {
    const hid_t file = H5Fopen(version.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    const hid_t attr = H5Aopen(file, "format_version", H5P_DEFAULT);
    const std::int64_t two = 2;
    H5Awrite(attr, H5T_NATIVE_INT64, &two);
    H5Aclose(attr);
    H5Fclose(file);
  }
  // A rank's melt count of -inf (found by the fuzz target: converted to an integer, undefined behaviour).
  numfrac::CheckpointTable ranks = *contents.table("ranks");
  ranks.values[10] = -std::numeric_limits<double>::infinity();  // ledger book 6, broken 1, cell work 2, melted 1
  const std::string uncounted = copy("uncounted");
  replace_table(uncounted, ranks);
  for (const auto& [bad, message] : std::vector<std::pair<std::string, std::string>>{
           {uncounted, "the checkpoint does not fit this scene's body: its per-rank melt count is -inf, not a count"},
           {narrowed, "the checkpoint does not fit this scene's body: its particle rows hold"},
           {declared, "dataset /particles does not hold the 1000000000000 x " + std::to_string(particles.width) +
                          " 64-bit words it declares"},
           {version, "checkpoint format version 2, this numfrac reads 1"}}) {
    const auto start = std::chrono::steady_clock::now();
    const Result r = run("run --restart " + bad + " --out " + (dir_ / "bad").string() + " --quiet");
    EXPECT_EQ(r.status, 2) << bad << ": " << r.output;
    EXPECT_NE(r.output.find("numfrac: error: " + bad), std::string::npos) << r.output;
    EXPECT_NE(r.output.find(message), std::string::npos) << r.output;
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 60.0) << bad;
  }
}

// numfrac with these arguments, its output to /dev/null; returns its pid (or -1).
pid_t spawn(const std::vector<std::string>& arguments) {
  std::vector<std::string> args = arguments;
  args.insert(args.begin(), NUMFRAC_EXECUTABLE);
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t quiet;
  posix_spawn_file_actions_init(&quiet);
  posix_spawn_file_actions_addopen(&quiet, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&quiet, 2, "/dev/null", O_WRONLY, 0);
  pid_t pid = 0;
  const int failed = posix_spawn(&pid, NUMFRAC_EXECUTABLE, &quiet, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&quiet);
  return failed ? -1 : pid;
}

// The newest checkpoint file in DIR/checkpoints ("" if none).
std::string newest_checkpoint(const fs::path& dir) {
  std::vector<std::string> found;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir / "checkpoints", ec))
    if (e.path().extension() == ".h5") found.push_back(e.path().string());
  std::sort(found.begin(), found.end());
  return found.empty() ? std::string() : found.back();
}

TEST_F(Checkpoint, SigtermAndSigusr1WriteACheckpointThatContinuesBitForBit) {
  const fs::path whole = reference("--steps 3000");
  // SIGINT (Ctrl-C) as SIGTERM, with its own status.
  for (const int sig : {SIGTERM, SIGUSR1, SIGINT}) {
    const fs::path out = dir_ / ("signal_" + std::to_string(sig));
    const pid_t pid = spawn({"run", scene_.string(), "--out", out.string(), "--steps", "3000", "--quiet"});
    ASSERT_GT(pid, 0);
    for (int k = 0; k < 400 && !fs::exists(out / "diagnostics.csv"); ++k)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    kill(pid, sig);
    int raw = 0;
    waitpid(pid, &raw, 0);
    ASSERT_TRUE(WIFEXITED(raw));
    const std::string checkpoint = newest_checkpoint(out);
    if (WEXITSTATUS(raw) == 0) continue;  // finished before the signal came: nothing to continue
    EXPECT_EQ(WEXITSTATUS(raw), sig == SIGTERM ? 143 : sig == SIGINT ? 130 : 99);
    ASSERT_FALSE(checkpoint.empty()) << "signal " << sig;
    const Result r = run("run --restart " + checkpoint + " --quiet");
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_EQ(summary_results(out), summary_results(whole));
    EXPECT_EQ(read_text(out / "events.csv"), read_text(whole / "events.csv"));
    expect_same_snapshots(out, whole);
  }
}

// --checkpoint-seconds: checkpoints come on the wall clock, not at step multiples; with a short interval a run of a
// few seconds writes several (the newest two are kept), each of a step inside the run, and a restart from the
// oldest one kept ends in the same bits as the run never interrupted.
TEST_F(Checkpoint, CheckpointSecondsWritesOnTheWallClockAndContinuesBitForBit) {
  const fs::path whole = reference("--steps 3000 --threads 1");
  const fs::path out = dir_ / "timed";
  const Result first = run("run " + scene_.string() + " --out " + out.string() +
                           " --steps 3000 --threads 1 --checkpoint-seconds 0.005 --quiet");
  ASSERT_EQ(first.status, 0) << first.output;
  std::vector<std::string> kept;
  for (const auto& e : fs::directory_iterator(out / "checkpoints"))
    if (e.path().extension() == ".h5") kept.push_back(e.path().string());
  std::sort(kept.begin(), kept.end());
  ASSERT_EQ(kept.size(), 2u) << "checkpoint_keep is 2 by default";
  for (const std::string& file : kept) {
    const std::string name = fs::path(file).stem().string();  // checkpoint_<12 digits>
    const long long step = std::stoll(name.substr(name.size() - 12));
    EXPECT_GT(step, 0);
    EXPECT_LE(step, 3000);
  }
  // Into the run's own directory, whose outputs are cut back to the checkpoint's step and carried on.
  const Result again = run("run --restart " + kept.front() + " --threads 1 --quiet");
  ASSERT_EQ(again.status, 0) << again.output;
  EXPECT_EQ(read_text(out / "events.csv"), read_text(whole / "events.csv"));
  EXPECT_EQ(summary_results(out), summary_results(whole));
  expect_same_snapshots(out, whole);
}

// SIGKILL at random moments, also while a checkpoint or a snapshot is being written: the newest checkpoint file
// is always complete, the snapshots up to it readable, and the run continued from it ends in the same bits. The
// 20 runs go side by side (most of a run's wall time is MPI's start, spent waiting), each killed a random time
// after its first checkpoint appeared, while it writes one every 20 steps and a snapshot every 20.
TEST_F(Checkpoint, AKilledRunLeavesACompleteCheckpointAtAnyMoment) {
  const std::vector<std::string> options = {"--steps", "400", "--set", "output.snapshot_every=20", "--quiet"};
  const fs::path whole = dir_ / "whole";
  {
    std::vector<std::string> args = {"run", scene_.string(), "--out", whole.string()};
    args.insert(args.end(), options.begin(), options.end());
    int raw = 0;
    waitpid(spawn(args), &raw, 0);
    ASSERT_TRUE(WIFEXITED(raw) && WEXITSTATUS(raw) == 0);
  }
  const std::string h5 = (whole / "snapshots.h5").string();
  const std::vector<double> final_positions = numfrac::read_snapshot(h5, numfrac::snapshot_count(h5) - 1).position();
  const std::string events = read_text(whole / "events.csv");

  constexpr int kTrials = 20;
  std::mt19937 random(12345);
  std::vector<pid_t> child(kTrials);
  std::vector<fs::path> out(kTrials);
  std::vector<int> delay_ms(kTrials);
  for (int t = 0; t < kTrials; ++t) {
    out[t] = dir_ / ("killed_" + std::to_string(t));
    std::vector<std::string> args = {"run", scene_.string(), "--out", out[t].string(), "--checkpoint-every", "20"};
    args.insert(args.end(), options.begin(), options.end());
    child[t] = spawn(args);
    ASSERT_GT(child[t], 0);
    delay_ms[t] = std::uniform_int_distribution<int>(0, 250)(random);
  }
  // Each killed delay_ms after its first checkpoint (or left to finish, if it does first).
  std::vector<std::chrono::steady_clock::time_point> seen(kTrials);
  std::vector<bool> waiting(kTrials, true), found(kTrials, false);
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  for (int left = kTrials; left > 0 && std::chrono::steady_clock::now() < give_up;) {
    for (int t = 0; t < kTrials; ++t) {
      if (!waiting[t]) continue;
      const auto now = std::chrono::steady_clock::now();
      if (!found[t] && !newest_checkpoint(out[t]).empty()) {
        found[t] = true;
        seen[t] = now;
      }
      if (found[t] && now - seen[t] >= std::chrono::milliseconds(delay_ms[t])) {
        kill(child[t], SIGKILL);
        waitpid(child[t], nullptr, 0);
        waiting[t] = false;
        --left;
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  for (int t = 0; t < kTrials; ++t)
    if (waiting[t]) {
      kill(child[t], SIGKILL);
      waitpid(child[t], nullptr, 0);
      ADD_FAILURE() << "run " << t << " wrote no checkpoint within a minute";
    }
  // Every newest checkpoint reads (format, checksums), and the restarts, side by side, end in the same bits.
  std::vector<pid_t> restart(kTrials, -1);
  for (int t = 0; t < kTrials; ++t) {
    const std::string checkpoint = newest_checkpoint(out[t]);
    ASSERT_FALSE(checkpoint.empty());
    EXPECT_NO_THROW(numfrac::read_checkpoint_file(checkpoint)) << checkpoint;
    restart[t] = spawn({"run", "--restart", checkpoint, "--quiet"});
  }
  for (int t = 0; t < kTrials; ++t) {
    int raw = 0;
    waitpid(restart[t], &raw, 0);
    ASSERT_TRUE(WIFEXITED(raw) && WEXITSTATUS(raw) == 0) << "restart of run " << t << " failed";
    const std::string file = (out[t] / "snapshots.h5").string();
    EXPECT_EQ(numfrac::snapshot_count(file), numfrac::snapshot_count(h5)) << "run " << t;
    EXPECT_EQ(numfrac::read_snapshot(file, numfrac::snapshot_count(file) - 1).position(), final_positions)
        << "run " << t;
    EXPECT_EQ(read_text(out[t] / "events.csv"), events) << "run " << t;
  }
}

}  // namespace

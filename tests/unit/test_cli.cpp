// The numfrac command line end to end: run and check on a small scene, the output files, --set, and the
// exit codes and messages for bad input.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "io/snapshot_writer.hpp"
#include "numfrac/version.hpp"
#include "support/command.hpp"
#include "support/scene_text.hpp"

namespace fs = std::filesystem;

namespace {

using Result = numfrac::testing::CommandResult;
Result run(const std::string& arguments) { return numfrac::testing::run_numfrac(arguments); }

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("numfrac_cli_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    scene_ = dir_ / "plate.toml";
    using namespace numfrac::testing;
    const std::string hole = "subtract = [ { type = \"disc\", center = [0.5, 0.2], radius = 0.12 } ]\n";
    std::ofstream(scene_) << "dimension = 2\ngravity = [0.0, -9.81]\n" + ice("1.0e9", "0.3", "damping = 10.0\n") +
                                 lattice_table("triangular", "0.1") + box_geometry("0.0, 0.0", "1.0, 0.4", hole) +
                                 fixed_group("clamp", "-1.0, -1.0", "0.05, 1.0") + auto_steps(60) +
                                 "[output]\nsnapshot_every = 20\n";
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_, scene_;
};

TEST_F(Cli, RunWritesCompleteOutput) {
  const fs::path out = dir_ / "out";
  const Result r = run("run " + scene_.string() + " --out " + out.string() + " --threads 1");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("Output: "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("ParaView"), std::string::npos) << r.output;
  for (const char* f : {"snapshots.h5", "snapshots.xdmf", "diagnostics.csv", "summary.json"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  EXPECT_FALSE(fs::exists(out / "summary.json.tmp"));
  const std::string summary = read_text(out / "summary.json");
  for (const char* key : {"\"particles\"", "\"bonds\"", "\"bonds_broken\"", "\"steps\": 60", "\"dt\"",
                          "\"wall_seconds\"", "\"ns_per_particle_step\"", "\"bytes_per_particle\"", "\"energy\"",
                          "\"relative_imbalance\"", "\"status\": \"completed\""})
    EXPECT_NE(summary.find(key), std::string::npos) << key << " missing from\n" << summary;
  EXPECT_NE(summary.find(std::string("\"numfrac_version\": \"") + numfrac::kVersion + "\""), std::string::npos)
      << summary;
  // Snapshots at steps 0, 20, 40 and the final state at 60.
  EXPECT_EQ(numfrac::snapshot_count((out / "snapshots.h5").string()), 4u);
  const numfrac::SnapshotData last = numfrac::read_snapshot((out / "snapshots.h5").string(), 3);
  EXPECT_EQ(last.step, 60);
  const std::string csv = read_text(out / "diagnostics.csv");
  EXPECT_EQ(csv.rfind("step,time,", 0), 0u);
  EXPECT_NE(csv.find("seconds_bonds"), std::string::npos);
}

// probes.csv has a row at each probe's interval and one at the run's last step (the state diagnostics.csv's
// last row reports), whatever the interval.
TEST_F(Cli, ProbesWriteARowAtTheLastStep) {
  std::ofstream(scene_, std::ios::app) << "[probes.tip]\nregion = { type = \"box\", min = [0.8, 0.0], max = [1.1, "
                                          "0.5] }\nevery = 25\n[probes.all]\nregion = { type = \"box\", min = "
                                          "[-1.0, -1.0], max = [2.0, 2.0] }\nevery = 7\n";
  const fs::path out = dir_ / "out";
  const Result r = run("run " + scene_.string() + " --out " + out.string() + " --threads 1 --steps 60 --quiet");
  ASSERT_EQ(r.status, 0) << r.output;
  std::istringstream probes(read_text(out / "probes.csv"));
  std::string line;
  std::getline(probes, line);  // the header
  std::vector<std::string> steps;
  std::string last;
  while (std::getline(probes, line)) {
    steps.push_back(line.substr(0, line.find(',')));
    last = line;
  }
  const std::vector<std::string> expected = {"0", "7", "14", "21", "25", "28", "35", "42", "49", "50", "56", "59"};
  EXPECT_EQ(steps, expected);
  EXPECT_EQ(last.find("nan"), std::string::npos) << "every probe measures at the last step: " << last;
  std::istringstream diagnostics(read_text(out / "diagnostics.csv"));
  std::string diagnostics_last;
  while (std::getline(diagnostics, line)) diagnostics_last = line;
  EXPECT_EQ(diagnostics_last.substr(0, diagnostics_last.find(',')), "59");
}

TEST_F(Cli, StepsAndSetOverrideTheScene) {
  const fs::path out = dir_ / "out";
  const Result r = run("run " + scene_.string() + " --out " + out.string() + " --steps 7 --quiet --set " +
                       "output.snapshots=false --set materials.ice.young=2e9");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(read_text(out / "summary.json").find("\"steps\": 7"), std::string::npos);
  EXPECT_FALSE(fs::exists(out / "snapshots.h5"));
}

TEST_F(Cli, CheckReportsWhatTheSceneMakes) {
  const Result r = run("check " + scene_.string());
  ASSERT_EQ(r.status, 0) << r.output;
  for (const char* line : {"particles", "bonds", "memory", "bytes/particle", "critical dt", "rotations held",
                           "Gershgorin", "dt ", "ms/step"})
    EXPECT_NE(r.output.find(line), std::string::npos) << line << " missing from\n" << r.output;
}

TEST_F(Cli, BadSceneIsOneClearErrorAndExitTwo) {
  std::ofstream(dir_ / "bad.toml") << read_text(scene_) << "[extra]\nvalue = 1\n";
  const Result r = run("check " + (dir_ / "bad.toml").string());
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("bad.toml:"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("'extra'"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("unknown key"), std::string::npos) << r.output;
}

// A periodic edge that is not a whole number of lattice cells (docs/models/periodic.md): exit 2, one message
// naming the key and the lengths that would fit.
TEST_F(Cli, PeriodicEdgeThatDoesNotTileIsExitTwo) {
  std::string text = read_text(std::string(NUMFRAC_SOURCE_DIR) + "/scenes/periodic_shear_2d.toml");
  text.replace(text.find("0.08660254037844385"), 19, "0.09");
  std::ofstream(dir_ / "bad_periodic.toml") << text;
  const Result r = run("check " + (dir_ / "bad_periodic.toml").string());
  EXPECT_EQ(r.status, 2) << r.output;
  for (const char* part : {"bad_periodic.toml:", "'geometry.shape'", "periodic axis y", "0.08660254038 m (5 cells)"})
    EXPECT_NE(r.output.find(part), std::string::npos) << part << " missing from\n" << r.output;
}

TEST_F(Cli, MissingSceneFileNamesIt) {
  const Result r = run("run " + (dir_ / "nowhere.toml").string());
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("nowhere.toml"), std::string::npos) << r.output;
}

TEST_F(Cli, VersionIsTheProjects) {
  const Result r = run("--version");
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(r.output, std::string("numfrac ") + numfrac::kVersion + "\n");
}

// Exit status 2, the input error's (a crash or a missing executable would also be non-zero), and the message
// says what was wrong.
TEST_F(Cli, BadCommandLineFails) {
  for (const auto& [arguments, message] : std::vector<std::pair<std::string, std::string>>{
           {"run", "scene is required"},
           {"run " + scene_.string() + " --steps -3", "--steps: expected a positive integer, got '-3'"},
           {"run " + scene_.string() + " --steps 0", "--steps: expected a positive integer, got '0'"},
           {"run " + scene_.string() + " --threads 2.5", "--threads: expected a positive integer, got '2.5'"},
           {"frobnicate", "unknown command 'frobnicate'; the commands are run, check"},
           {"run " + scene_.string() + " --out \"\"", "--out: expected a directory, got an empty name"},
           {"run " + scene_.string() + " --out /etc/passwd/run", "/etc/passwd exists and is not a directory"}}) {
    const Result bad = run(arguments);
    EXPECT_EQ(bad.status, 2) << arguments << ": " << bad.output;
    EXPECT_NE(bad.output.find(message), std::string::npos) << arguments << ": " << bad.output;
  }
  const Result r = run("run " + scene_.string() + " --set nonsense");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("--set"), std::string::npos) << r.output;
}

// A step count beyond any integer and a word for a count are one short message (not the validator's 309-digit
// range), exit 2; more threads than processors run, with a warning that they share cores.
TEST_F(Cli, HugeOrWordStepCountsAreOneShortMessageAndTooManyThreadsAWarning) {
  for (const std::string steps : {"99999999999999999999", "abc"}) {
    const Result r = run("run " + scene_.string() + " --steps " + steps + " --out " + (dir_ / "bad").string());
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_NE(r.output.find("--steps: expected a positive integer, got '" + steps + "'"), std::string::npos)
        << r.output;
    EXPECT_LT(r.output.size(), 200u) << r.output;
  }
  const unsigned threads = 2 * std::max(1u, std::thread::hardware_concurrency());
  const Result r = run("run " + scene_.string() + " --threads " + std::to_string(threads) + " --steps 2 --out " +
                       (dir_ / "threads").string() + " --quiet");
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("--threads " + std::to_string(threads) + " is more than the"), std::string::npos) << r.output;
}

// More steps than a run can count (t = step * dt exact to 2^53 steps) is an input error before any output.
TEST_F(Cli, EndTimeBeyondCountableStepsIsAnInputError) {
  std::string text = read_text(scene_);
  text.replace(text.find("steps = 60"), 10, "end_time = 1e300");
  const fs::path scene = dir_ / "forever.toml", out = dir_ / "forever";
  std::ofstream(scene) << text;
  const Result r = run("run " + scene.string() + " --out " + out.string() + " --quiet");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("key 'time.end_time': end_time / dt"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("more than the 2^53"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out / "summary.json"));
}

TEST_F(Cli, UnstableRunStopsWithExitThreeAndKeepsOutput) {
  const fs::path out = dir_ / "out";
  // 50 times the default step is far past the critical step.
  const Result r =
      run("run " + scene_.string() + " --out " + out.string() + " --steps 400 --set time.dt=0.002 --quiet");
  EXPECT_EQ(r.status, 3) << r.output;
  EXPECT_NE(r.output.find("unstable at step"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("particle "), std::string::npos) << r.output;
  EXPECT_NE(read_text(out / "summary.json").find("\"status\": \"unstable\""), std::string::npos);
}

// SIGTERM (what Slurm sends at the time limit) ends the run after the current step, with a final snapshot and a
// complete summary, and exit status 128 + 15.
// Whether process `pid` catches signal `sig` (its SigCgt mask in /proc).
bool catches(pid_t pid, int sig) {
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(status, line);)
    if (line.rfind("SigCgt:", 0) == 0) return (std::stoull(line.substr(7), nullptr, 16) >> (sig - 1)) & 1u;
  return false;
}

// Starts `numfrac run SCENE --out OUT` for many steps; returns its pid (or -1).
pid_t spawn_long_run(const std::string& scene, const std::string& out_dir) {
  const std::string exe = NUMFRAC_EXECUTABLE;
  std::vector<std::string> args = {exe, "run", scene, "--out", out_dir, "--steps", "100000000", "--quiet"};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawn(&pid, exe.c_str(), nullptr, nullptr, argv.data(), environ) != 0) return -1;
  return pid;
}

// A signal the moment the handlers are in place (before the scene is read and the body built) and a second
// one right after: the run stops before its first step and still writes its state and summary whole.
TEST_F(Cli, EarlyAndRepeatedSignalsStillWriteTheSummary) {
  for (const int sig : {SIGTERM, SIGHUP, SIGUSR1}) {
    const fs::path out = dir_ / ("early_" + std::to_string(sig));
    const pid_t pid = spawn_long_run(scene_.string(), out.string());
    ASSERT_GT(pid, 0);
    for (int k = 0; k < 5000 && !catches(pid, sig); ++k) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    ASSERT_TRUE(catches(pid, sig)) << "signal " << sig << " never caught";
    kill(pid, sig);
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    kill(pid, sig);
    int raw = 0;
    waitpid(pid, &raw, 0);
    ASSERT_TRUE(WIFEXITED(raw)) << "signal " << sig << " killed the run";
    EXPECT_EQ(WEXITSTATUS(raw), sig == SIGUSR1 ? 99 : 128 + sig);  // SIGUSR1: checkpoint written, requeue
    const std::string summary = read_text(out / "summary.json");
    EXPECT_NE(summary.find("\"status\": \"interrupted\""), std::string::npos) << summary;
    EXPECT_NE(summary.find("\"steps\": 0"), std::string::npos) << summary;
  }
}

TEST_F(Cli, SigtermWritesFinalStateAndSummary) {
  const fs::path out = dir_ / "out";
  const std::string exe = NUMFRAC_EXECUTABLE, scene = scene_.string(), out_dir = out.string();
  std::vector<std::string> args = {exe, "run", scene, "--out", out_dir, "--steps", "100000000", "--quiet"};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  ASSERT_EQ(posix_spawn(&pid, exe.c_str(), nullptr, nullptr, argv.data(), environ), 0);
  // Wait until the run loop is writing diagnostics, then stop it.
  for (int k = 0; k < 300 && !fs::exists(out / "diagnostics.csv"); ++k)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  kill(pid, SIGTERM);
  int raw = 0;
  waitpid(pid, &raw, 0);
  ASSERT_TRUE(WIFEXITED(raw));
  EXPECT_EQ(WEXITSTATUS(raw), 143);
  const std::string summary = read_text(out / "summary.json");
  EXPECT_NE(summary.find("\"status\": \"interrupted\""), std::string::npos) << summary;
  const std::size_t n = numfrac::snapshot_count((out / "snapshots.h5").string());
  ASSERT_GE(n, 2u);
  EXPECT_GT(numfrac::read_snapshot((out / "snapshots.h5").string(), n - 1).step, 0);
}

}  // namespace

// The shipped several-body scene: check lists each body; run writes per-body totals in summary.json. Before
// the ball reaches the block (100 steps, 29 us) its centre of mass moves at exactly its v0 = (0, -5) m/s: the
// spin about the centre of mass adds no momentum, and the bonds' forces cancel.
TEST_F(Cli, SeveralBodiesAreListedAndTotalledPerBody) {
  const std::string scene = std::string(NUMFRAC_SOURCE_DIR) + "/scenes/ball_on_block_2d.toml";
  const Result check = run("check " + scene + " --threads 1");
  ASSERT_EQ(check.status, 0) << check.output;
  EXPECT_NE(check.output.find("body         ball: 161 particles (global ids 0 to 160), 437 bonds"), std::string::npos)
      << check.output;
  EXPECT_NE(check.output.find("body         block: 383 particles (global ids 161 to 543), 1068 bonds"),
            std::string::npos)
      << check.output;
  const fs::path out = dir_ / "out";
  const Result r = run("run " + scene + " --out " + out.string() + " --steps 100 --quiet --threads 1 --set " +
                       "output.snapshots=false");
  ASSERT_EQ(r.status, 0) << r.output;
  const std::string summary = read_text(out / "summary.json");
  const std::size_t ball = summary.find("\"ball\": {");
  ASSERT_NE(ball, std::string::npos) << summary;
  EXPECT_EQ(summary.find("\"particles\": 161", ball), summary.find("\"particles\"", ball)) << summary;
  const std::size_t x = summary.find("\"x\": ", ball), y = summary.find("\"y\": ", ball);
  ASSERT_NE(y, std::string::npos) << summary;
  EXPECT_NEAR(std::stod(summary.substr(x + 5)), 0.0, 1e-12) << summary;
  EXPECT_NEAR(std::stod(summary.substr(y + 5)), -5.0, 1e-12) << summary;
}

// A full disk (here: a file size limit, RLIMIT_FSIZE, which fails writes with EFBIG as ENOSPC would, or
// /dev/full) never leaves a partial row in a CSV output nor an empty snapshots.h5, and the error names the file.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "io/snapshot_writer.hpp"
#include "io/text_output.hpp"
#include "support/scene_text.hpp"

namespace numfrac {
namespace {

namespace fs = std::filesystem;

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Every line ends in '\n' and has `columns` cells.
void expect_whole_rows(const std::string& text, std::size_t columns) {
  ASSERT_FALSE(text.empty());
  EXPECT_EQ(text.back(), '\n') << "partial last row: ..." << text.substr(text.size() > 80 ? text.size() - 80 : 0);
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);)
    EXPECT_EQ(static_cast<std::size_t>(std::count(line.begin(), line.end(), ',')) + 1, columns) << line;
}

class DiskFull : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("numfrac_diskfull_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

// Limits this process's file sizes to `bytes` (writes beyond fail with EFBIG instead of raising SIGXFSZ) for
// the scope.
class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes) {
    getrlimit(RLIMIT_FSIZE, &saved_);
    previous_ = signal(SIGXFSZ, SIG_IGN);
    rlimit limit = saved_;
    limit.rlim_cur = bytes;
    setrlimit(RLIMIT_FSIZE, &limit);
  }
  ~FileSizeLimit() {
    setrlimit(RLIMIT_FSIZE, &saved_);
    signal(SIGXFSZ, previous_);
  }

 private:
  rlimit saved_{};
  void (*previous_)(int) = nullptr;
};

TEST_F(DiskFull, CsvRowThatDoesNotFitIsUndoneAndTheFileNamed) {
  const fs::path path = dir_ / "diagnostics.csv";
  std::string message;
  std::size_t written = 0;
  {
    const FileSizeLimit limit(1000);
    CsvWriter csv(path.string(), {"step", "time", "energy"});
    try {
      for (; written < 1000; ++written) csv.row({double(written), 1.0 / 3.0 * written, 0.1 + written});
    } catch (const std::runtime_error& e) {
      message = e.what();
    }
  }
  EXPECT_NE(message.find("diagnostics.csv: write failed"), std::string::npos) << message;
  EXPECT_NE(message.find("whole rows"), std::string::npos) << message;
  const std::string text = read_text(path);
  expect_whole_rows(text, 3);
  // The header and the rows that fitted, each of ~45 bytes: some, never all.
  EXPECT_GT(written, 5u);
  EXPECT_LE(text.size(), 1000u);
  EXPECT_EQ(static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n')), written + 1);
}

TEST_F(DiskFull, CsvOnAFullDeviceFailsAtTheHeaderAndLeavesTheDeviceAlone) {
  ASSERT_TRUE(fs::exists("/dev/full"));
  try {
    CsvWriter csv("/dev/full", {"step", "time"});
    ADD_FAILURE() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/dev/full: write failed"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(fs::is_character_file("/dev/full"));
}

TEST_F(DiskFull, SnapshotFileThatCannotHoldItsFirstSnapshotIsRemoved) {
  // Particles enough that the first snapshot needs far more than the limit (some 100 bytes each).
  Particles<2> p;
  const std::size_t n = 20000;
  p.resize(n);
  p.n_owned = n;
  for (std::size_t a = 0; a < n; ++a) {
    p.global_id[a] = static_cast<std::int64_t>(a);
    p.position[a] = p.initial_position[a] = Vec<2>{{0.01 * double(a), 0.0}};
    p.radius[a] = 0.005;
  }
  const SnapshotData s = make_snapshot(p, Bonds<2>{}, 0, 0.0);
  std::string message;
  {
    const FileSizeLimit limit(8192);
    try {
      SnapshotWriter writer(dir_.string());
      writer.write(s);
      writer.close();
    } catch (const std::runtime_error& e) {
      message = e.what();
    }
  }
  EXPECT_NE(message.find("snapshots.h5"), std::string::npos) << message;
  EXPECT_FALSE(fs::exists(dir_ / "snapshots.h5")) << fs::file_size(dir_ / "snapshots.h5") << " bytes left";
}

}  // namespace
}  // namespace numfrac

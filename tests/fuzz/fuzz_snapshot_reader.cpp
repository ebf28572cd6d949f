// libFuzzer target: the snapshot reader (io/snapshot_writer: snapshot_count, read_snapshot), what `numfrac
// fragments` reads, on HDF5 bytes written to a file in the temporary directory. Every input must end in
// snapshots or one std::runtime_error naming the file.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "io/snapshot_writer.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path =
      (std::filesystem::temp_directory_path() / ("numfrac_fuzz_snapshots_" + std::to_string(getpid()) + ".h5"))
          .string();
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return 0;
  const bool written = std::fwrite(data, 1, size, f) == size;
  if (std::fclose(f) != 0 || !written) return 0;
  try {
    const std::size_t count = numfrac::snapshot_count(path);
    for (std::size_t k = 0; k < count && k < 4; ++k) numfrac::read_snapshot(path, k);
  } catch (const std::runtime_error&) {
  }
  return 0;
}

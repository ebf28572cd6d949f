// libFuzzer targets: the particle-file reader (io/particle_file). fuzz_particle_file: CSV text, written to a
// file in TMPDIR (default /dev/shm, memory) that the reader opens by name as numfrac does; the first byte picks the
// dimension (bit 0) and the particle or the bond reader (bit 1). fuzz_particle_h5 (NUMFRAC_FUZZ_HDF5): the
// bytes after the first (bit 0: the dimension) describe the datasets (which of the six are present, their
// rank, dimensions, element type and values), written as a valid HDF5 file, so that the fuzzer explores
// numfrac's checks of shapes and values rather than libhdf5's parser of corrupt files (fuzz_snapshot_reader
// feeds raw bytes to libhdf5; docs/reliability.md). Every input must end in a particle set or one InputError.
#include <hdf5.h>
#include <unistd.h>

#include <cstring>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "io/particle_file.hpp"
#include "model/errors.hpp"

namespace {

// The file the reader opens: in TMPDIR when it is set, else in /dev/shm (memory, not a disk) where it exists.
std::string temporary_path(const char* extension) {
  std::error_code ec;
  const std::filesystem::path dir = std::getenv("TMPDIR") == nullptr && std::filesystem::is_directory("/dev/shm", ec)
                                        ? std::filesystem::path("/dev/shm")
                                        : std::filesystem::temp_directory_path();
  return (dir / ("numfrac_fuzz_" + std::to_string(getpid()) + extension)).string();
}

// libhdf5 keeps freed blocks on its free lists for reuse only up to a size limit; a file's metadata cache is
// larger, so every file created or opened took fresh pages and faulted them in, most of an execution's time.
// Unlimited free lists reuse it: the same library calls on the same files, without the page faults.
bool hdf5_free_lists_unlimited() { return H5set_free_list_limits(-1, -1, -1, -1, -1, -1) >= 0; }

bool write_file(const std::string& path, const std::uint8_t* data, std::size_t size) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return false;
  const bool ok = std::fwrite(data, 1, size, f) == size;
  return std::fclose(f) == 0 && ok;
}

// Consumes the fuzzer's bytes; zeros once they run out.
class Bytes {
 public:
  Bytes(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  std::uint8_t byte() { return at_ < size_ ? data_[at_++] : 0; }
  template <class T>
  T value() {
    T v{};
    unsigned char raw[sizeof(T)] = {};
    for (auto& b : raw) b = byte();
    std::memcpy(&v, raw, sizeof(T));
    return v;
  }

 private:
  const std::uint8_t* data_;
  std::size_t size_, at_ = 0;
};

// An HDF5 file with up to six datasets chosen by the bytes: present or not, rank 1 or 2 (rows 0..63, columns
// 0..4), doubles or 64-bit integers, values from the bytes (small integers or raw doubles, NaN and infinities
// included).
bool write_hdf5(const std::string& path, Bytes& in) {
  const hid_t file = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (file < 0) return false;
  for (const char* name : {"position", "radius", "material", "bonds", "velocity", "angular_velocity"}) {
    const std::uint8_t shape = in.byte();
    if (!(shape & 1)) continue;
    const int rank = (shape & 2) ? 2 : 1;
    const bool integer = shape & 4;
    const bool raw_values = shape & 8;
    const hsize_t dims[2] = {static_cast<hsize_t>(in.byte() % 64), static_cast<hsize_t>(in.byte() % 5)};
    const std::size_t count = dims[0] * (rank == 2 ? dims[1] : 1);
    const hid_t space = H5Screate_simple(rank, dims, nullptr);
    const hid_t dataset =
        H5Dcreate2(file, name, integer ? H5T_STD_I64LE : H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    if (integer) {
      std::vector<std::int64_t> values(count);
      for (auto& v : values) v = raw_values ? in.value<std::int64_t>() : static_cast<std::int8_t>(in.byte());
      if (count) H5Dwrite(dataset, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data());
    } else {
      std::vector<double> values(count);
      for (auto& v : values) v = raw_values ? in.value<double>() : 1e-3 * static_cast<std::int8_t>(in.byte());
      if (count) H5Dwrite(dataset, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data());
    }
    H5Dclose(dataset);
    H5Sclose(space);
  }
  return H5Fclose(file) >= 0;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const int dimension = (data[0] & 1) ? 3 : 2;
#ifdef NUMFRAC_FUZZ_HDF5
  const int kind = 2;
#else
  const int kind = (data[0] >> 1) & 1;  // 0: CSV particles, 1: CSV bonds
#endif
  static const std::string csv = temporary_path(".csv"), h5 = temporary_path(".h5");
  static const bool free_lists = hdf5_free_lists_unlimited();
  (void)free_lists;
  const std::string& path = kind == 2 ? h5 : csv;
  Bytes in(data + 1, size - 1);
  // The file is removed after each input, so that none is left in /dev/shm when the fuzzer exits (libFuzzer ends
  // an interrupted run with _Exit, past any handler at exit).
  const bool written = kind == 2 ? write_hdf5(path, in) : write_file(path, data + 1, size - 1);
  static const std::vector<std::string> materials{"rock", "ice"};
  if (written) {
    try {
      if (kind == 1) numfrac::read_bond_file(path, 16, "fuzz.toml: key 'packing.bonds'");
      else numfrac::read_particle_file(path, dimension, materials, "fuzz.toml: key 'packing.file'");
    } catch (const numfrac::InputError&) {
    }
  }
  std::remove(path.c_str());
  return 0;
}

// libFuzzer target: the checkpoint reader and restore (io/checkpoint_file, run/checkpoint). A checkpoint carries a
// checksum per table and string, so mutated raw bytes are refused by the checksum and never reach the checks
// behind it. Instead, a valid checkpoint of a small shattering disc (fracture, contacts, a wall) is written once;
// the fuzzer's bytes are a list of edits to its contents (drop, add or rename a table or string, reshape a
// table, change a word, a layout, a dataset's element type or rank, drop an attribute, change the format
// version or the counts), which are written as an HDF5 file whose checksums are recomputed (unless an edit
// spoils one), then read and restored into a freshly set-up simulation of the same scene, as `numfrac run
// --restart` does. Every input must end in a restored simulation or one InputError.
#include <hdf5.h>
#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "io/checkpoint_file.hpp"
#include "io/scene_reader.hpp"
#include "model/errors.hpp"
#include "partition/communicator.hpp"
#include "run/checkpoint.hpp"
#include "scene/builder.hpp"

namespace {

using namespace numfrac;

// About 40 particles of a brittle disc thrown at a wall: after 120 steps contacts touch and bonds have broken.
const char* kScene = R"(dimension = 2
[materials.rock]
density = 2600.0
young = 2.0e10
poisson = 0.2
tensile_strength = 5.0e6
shear_strength = 1.5e7
strength_disorder = 0.3
[lattice]
type = "triangular"
spacing = 0.08
thickness = 0.01
[geometry]
shape = { type = "disc", center = [0.0, 0.0], radius = 0.25 }
[fracture]
seed = 1
[contacts]
model = "linear"
restitution = 0.5
friction = 0.3
[walls.target]
point = [0.0, -0.295]
normal = [0.0, 1.0]
[groups.thrown]
region = { type = "disc", center = [0.0, 0.0], radius = 1.0 }
initial_velocity = [0.0, -40.0]
[time]
dt = "auto"
safety = 0.5
steps = 300
)";

// Consumes the fuzzer's bytes; zeros once they run out.
class Bytes {
 public:
  Bytes(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  bool done() const { return at_ >= size_; }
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

// How a table is written: its contents plus what an edit may spoil.
struct FuzzTable {
  CheckpointTable table;
  enum class Type { u64, f64, i32, string } type = Type::u64;
  int rank = 2;  // 1: the words as one row of a 1D dataset; 3: dims (rows, width, 1)
  bool layout_attribute = true, checksum_attribute = true, checksum_right = true;
};
struct FuzzString {
  std::string name, value;
  bool name_attribute = true, value_attribute = true, checksum_right = true;
};
struct FuzzFile {
  std::string format = "numfrac checkpoint";
  std::int64_t format_version = kCheckpointFormatVersion;
  std::int64_t extra_strings = 0, extra_tables = 0;  // added to the counts written
  std::vector<FuzzString> strings;
  std::vector<FuzzTable> tables;
};

void put_string(hid_t where, const std::string& name, const std::string& value) {
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, value.empty() ? 1 : value.size());
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t attr = H5Acreate2(where, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT);
  const std::string padded = value.empty() ? std::string(1, '\0') : value;
  if (attr >= 0) H5Awrite(attr, type, padded.data());
  H5Aclose(attr);
  H5Sclose(space);
  H5Tclose(type);
}
void put_int(hid_t where, const std::string& name, std::int64_t value) {
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t attr = H5Acreate2(where, name.c_str(), H5T_STD_I64LE, space, H5P_DEFAULT, H5P_DEFAULT);
  if (attr >= 0) H5Awrite(attr, H5T_NATIVE_INT64, &value);
  H5Aclose(attr);
  H5Sclose(space);
}

// The file is built in memory by libhdf5's core driver and its image written to `path` in one write: the same
// HDF5 file as one written through the default driver, without the many small writes and the file lock of it.
bool write_file(const std::string& path, const FuzzFile& f) {
  const hid_t access = H5Pcreate(H5P_FILE_ACCESS);
  H5Pset_fapl_core(access, 1 << 16, false);
  const hid_t file = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, access);
  H5Pclose(access);
  if (file < 0) return false;
  put_string(file, "format", f.format);
  put_int(file, "format_version", f.format_version);
  put_int(file, "strings", static_cast<std::int64_t>(f.strings.size()) + f.extra_strings);
  put_int(file, "tables", static_cast<std::int64_t>(f.tables.size()) + f.extra_tables);
  for (std::size_t s = 0; s < f.strings.size(); ++s) {
    const FuzzString& str = f.strings[s];
    const std::string key = "string_" + std::to_string(s);
    if (str.name_attribute) put_string(file, key + "_name", str.name);
    if (str.value_attribute) put_string(file, key, str.value);
    put_string(file, key + "_checksum", str.checksum_right ? text_hash(str.value) : std::string("0"));
  }
  for (std::size_t t = 0; t < f.tables.size(); ++t) {
    const FuzzTable& ft = f.tables[t];
    const CheckpointTable& table = ft.table;
    put_string(file, "table_" + std::to_string(t), table.name);
    // A name HDF5 cannot create (empty, or a path through a missing group) leaves the dataset out.
    if (H5Lexists(file, table.name.c_str(), H5P_DEFAULT) != 0) continue;
    const hsize_t words = table.values.size();
    hsize_t dims[3] = {static_cast<hsize_t>(table.total_rows), table.width, 1};
    if (ft.rank == 1) dims[0] = words;
    const hid_t space = H5Screate_simple(ft.rank, dims, nullptr);
    hid_t type = -1;
    switch (ft.type) {
      case FuzzTable::Type::u64: type = H5Tcopy(H5T_STD_U64LE); break;
      case FuzzTable::Type::f64: type = H5Tcopy(H5T_IEEE_F64LE); break;
      case FuzzTable::Type::i32: type = H5Tcopy(H5T_STD_I32LE); break;
      case FuzzTable::Type::string:
        type = H5Tcopy(H5T_C_S1);
        H5Tset_size(type, 8);
        break;
    }
    const hid_t dataset = H5Dcreate2(file, table.name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    if (dataset >= 0) {
      hsize_t held = 1;
      for (int d = 0; d < ft.rank; ++d) held *= dims[d];
      // The words written as the dataset's bits where its type holds them; other types get the words converted.
      if (held == words && words > 0) {
        if (ft.type == FuzzTable::Type::u64 || ft.type == FuzzTable::Type::string)
          H5Dwrite(dataset, ft.type == FuzzTable::Type::u64 ? H5T_NATIVE_UINT64 : type, H5S_ALL, H5S_ALL, H5P_DEFAULT,
                   table.values.data());
        else H5Dwrite(dataset, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, table.values.data());
      }
      if (ft.layout_attribute) put_string(dataset, "layout", table.layout);
      const std::uint64_t sum = checkpoint_rows_checksum(table.values.data(), table.rows(), table.width, 0);
      if (ft.checksum_attribute)
        put_string(dataset, "checksum", checkpoint_checksum_text(ft.checksum_right ? sum : ~sum));
      H5Dclose(dataset);
    }
    H5Tclose(type);
    H5Sclose(space);
  }
  bool written = H5Fflush(file, H5F_SCOPE_GLOBAL) >= 0;
  const ssize_t bytes = written ? H5Fget_file_image(file, nullptr, 0) : -1;
  std::vector<char> image(bytes > 0 ? static_cast<std::size_t>(bytes) : 0);
  written = bytes > 0 && H5Fget_file_image(file, image.data(), image.size()) == bytes;
  written = H5Fclose(file) >= 0 && written;
  if (!written) return false;
  std::FILE* out = std::fopen(path.c_str(), "wb");
  if (!out) return false;
  written = std::fwrite(image.data(), 1, image.size(), out) == image.size();
  return std::fclose(out) == 0 && written;
}

// A word an edit writes: small integers (indices near the tables' sizes), the limits, special doubles, or raw.
double interesting_word(Bytes& in, std::int64_t particles) {
  const std::uint8_t kind = in.byte();
  std::int64_t integer = 0;
  switch (kind % 8) {
    case 0: return in.value<double>();
    case 1: integer = static_cast<std::int8_t>(in.byte()); break;
    case 2: integer = particles + static_cast<std::int8_t>(in.byte()); break;
    case 3: integer = std::numeric_limits<std::int64_t>::max() - in.byte(); break;
    case 4: integer = std::numeric_limits<std::int64_t>::min() + in.byte(); break;
    case 5: return std::numeric_limits<double>::quiet_NaN();
    case 6: return (kind & 8 ? -1.0 : 1.0) * std::numeric_limits<double>::infinity();
    default: return (kind & 8 ? -1.0 : 1.0) * static_cast<double>(in.byte()) * 1e300;
  }
  double w = 0.0;
  std::memcpy(&w, &integer, sizeof w);
  return w;
}

void reshape(CheckpointTable& t, std::size_t rows, std::size_t width) {
  std::vector<double> values(rows * width, 0.0);
  for (std::size_t r = 0; r < std::min(rows, t.rows()); ++r)
    for (std::size_t c = 0; c < std::min(width, t.width); ++c) values[r * width + c] = t.values[r * t.width + c];
  t.values = std::move(values);
  t.width = width;
  t.total_rows = static_cast<std::int64_t>(rows);
}

void edit(FuzzFile& f, Bytes& in, std::int64_t particles) {
  const std::uint8_t op = in.byte();
  const std::size_t pick = in.byte();
  FuzzTable* table = f.tables.empty() ? nullptr : &f.tables[pick % f.tables.size()];
  FuzzString* str = f.strings.empty() ? nullptr : &f.strings[pick % f.strings.size()];
  switch (op % 16) {
    case 0:
      if (table) f.tables.erase(f.tables.begin() + static_cast<std::ptrdiff_t>(pick % f.tables.size()));
      break;
    case 1:
      if (str) f.strings.erase(f.strings.begin() + static_cast<std::ptrdiff_t>(pick % f.strings.size()));
      break;
    case 2:  // a copy of a table, under its own or another name
      if (table) {
        FuzzTable copy = *table;
        if (in.byte() & 1) copy.table.name += "_extra";
        f.tables.push_back(std::move(copy));
      }
      break;
    case 3:  // a copy of a string
      if (str) f.strings.push_back(*str);
      break;
    case 4:  // reshape: rows and width each near their value
      if (table) {
        const auto rows = static_cast<std::int64_t>(table->table.rows()) + static_cast<std::int8_t>(in.byte()) % 4;
        const auto width = static_cast<std::int64_t>(table->table.width) + static_cast<std::int8_t>(in.byte()) % 4;
        reshape(table->table, static_cast<std::size_t>(std::max<std::int64_t>(rows, 0)),
                static_cast<std::size_t>(std::max<std::int64_t>(width, 0)));
      }
      break;
    case 5:  // one word
    case 6:
    case 7:
      if (table && !table->table.values.empty()) {
        const std::size_t at = in.value<std::uint16_t>() % table->table.values.size();
        table->table.values[at] = interesting_word(in, particles);
      }
      break;
    case 8:  // its layout: cut, grown, or another table's
      if (table) {
        std::string& layout = table->table.layout;
        const std::uint8_t how = in.byte();
        if (how % 3 == 0) layout.resize(layout.size() * (how >> 2) / 64);
        else if (how % 3 == 1) layout += static_cast<char>(in.byte());
        else layout = f.tables[in.byte() % f.tables.size()].table.layout;
      }
      break;
    case 9:  // its name: cut, or another table's
      if (table) {
        std::string& name = table->table.name;
        const std::uint8_t how = in.byte();
        if (how & 1) name.resize(name.size() * (how >> 1) / 128);
        else name = f.tables[in.byte() % f.tables.size()].table.name;
      }
      break;
    case 10:
      if (table) {
        const std::uint8_t how = in.byte();
        table->type = static_cast<FuzzTable::Type>(how % 4);
        table->rank = 1 + (how >> 2) % 3;
      }
      break;
    case 11:
      if (table) {
        const std::uint8_t how = in.byte();
        table->layout_attribute = how & 1;
        table->checksum_attribute = how & 2;
        table->checksum_right = how & 4;
      }
      break;
    case 12:  // a string's value: cut, grown, or another string's
      if (str) {
        const std::uint8_t how = in.byte();
        if (how % 3 == 0) str->value.resize(str->value.size() * (how >> 2) / 64);
        else if (how % 3 == 1) str->value += static_cast<char>(in.byte());
        else str->value = f.strings[in.byte() % f.strings.size()].value;
      }
      break;
    case 13:
      if (str) {
        const std::uint8_t how = in.byte();
        str->name_attribute = how & 1;
        str->value_attribute = how & 2;
        str->checksum_right = how & 4;
      }
      break;
    case 14:
      f.format_version = static_cast<std::int8_t>(in.byte());
      if (in.byte() & 1) f.format = "numfrac checkpoinT";
      break;
    default:
      f.extra_strings = static_cast<std::int8_t>(in.byte()) % 3;
      f.extra_tables = static_cast<std::int8_t>(in.byte()) % 3;
      break;
  }
}

struct Fixture {
  MpiSession mpi{nullptr, nullptr};
  Communicator comm = mpi.world();
  Scene scene = read_scene_text(kScene, "fuzz.toml");
  Body<2> body = build_body<2>(scene);
  double dt = 0.0;
  FuzzFile base;
  std::int64_t particles = 0;
  std::string path;

  Fixture() {
    // libhdf5 keeps freed blocks on its free lists for reuse only up to a size limit; a file's metadata cache is
    // larger, so every file written and read took fresh pages and faulted them in. Unlimited free lists reuse it.
    H5set_free_list_limits(-1, -1, -1, -1, -1, -1);
    // One thread: the fuzzer is one process on one core, and threads spinning at a barrier on a loaded machine
    // stalled the set-up's run past the timeout. Reading and restoring do not depend on the thread count.
    omp_set_num_threads(1);
    // In TMPDIR when it is set, else in /dev/shm (memory, not a disk) where it exists.
    std::error_code ec;
    const std::filesystem::path temp = std::getenv("TMPDIR") == nullptr && std::filesystem::is_directory("/dev/shm", ec)
                                           ? std::filesystem::path("/dev/shm")
                                           : std::filesystem::temp_directory_path();
    const std::string stem = (temp / ("numfrac_fuzz_" + std::to_string(getpid()))).string();
    const std::string dir = stem + ".setup";
    std::filesystem::create_directories(dir);
    path = stem + ".checkpoint.h5";
    Simulation<2> sim(scene, body);
    const StepBound bound = sim.step_bound(false);
    dt = 0.5 * std::min(critical_step_of(bound.gershgorin), bound.contact);
    sim.set_dt(dt);
    for (int s = 0; s < 120; ++s) sim.step(s % 10 == 0);
    CheckpointRun run{kScene, "fuzz.toml", "", 300};
    const std::string written = write_checkpoint(sim, comm, dir, run, 1);
    const CheckpointContents c = read_checkpoint_file(written);
    std::filesystem::remove_all(dir);
    for (const auto& [name, value] : c.strings) base.strings.push_back({name, value});
    for (const CheckpointTable& t : c.tables) base.tables.push_back({t});
    particles = static_cast<std::int64_t>(sim.total_particles());
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static Fixture* fixture = new Fixture();  // lives to the end of the process, as MPI must
  FuzzFile f = fixture->base;
  Bytes in(data, size);
  for (int edits = 0; edits < 8 && !in.done(); ++edits) edit(f, in, fixture->particles);
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  // The file is removed after each input, so that none is left in /dev/shm when the fuzzer exits (libFuzzer ends
  // an interrupted run with _Exit, past any handler at exit).
  if (write_file(fixture->path, f)) {
    try {
      const CheckpointContents contents = read_checkpoint_file(fixture->path);
      Simulation<2> sim(fixture->scene, fixture->body);
      sim.set_dt(fixture->dt);
      restore_checkpoint(sim, fixture->comm, contents, fixture->path);
    } catch (const InputError&) {
    }
  }
  std::remove(fixture->path.c_str());
  return 0;
}

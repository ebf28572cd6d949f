#include "io/checkpoint_file.hpp"

#include <fcntl.h>
#include <hdf5.h>
#include <mpi.h>
#include <unistd.h>

#include <toml++/toml.h>
#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>

#include "io/hdf5_error.hpp"
#include "model/errors.hpp"

namespace numfrac {
namespace fs = std::filesystem;

namespace {

constexpr const char* kFormatName = "numfrac checkpoint";

// Owns an HDF5 identifier.
class Id {
 public:
  using Closer = herr_t (*)(hid_t);
  Id(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  Id(const Id&) = delete;
  Id& operator=(const Id&) = delete;
  ~Id() {
    if (id_ >= 0) closer_(id_);
  }
  hid_t get() const { return id_; }
  bool close() {
    const bool ok = id_ < 0 || closer_(id_) >= 0;
    id_ = -1;
    return ok;
  }

 private:
  hid_t id_;
  Closer closer_;
};

[[noreturn]] void write_failed(const std::string& file, const std::string& what) {
  const std::string detail = take_hdf5_error_detail();
  throw std::runtime_error(file + ": " + what + (detail.empty() ? "" : " (" + detail + ")"));
}
hid_t checked(hid_t id, const std::string& file, const std::string& what) {
  if (id < 0) write_failed(file, what);
  return id;
}
void check(herr_t status, const std::string& file, const std::string& what) {
  if (status < 0) write_failed(file, what);
}

// splitmix64: mixes a word so that the checksum sees every bit of every word.
std::uint64_t mix(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}
// A table's checksum: the sum (mod 2^64) over its rows of a hash of the row's global index and words, so that
// ranks can add their blocks' sums in any order.
std::uint64_t rows_checksum(const double* values, std::size_t rows, std::size_t width, std::int64_t first_row) {
  std::uint64_t sum = 0;
  for (std::size_t r = 0; r < rows; ++r) {
    std::uint64_t h = mix(static_cast<std::uint64_t>(first_row) + r);
    for (std::size_t c = 0; c < width; ++c) {
      std::uint64_t word = 0;
      std::memcpy(&word, values + r * width + c, sizeof word);
      h = mix(h ^ word);
    }
    sum += h;
  }
  return sum;
}

std::string hex(std::uint64_t x) {
  std::ostringstream o;
  o << std::hex << std::setw(16) << std::setfill('0') << x;
  return o.str();
}

void write_string(hid_t where, const std::string& name, const std::string& value, const std::string& file) {
  Id type(checked(H5Tcopy(H5T_C_S1), file, "cannot make a string type"), H5Tclose);
  check(H5Tset_size(type.get(), std::max<std::size_t>(value.size(), 1)), file, "cannot size a string type");
  Id space(checked(H5Screate(H5S_SCALAR), file, "cannot make a dataspace"), H5Sclose);
  Id attr(checked(H5Acreate2(where, name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), file,
                  "cannot create attribute " + name),
          H5Aclose);
  const std::string padded = value.empty() ? std::string(1, '\0') : value;
  check(H5Awrite(attr.get(), type.get(), padded.data()), file, "cannot write attribute " + name);
}

void write_int(hid_t where, const std::string& name, std::int64_t value, const std::string& file) {
  Id space(checked(H5Screate(H5S_SCALAR), file, "cannot make a dataspace"), H5Sclose);
  Id attr(checked(H5Acreate2(where, name.c_str(), H5T_STD_I64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT), file,
                  "cannot create attribute " + name),
          H5Aclose);
  check(H5Awrite(attr.get(), H5T_NATIVE_INT64, &value), file, "cannot write attribute " + name);
}

// Reading: every failure is the file's fault (a truncated, foreign or damaged file): InputError.
[[noreturn]] void bad_file(const std::string& file, const std::string& what) {
  const std::string detail = take_hdf5_error_detail();
  throw InputError(file + ": not a usable numfrac checkpoint: " + what + (detail.empty() ? "" : " (" + detail + ")"));
}

bool has_attribute(hid_t where, const std::string& name) { return H5Aexists(where, name.c_str()) > 0; }

std::string read_string(hid_t where, const std::string& name, const std::string& file) {
  if (!has_attribute(where, name)) bad_file(file, "attribute " + name + " is missing");
  Id attr(H5Aopen(where, name.c_str(), H5P_DEFAULT), H5Aclose);
  if (attr.get() < 0) bad_file(file, "cannot open attribute " + name);
  Id type(H5Aget_type(attr.get()), H5Tclose);
  if (type.get() < 0 || H5Tget_class(type.get()) != H5T_STRING || H5Tis_variable_str(type.get()) > 0)
    bad_file(file, "attribute " + name + " is not a fixed-length string");
  const std::size_t size = H5Tget_size(type.get());
  std::string value(size, '\0');
  if (H5Aread(attr.get(), type.get(), value.data()) < 0) bad_file(file, "cannot read attribute " + name);
  value.erase(std::find(value.begin(), value.end(), '\0'), value.end());
  return value;
}

std::int64_t read_int(hid_t where, const std::string& name, const std::string& file) {
  if (!has_attribute(where, name)) bad_file(file, "attribute " + name + " is missing");
  Id attr(H5Aopen(where, name.c_str(), H5P_DEFAULT), H5Aclose);
  Id space(H5Aget_space(attr.get()), H5Sclose);
  std::int64_t value = 0;
  if (attr.get() < 0 || space.get() < 0 || H5Sget_simple_extent_npoints(space.get()) != 1 ||
      H5Aread(attr.get(), H5T_NATIVE_INT64, &value) < 0)
    bad_file(file, "cannot read attribute " + name);
  return value;
}

void fsync_path(const std::string& path, bool directory) {
  const int fd = ::open(path.c_str(), directory ? O_RDONLY | O_DIRECTORY : O_RDONLY);
  if (fd < 0) throw std::runtime_error(path + ": cannot open to flush it to disk: " + std::strerror(errno));
  const bool ok = ::fsync(fd) == 0;
  const int err = errno;
  ::close(fd);
  if (!ok && !directory) throw std::runtime_error(path + ": cannot flush to disk: " + std::strerror(err));
}

CheckpointContents read_file(const std::string& path, bool with_tables,
                             const std::vector<CheckpointRowFilter>& filters = {}) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw InputError(path + ": no such checkpoint file");
  if (H5Fis_hdf5(path.c_str()) <= 0) bad_file(path, "not an HDF5 file (truncated or damaged?)");
  Id access(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
  H5Pset_file_locking(access.get(), false, true);
  Id file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, access.get()), H5Fclose);
  if (file.get() < 0) bad_file(path, "cannot open it as HDF5");
  const hid_t root = file.get();
  if (read_string(root, "format", path) != kFormatName)
    bad_file(path, "its format attribute is not '" + std::string(kFormatName) + "'");
  CheckpointContents c;
  c.format_version = read_int(root, "format_version", path);
  if (c.format_version != kCheckpointFormatVersion)
    throw InputError(path + ": checkpoint format version " + std::to_string(c.format_version) +
                     ", this numfrac reads " + std::to_string(kCheckpointFormatVersion));
  const std::int64_t strings = read_int(root, "strings", path), tables = read_int(root, "tables", path);
  for (std::int64_t s = 0; s < strings; ++s) {
    const std::string key = "string_" + std::to_string(s);
    const std::string name = read_string(root, key + "_name", path);
    const std::string value = read_string(root, key, path);
    if (read_string(root, key + "_checksum", path) != text_hash(value))
      bad_file(path, "string " + name + " fails its checksum");
    c.strings.emplace_back(name, value);
  }
  if (!with_tables) return c;
  for (std::int64_t t = 0; t < tables; ++t) {
    const std::string name = read_string(root, "table_" + std::to_string(t), path);
    const std::string where = "/" + name;
    if (H5Lexists(root, name.c_str(), H5P_DEFAULT) <= 0) bad_file(path, "dataset " + where + " is missing");
    Id dataset(H5Dopen2(root, name.c_str(), H5P_DEFAULT), H5Dclose);
    if (dataset.get() < 0) bad_file(path, "cannot open dataset " + where);
    CheckpointTable table;
    table.name = name;
    table.layout = read_string(dataset.get(), "layout", path);
    Id space(H5Dget_space(dataset.get()), H5Sclose);
    hsize_t dims[2] = {0, 0};
    if (space.get() < 0 || H5Sget_simple_extent_ndims(space.get()) != 2 ||
        H5Sget_simple_extent_dims(space.get(), dims, nullptr) < 0)
      bad_file(path, "dataset " + where + " is not a table of rows");
    // The writer stores every value (a contiguous dataset): fewer stored bytes than declared values is a
    // damaged or foreign file, refused before the declared size is allocated.
    if (dims[1] > 0 && dims[0] > std::numeric_limits<hsize_t>::max() / 8 / dims[1])
      bad_file(path, "dataset " + where + " declares more values than a file can hold");
    if (H5Dget_storage_size(dataset.get()) != dims[0] * dims[1] * 8)
      bad_file(path, "dataset " + where + " does not hold the " + std::to_string(dims[0]) + " x " +
                         std::to_string(dims[1]) + " 64-bit words it declares");
    table.total_rows = static_cast<std::int64_t>(dims[0]);
    table.width = static_cast<std::size_t>(dims[1]);
    const CheckpointRowFilter* filter = nullptr;
    for (const CheckpointRowFilter& f : filters)
      if (f.table == name) filter = &f;
    table.filtered = filter != nullptr;
    const std::string stored_checksum = read_string(dataset.get(), "checksum", path);
    auto verify = [&](std::uint64_t checksum) {
      if (stored_checksum != hex(checksum))
        bad_file(path, "dataset " + where + " fails its checksum (the file is damaged)");
    };
    if (!filter) {
      table.values.resize(static_cast<std::size_t>(dims[0] * dims[1]));
      if (!table.values.empty() &&
          H5Dread(dataset.get(), H5T_NATIVE_UINT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, table.values.data()) < 0)
        bad_file(path, "cannot read dataset " + where);
      verify(rows_checksum(table.values.data(), table.rows(), table.width, 0));
      c.tables.push_back(std::move(table));
      continue;
    }
    // Filtered: blocks of about 1 MiB of rows, each read by a hyperslab. A first pass adds up the checksum and
    // picks the rows; a second reads the blocks holding picked rows into storage of their exact size, so that
    // memory holds the kept rows and one block.
    const hsize_t block_rows = std::max<hsize_t>(1, (hsize_t{1} << 17) / std::max<hsize_t>(dims[1], 1));
    std::vector<double> block;
    auto read_block = [&](hsize_t first) {
      const hsize_t count[2] = {std::min(block_rows, dims[0] - first), dims[1]};
      const hsize_t start[2] = {first, 0};
      block.resize(static_cast<std::size_t>(count[0] * count[1]));
      Id memory(H5Screate_simple(2, count, nullptr), H5Sclose);
      if (memory.get() < 0 || H5Sselect_hyperslab(space.get(), H5S_SELECT_SET, start, nullptr, count, nullptr) < 0 ||
          H5Dread(dataset.get(), H5T_NATIVE_UINT64, memory.get(), space.get(), H5P_DEFAULT, block.data()) < 0)
        bad_file(path, "cannot read dataset " + where);
      return static_cast<std::size_t>(count[0]);
    };
    std::uint64_t checksum = 0;
    for (hsize_t first = 0; dims[1] > 0 && first < dims[0]; first += block_rows) {
      const std::size_t rows = read_block(first);
      checksum += rows_checksum(block.data(), rows, table.width, static_cast<std::int64_t>(first));
      for (std::size_t r = 0; r < rows; ++r)
        if (filter->keep(static_cast<std::int64_t>(first + r), block.data() + r * table.width, table.width))
          table.row_index.push_back(static_cast<std::int64_t>(first + r));
    }
    verify(checksum);
    table.row_index.shrink_to_fit();
    table.values.resize(table.row_index.size() * table.width);
    for (std::size_t k = 0; k < table.row_index.size();) {
      const hsize_t first = static_cast<hsize_t>(table.row_index[k]) / block_rows * block_rows;
      const std::size_t rows = read_block(first);
      for (; k < table.row_index.size() && static_cast<hsize_t>(table.row_index[k]) < first + rows; ++k)
        std::copy_n(block.data() + (static_cast<hsize_t>(table.row_index[k]) - first) * table.width, table.width,
                    table.values.begin() + static_cast<std::ptrdiff_t>(k * table.width));
    }
    c.tables.push_back(std::move(table));
  }
  return c;
}

}  // namespace

std::uint64_t checkpoint_rows_checksum(const double* values, std::size_t rows, std::size_t width,
                                       std::int64_t first_row) {
  return rows_checksum(values, rows, width, first_row);
}
std::string checkpoint_checksum_text(std::uint64_t checksum) { return hex(checksum); }

const std::string* CheckpointContents::string(const std::string& name) const {
  for (const auto& [key, value] : strings)
    if (key == name) return &value;
  return nullptr;
}

const double* CheckpointTable::find_row(std::int64_t index) const {
  if (!filtered)
    return index >= 0 && static_cast<std::size_t>(index) < rows() ? row(static_cast<std::size_t>(index)) : nullptr;
  const auto it = std::lower_bound(row_index.begin(), row_index.end(), index);
  return it != row_index.end() && *it == index ? row(static_cast<std::size_t>(it - row_index.begin())) : nullptr;
}

const CheckpointTable* CheckpointContents::table(const std::string& name) const {
  for (const CheckpointTable& t : tables)
    if (t.name == name) return &t;
  return nullptr;
}

std::string text_hash(const std::string& text) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (const unsigned char c : text) h = (h ^ c) * 0x100000001b3ull;
  return hex(h);
}

void write_checkpoint_file(const std::string& path, const CheckpointContents& contents, int mpi_comm_fortran) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const MPI_Comm comm = MPI_Comm_f2c(mpi_comm_fortran);
  int ranks = 1, rank = 0;
  MPI_Comm_size(comm, &ranks);
  MPI_Comm_rank(comm, &rank);
  const bool parallel = ranks > 1;
  const std::string temp = path + ".tmp";
  if (rank == 0) {
    std::error_code ec;
    fs::create_directories(fs::path(path).parent_path(), ec);
  }
  if (parallel) MPI_Barrier(comm);
  // Each table's checksum from every rank's block, summed over ranks (unsigned: modulo 2^64).
  std::vector<std::uint64_t> sums;
  for (const CheckpointTable& t : contents.tables)
    sums.push_back(rows_checksum(t.values.data(), t.rows(), t.width, t.row_offset));
  if (parallel && !sums.empty())
    MPI_Allreduce(MPI_IN_PLACE, sums.data(), static_cast<int>(sums.size()), MPI_UINT64_T, MPI_SUM, comm);
  {
    Id access(checked(H5Pcreate(H5P_FILE_ACCESS), temp, "cannot create a file access list"), H5Pclose);
    check(H5Pset_file_locking(access.get(), false, true), temp, "cannot disable file locking");
    Id transfer(checked(H5Pcreate(H5P_DATASET_XFER), temp, "cannot create a transfer list"), H5Pclose);
    if (parallel) {
      check(H5Pset_fapl_mpio(access.get(), comm, MPI_INFO_NULL), temp, "cannot set MPI-IO file access");
      check(H5Pset_dxpl_mpio(transfer.get(), H5FD_MPIO_COLLECTIVE), temp, "cannot set collective transfers");
    }
    Id file(checked(H5Fcreate(temp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, access.get()), temp, "cannot create"),
            H5Fclose);
    const hid_t root = file.get();
    write_string(root, "format", kFormatName, temp);
    write_int(root, "format_version", contents.format_version, temp);
    write_int(root, "strings", static_cast<std::int64_t>(contents.strings.size()), temp);
    write_int(root, "tables", static_cast<std::int64_t>(contents.tables.size()), temp);
    for (std::size_t s = 0; s < contents.strings.size(); ++s) {
      const std::string key = "string_" + std::to_string(s);
      write_string(root, key + "_name", contents.strings[s].first, temp);
      write_string(root, key, contents.strings[s].second, temp);
      write_string(root, key + "_checksum", text_hash(contents.strings[s].second), temp);
    }
    for (std::size_t t = 0; t < contents.tables.size(); ++t) {
      const CheckpointTable& table = contents.tables[t];
      write_string(root, "table_" + std::to_string(t), table.name, temp);
      const hsize_t dims[2] = {static_cast<hsize_t>(table.total_rows), static_cast<hsize_t>(table.width)};
      Id space(checked(H5Screate_simple(2, dims, nullptr), temp, "cannot make a dataspace"), H5Sclose);
      Id dataset(checked(H5Dcreate2(root, table.name.c_str(), H5T_STD_U64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT,
                                    H5P_DEFAULT),
                         temp, "cannot create dataset " + table.name),
                 H5Dclose);
      const hsize_t start[2] = {static_cast<hsize_t>(table.row_offset), 0};
      const hsize_t count[2] = {static_cast<hsize_t>(table.rows()), static_cast<hsize_t>(table.width)};
      Id memory(checked(H5Screate_simple(2, count, nullptr), temp, "cannot make a dataspace"), H5Sclose);
      if (table.rows() == 0 || table.width == 0) {
        check(H5Sselect_none(space.get()), temp, "cannot select rows");
        check(H5Sselect_none(memory.get()), temp, "cannot select rows");
      } else {
        check(H5Sselect_hyperslab(space.get(), H5S_SELECT_SET, start, nullptr, count, nullptr), temp,
              "cannot select rows");
      }
      const std::uint64_t none = 0;
      const void* data = table.values.empty() ? static_cast<const void*>(&none) : table.values.data();
      if (dims[0] * dims[1] > 0)
        check(H5Dwrite(dataset.get(), H5T_NATIVE_UINT64, memory.get(), space.get(), transfer.get(), data), temp,
              "cannot write dataset " + table.name + " (disk full?)");
      write_string(dataset.get(), "layout", table.layout, temp);
      write_string(dataset.get(), "checksum", hex(sums[t]), temp);
    }
    check(H5Fflush(root, H5F_SCOPE_GLOBAL), temp, "cannot flush (disk full?)");
    if (!file.close()) write_failed(temp, "cannot close (disk full?)");
  }
  // Complete on disk before it takes its name: a crash leaves the previous checkpoints and a .tmp at most.
  std::string problem;
  if (rank == 0) {
    try {
      fsync_path(temp, false);
      if (std::rename(temp.c_str(), path.c_str()) != 0)
        throw std::runtime_error(path + ": cannot rename " + temp + " into place: " + std::strerror(errno));
      fsync_path(fs::path(path).parent_path().string(), true);
    } catch (const std::exception& e) {
      problem = e.what();
    }
  }
  int failed = problem.empty() ? 0 : 1;
  if (parallel) MPI_Allreduce(MPI_IN_PLACE, &failed, 1, MPI_INT, MPI_MAX, comm);
  if (failed) throw std::runtime_error(problem.empty() ? path + ": rank 0 could not complete the checkpoint" : problem);
}

CheckpointContents read_checkpoint_file(const std::string& path) { return read_file(path, true); }
CheckpointContents read_checkpoint_file(const std::string& path, const std::vector<CheckpointRowFilter>& filters) {
  return read_file(path, true, filters);
}
CheckpointContents read_checkpoint_strings(const std::string& path) { return read_file(path, false); }

std::string checkpoint_path(const std::string& directory, std::int64_t step) {
  std::ostringstream o;
  o << "checkpoint_" << std::setw(12) << std::setfill('0') << step << ".h5";
  return (fs::path(directory) / o.str()).string();
}

void prune_checkpoints(const std::string& directory, int keep) {
  std::error_code ec;
  std::vector<std::string> found;
  for (const fs::directory_entry& e : fs::directory_iterator(directory, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("checkpoint_", 0) != 0) continue;
    if (name.size() > 7 && name.compare(name.size() - 7, 7, ".h5.tmp") == 0) fs::remove(e.path(), ec);
    else if (name.size() > 3 && name.compare(name.size() - 3, 3, ".h5") == 0) found.push_back(e.path().string());
  }
  std::sort(found.begin(), found.end());
  for (std::size_t k = 0; k + static_cast<std::size_t>(std::max(keep, 1)) < found.size(); ++k) fs::remove(found[k], ec);
}

namespace {

void flatten(const toml::table& table, const std::string& prefix, std::map<std::string, std::string>& out) {
  for (const auto& [key, node] : table) {
    const std::string name = prefix.empty() ? std::string(key.str()) : prefix + "." + std::string(key.str());
    if (const toml::table* sub = node.as_table()) {
      flatten(*sub, name, out);
    } else {
      std::ostringstream text;
      if (const toml::array* array = node.as_array()) text << *array;
      else node.visit([&](const auto& value) { text << value; });
      out[name] = text.str();
    }
  }
}

}  // namespace

std::vector<std::string> changed_toml_keys(const std::string& text_a, const std::string& text_b) {
  std::map<std::string, std::string> a, b;
  try {
    flatten(toml::parse(text_a), "", a);
    flatten(toml::parse(text_b), "", b);
  } catch (const toml::parse_error&) {
    return {"(the scene text does not parse)"};
  }
  std::vector<std::string> changed;
  for (const auto& [key, value] : a) {
    const auto it = b.find(key);
    if (it == b.end() || it->second != value) changed.push_back(key);
  }
  for (const auto& [key, value] : b)
    if (!a.count(key)) changed.push_back(key);
  std::sort(changed.begin(), changed.end());
  return changed;
}

std::vector<std::vector<double>> csv_rows_before(const std::string& path, const std::vector<std::string>& columns,
                                                 std::int64_t step) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return {};
  std::string header;
  if (!std::getline(in, header) || in.eof()) return {};
  std::string expected;
  for (std::size_t k = 0; k < columns.size(); ++k) expected += (k ? "," : "") + columns[k];
  if (header != expected) return {};
  std::vector<std::vector<double>> rows;
  std::string line;
  while (std::getline(in, line)) {
    if (in.eof()) break;  // no newline: a row cut short by a crash
    std::vector<double> row;
    const char* at = line.c_str();
    for (std::size_t k = 0; k < columns.size(); ++k) {
      char* end = nullptr;
      row.push_back(std::strtod(at, &end));
      if (end == at) break;
      at = *end == ',' ? end + 1 : end;
    }
    if (row.size() != columns.size() || !(row[0] < static_cast<double>(step))) break;
    rows.push_back(std::move(row));
  }
  return rows;
}

}  // namespace numfrac

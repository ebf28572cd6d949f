#include "io/particle_file.hpp"

#include <hdf5.h>

#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <system_error>

#include "io/hdf5_error.hpp"
#include "model/errors.hpp"
#include "scene/sizing.hpp"

namespace numfrac {
namespace {

namespace fs = std::filesystem;

std::string trim(const std::string& s) {
  const auto begin = s.find_first_not_of(" \t\r");
  if (begin == std::string::npos) return "";
  return s.substr(begin, s.find_last_not_of(" \t\r") - begin + 1);
}

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  for (std::string cell; std::getline(ss, cell, ',');) out.push_back(trim(cell));
  if (!line.empty() && line.back() == ',') out.push_back("");
  return out;
}

bool parse_number(const std::string& text, double& value) {
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  return ec == std::errc() && end == text.data() + text.size() && std::isfinite(value);
}

// Particle sizes and coordinates outside these are a corrupt or mistaken file, not a body (the scene reader
// takes the same radii): inside them cell lists and stiffnesses stay far from overflow.
constexpr double kRadiusMin = 1e-9, kRadiusMax = 1e6, kCoordinateMax = 1e9;  // m
bool radius_in_range(double r) { return r >= kRadiusMin && r <= kRadiusMax; }
const char* const kRadiusExpected = "a positive number (m) from 1e-9 to 1e6";

bool parse_index(const std::string& text, std::int64_t& value) {
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  return ec == std::errc() && end == text.data() + text.size();
}

// Reads the data rows of a CSV file: the header's column names, then each row's cells with its line number.
struct CsvTable {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::vector<long> line;
};

CsvTable read_csv(const std::string& path, const std::string& where) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw InputError(where + ": " + path + ": no such file (or not a regular file)");
  std::ifstream in(path);
  if (!in) throw InputError(where + ": " + path + ": cannot open for reading");
  CsvTable t;
  std::string text;
  long number = 0;
  while (std::getline(in, text)) {
    ++number;
    const std::string line = trim(text);
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> cells = split_csv(line);
    if (t.header.empty()) {
      t.header = cells;
      continue;
    }
    if (cells.size() != t.header.size())
      throw InputError(path + ":" + std::to_string(number) + ": " + std::to_string(cells.size()) +
                       " columns, the header has " + std::to_string(t.header.size()) + " (" + where + ")");
    t.rows.push_back(std::move(cells));
    t.line.push_back(number);
  }
  if (t.header.empty())
    throw InputError(where + ": " + path + ": empty file; expected a header line and one row per entry");
  return t;
}

int column(const CsvTable& t, const std::string& name, const std::string& path, const std::string& where,
           bool required) {
  for (std::size_t c = 0; c < t.header.size(); ++c)
    if (t.header[c] == name) return static_cast<int>(c);
  if (!required) return -1;
  std::string have;
  for (const auto& h : t.header) have += (have.empty() ? "" : ",") + h;
  throw InputError(path + ": the header has no column '" + name + "' (it has: " + have + "; " + where + ")");
}

// A particle's temperature (deg C) for ice's A(T): above absolute zero and at or below the melting point.
constexpr const char* kTemperatureExpected = "a number of degrees Celsius, -273.15 < T <= 0 (ice)";
bool temperature_in_range(double t) { return std::isfinite(t) && t > -273.15 && t <= 0.0; }

const char* const kAxes[] = {"x", "y", "z"};
const char* const kVelocityNames[] = {"vx", "vy", "vz"};
const char* const kSpinNames[] = {"wx", "wy", "wz"};

// Where a CSV particle file's header puts each column (-1: absent; velocity, spin: empty when absent).
struct CsvColumns {
  std::array<int, 3> axis{-1, -1, -1};
  int radius = -1, material = -1, temperature = -1;
  std::vector<int> velocity, spin;
};

CsvColumns csv_columns(const CsvTable& t, const std::string& path, int dimension, const std::string& where) {
  CsvColumns c;
  for (int k = 0; k < dimension; ++k) c.axis[k] = column(t, kAxes[k], path, where, true);
  if (dimension == 2 && column(t, "z", path, where, false) >= 0)
    throw InputError(path + ": a 2D scene reads x and y; the file has a 'z' column (" + where + ")");
  c.radius = column(t, "radius", path, where, true);
  c.material = column(t, "material", path, where, false);
  // The optional initial motion: velocity vx, vy(, vz) and angular velocity wz (2D) or wx, wy, wz (3D), each
  // all of its columns or none.
  if (dimension == 2)
    for (const char* name : {"vz", "wx", "wy"})
      if (column(t, name, path, where, false) >= 0)
        throw InputError(path + ": a 2D scene reads vx, vy and wz; the file has a '" + name + "' column (" + where +
                         ")");
  auto motion_columns = [&](const char* const* names_of, int first, const char* what) {
    std::vector<int> cols;
    std::string present, missing;
    for (int k = first; k < (first == 2 ? 3 : dimension); ++k) {
      cols.push_back(column(t, names_of[k], path, where, false));
      std::string& list = cols.back() >= 0 ? present : missing;
      list += (list.empty() ? "" : "', '") + std::string(names_of[k]);
    }
    if (!present.empty() && !missing.empty())
      throw InputError(path + ": the header has the " + what + " column(s) '" + present + "' but not '" + missing +
                       "' (give all of them or none; " + where + ")");
    if (present.empty()) cols.clear();
    return cols;
  };
  c.velocity = motion_columns(kVelocityNames, 0, "velocity");
  c.spin = motion_columns(kSpinNames, dimension == 2 ? 2 : 0, "angular velocity");
  c.temperature = column(t, "temperature", path, where, false);
  return c;
}

// One data row (file line `line`) appended to `set`.
void parse_csv_row(const std::vector<std::string>& row, long line, const CsvColumns& c, int dimension,
                   const std::vector<std::string>& names, const std::string& path, ParticleSet& set) {
  const std::string at = path + ":" + std::to_string(line) + ": ";
  Vec3 x{};
  for (int k = 0; k < dimension; ++k)
    if (!parse_number(row[c.axis[k]], x[k]) || std::abs(x[k]) > kCoordinateMax)
      throw InputError(at + "column '" + kAxes[k] + "': expected a number (m) within +-1e9, got '" + row[c.axis[k]] +
                       "'");
  double rad = 0.0;
  if (!parse_number(row[c.radius], rad) || !radius_in_range(rad))
    throw InputError(at + "column 'radius': expected " + kRadiusExpected + ", got '" + row[c.radius] + "'");
  set.position.push_back(x);
  set.radius.push_back(rad);
  auto read_motion = [&](const std::vector<int>& cols, const char* const* names_of, int first, const char* unit,
                         std::vector<Vec3>& into) {
    if (cols.empty()) return;
    Vec3 v{};
    for (std::size_t k = 0; k < cols.size(); ++k) {
      const int axis_k = first + static_cast<int>(k);
      if (!parse_number(row[static_cast<std::size_t>(cols[k])], v[axis_k]))
        throw InputError(at + "column '" + names_of[axis_k] + "': expected a finite number (" + unit + "), got '" +
                         row[static_cast<std::size_t>(cols[k])] + "'");
    }
    into.push_back(v);
  };
  read_motion(c.velocity, kVelocityNames, 0, "m/s", set.velocity);
  read_motion(c.spin, kSpinNames, dimension == 2 ? 2 : 0, "rad/s", set.angular_velocity);
  if (c.temperature >= 0) {
    double value = 0.0;
    if (!parse_number(row[static_cast<std::size_t>(c.temperature)], value) || !temperature_in_range(value))
      throw InputError(at + "column 'temperature': expected " + kTemperatureExpected + ", got '" +
                       row[static_cast<std::size_t>(c.temperature)] + "'");
    set.temperature.push_back(value);
  }
  if (c.material >= 0) {
    const std::string& m = row[c.material];
    std::int64_t index = -1;
    if (!parse_index(m, index)) {
      for (std::size_t k = 0; k < names.size(); ++k)
        if (names[k] == m) index = static_cast<std::int64_t>(k);
    }
    if (index < 0 || index >= static_cast<std::int64_t>(names.size())) {
      std::string list;
      for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
      throw InputError(at + "column 'material': '" + m + "' is neither a name in packing.materials (" + list +
                       ") nor an index 0.." + std::to_string(names.size() - 1) + " into it");
    }
    set.material.push_back(static_cast<std::uint16_t>(index));
  }
}

ParticleSet read_csv_particles(const std::string& path, int dimension, const std::vector<std::string>& names,
                               const std::string& where) {
  const CsvTable t = read_csv(path, where);
  const CsvColumns c = csv_columns(t, path, dimension, where);
  ParticleSet set;
  set.dimension = dimension;
  if (t.rows.empty()) throw InputError(path + ": no particle rows after the header (" + where + ")");
  for (std::size_t r = 0; r < t.rows.size(); ++r) parse_csv_row(t.rows[r], t.line[r], c, dimension, names, path, set);
  return set;
}

// A CSV file's header (the first line that is neither blank nor a '#' comment), its line number and the byte
// where the data after it begins.
struct CsvHead {
  CsvTable table;  // the header only
  long header_line = 0;
  std::uint64_t data_begin = 0, size = 0;
};

CsvHead read_csv_head(const std::string& path, const std::string& where) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw InputError(where + ": " + path + ": no such file (or not a regular file)");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(where + ": " + path + ": cannot open for reading");
  CsvHead h;
  h.size = static_cast<std::uint64_t>(fs::file_size(path, ec));
  std::string text;
  long number = 0;
  while (std::getline(in, text)) {
    ++number;
    const std::string line = trim(text);
    if (line.empty() || line[0] == '#') continue;
    h.table.header = split_csv(line);
    h.header_line = number;
    h.data_begin = in.eof() ? h.size : static_cast<std::uint64_t>(in.tellg());
    return h;
  }
  throw InputError(where + ": " + path + ": empty file; expected a header line and one row per entry");
}

// Calls line(text) for each line of the file whose first byte lies in [begin, end) (begin >= the data's start).
template <class F>
void for_csv_lines(const std::string& path, const CsvHead& h, std::uint64_t begin, std::uint64_t end, F&& line) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open for reading");
  std::uint64_t at = begin;
  if (begin > h.data_begin) {
    // A line that began before `begin` belongs to the part before.
    in.seekg(static_cast<std::streamoff>(begin - 1));
    char previous = '\n';
    in.get(previous);
    if (previous != '\n') {
      std::string skipped;
      std::getline(in, skipped);
    }
    at = in.eof() || !in ? h.size : static_cast<std::uint64_t>(in.tellg());
  } else {
    in.seekg(static_cast<std::streamoff>(begin));
  }
  std::string text;
  while (at < end && at < h.size && std::getline(in, text)) {
    line(text);
    at = in.eof() ? h.size : static_cast<std::uint64_t>(in.tellg());
  }
}

// One data line of a CSV particle file into `set` (blank and comment lines: nothing); false if it was not a row.
bool csv_particle_line(const std::string& text, long number, const CsvHead& h, const CsvColumns& c, int dimension,
                       const std::vector<std::string>& names, const std::string& path, const std::string& where,
                       ParticleSet& set) {
  const std::string line = trim(text);
  if (line.empty() || line[0] == '#') return false;
  const std::vector<std::string> cells = split_csv(line);
  if (cells.size() != h.table.header.size())
    throw InputError(path + ":" + std::to_string(number) + ": " + std::to_string(cells.size()) +
                     " columns, the header has " + std::to_string(h.table.header.size()) + " (" + where + ")");
  parse_csv_row(cells, number, c, dimension, names, path, set);
  return true;
}

// --- HDF5 ---

// " (HDF5: ...)" for a message, or "".
std::string hdf5_detail() {
  const std::string detail = take_hdf5_error_detail();
  return detail.empty() ? "" : " (HDF5: " + detail + ")";
}

struct Id {
  hid_t id;
  herr_t (*close)(hid_t);
  ~Id() {
    if (id >= 0) close(id);
  }
};

// A dataset's shape: rows, and columns (0 for a one-dimensional dataset); absent + optional = not exists.
struct H5Shape {
  bool exists = false;
  std::size_t rows = 0, columns = 0;
};

// `count` rows of the dataset (8-byte values) must fit in this machine's memory. The dimensions are the file's
// word, not its size (a chunked dataset that was never written takes no space): refuse what cannot fit before
// allocating it.
void check_fits(const H5Shape& shape, const char* name, std::size_t count, const std::string& path,
                const std::string& where) {
  const double bytes = static_cast<double>(count) * static_cast<double>(std::max<std::size_t>(shape.columns, 1)) * 8.0;
  const double memory = physical_memory_bytes();
  if (memory > 0.0 && bytes > memory)
    throw InputError(path + ": dataset '" + std::string(name) + "' declares " + std::to_string(count) +
                     (shape.columns ? " x " + std::to_string(shape.columns) : std::string()) + " values, " +
                     std::to_string(bytes / (1024.0 * 1024.0 * 1024.0)) + " GiB, more than this machine's " +
                     std::to_string(memory / (1024.0 * 1024.0 * 1024.0)) + " GiB of memory (" + where + ")");
}

// whole: the dataset is to be read at once, so one that cannot fit in memory is refused here, before any other
// check (a block or scan reads it in parts, each checked as it is read).
H5Shape h5_shape(hid_t file, const char* name, bool optional, const std::string& path, const std::string& where,
                 bool whole) {
  H5Shape shape;
  const htri_t exists = H5Lexists(file, name, H5P_DEFAULT);
  if (exists <= 0) {
    H5Eclear2(H5E_DEFAULT);
    if (optional) return shape;
    throw InputError(path + ": no dataset '" + name + "' (" + where + ")");
  }
  Id dataset{H5Dopen2(file, name, H5P_DEFAULT), H5Dclose};
  if (dataset.id < 0) throw InputError(path + ": cannot open dataset '" + name + "'" + hdf5_detail());
  Id space{H5Dget_space(dataset.id), H5Sclose};
  const int rank = H5Sget_simple_extent_ndims(space.id);
  hsize_t dims[2] = {0, 1};
  if (rank < 1 || rank > 2 || H5Sget_simple_extent_dims(space.id, dims, nullptr) < 0)
    throw InputError(path + ": dataset '" + std::string(name) + "' must be 1- or 2-dimensional (" + where + ")");
  shape.exists = true;
  shape.rows = dims[0];
  shape.columns = rank == 2 ? dims[1] : 0;
  if (whole) check_fits(shape, name, shape.rows, path, where);
  return shape;
}

// Rows [first, first + count) of a dataset of this shape, converted to T (a hyperslab: only those rows are read).
template <class T>
std::vector<T> read_h5_rows(hid_t file, const char* name, hid_t memory_type, const H5Shape& shape, std::size_t first,
                            std::size_t count, const std::string& path, const std::string& where) {
  if (!shape.exists) return {};
  static_assert(sizeof(T) == 8, "check_fits counts 8-byte values");
  const std::size_t width = std::max<std::size_t>(shape.columns, 1);
  check_fits(shape, name, count, path, where);
  std::vector<T> values(count * width);
  if (values.empty()) return values;
  Id dataset{H5Dopen2(file, name, H5P_DEFAULT), H5Dclose};
  Id space{H5Dget_space(dataset.id), H5Sclose};
  const hsize_t start[2] = {first, 0}, extent[2] = {count, width};
  const int rank = shape.columns ? 2 : 1;
  Id memory_space{H5Screate_simple(rank, extent, nullptr), H5Sclose};
  if (dataset.id < 0 || H5Sselect_hyperslab(space.id, H5S_SELECT_SET, start, nullptr, extent, nullptr) < 0 ||
      H5Dread(dataset.id, memory_type, memory_space.id, space.id, H5P_DEFAULT, values.data()) < 0)
    throw InputError(path + ": cannot read dataset '" + std::string(name) + "' as numbers" + hdf5_detail());
  return values;
}

// The shapes of a particle file's datasets, checked against each other.
struct H5Layout {
  std::size_t n = 0;
  H5Shape position, radius, material, bonds, velocity, spin, temperature;
};

H5Layout h5_layout(hid_t file, int dimension, const std::string& path, const std::string& where, bool whole) {
  H5Layout l;
  l.position = h5_shape(file, "position", false, path, where, whole);
  const std::size_t n = l.n = l.position.rows;
  if (n == 0) throw InputError(path + ": dataset 'position' holds no particles (" + where + ")");
  const std::size_t columns = l.position.columns;
  if (!(columns == 3 || (dimension == 2 && columns == 2)))
    throw InputError(path + ": dataset 'position' is " + std::to_string(n) + " x " + std::to_string(columns) +
                     "; expected N x 3" + (dimension == 2 ? " or N x 2" : "") + " (" + where + ")");
  l.radius = h5_shape(file, "radius", false, path, where, whole);
  if (l.radius.rows != n || l.radius.columns != 0)
    throw InputError(path + ": dataset 'radius' must be one-dimensional with " + std::to_string(n) +
                     " entries, like 'position' (" + where + ")");
  l.material = h5_shape(file, "material", true, path, where, whole);
  if (l.material.exists && l.material.rows > 0 && (l.material.rows != n || l.material.columns != 0))
    throw InputError(path + ": dataset 'material' must be one-dimensional with " + std::to_string(n) + " entries (" +
                     where + ")");
  l.bonds = h5_shape(file, "bonds", true, path, where, whole);
  if (l.bonds.exists && l.bonds.rows > 0 && l.bonds.columns != 2)
    throw InputError(path + ": dataset 'bonds' must be M x 2 (row numbers of the two ends) (" + where + ")");
  // The optional initial motion: velocity N x 3 (2D: N x 2 too, or z = 0) in m/s, angular velocity N x 3 (3D)
  // or N (2D: about z) in rad/s.
  l.velocity = h5_shape(file, "velocity", true, path, where, whole);
  if (l.velocity.exists && l.velocity.rows > 0 &&
      !(l.velocity.rows == n && (l.velocity.columns == 3 || (dimension == 2 && l.velocity.columns == 2))))
    throw InputError(path + ": dataset 'velocity' must be " + std::to_string(n) + " x 3" +
                     (dimension == 2 ? " or " + std::to_string(n) + " x 2" : "") + ", like 'position' (" + where + ")");
  l.spin = h5_shape(file, "angular_velocity", true, path, where, whole);
  if (l.spin.exists && l.spin.rows > 0 && !(l.spin.rows == n && l.spin.columns == (dimension == 2 ? 0u : 3u)))
    throw InputError(path + ": dataset 'angular_velocity' must be " +
                     (dimension == 2 ? "one-dimensional with " + std::to_string(n) + " entries (about z)"
                                     : std::to_string(n) + " x 3") +
                     " (" + where + ")");
  l.temperature = h5_shape(file, "temperature", true, path, where, whole);
  if (l.temperature.exists && l.temperature.rows > 0 && (l.temperature.rows != n || l.temperature.columns != 0))
    throw InputError(path + ": dataset 'temperature' must be one-dimensional with " + std::to_string(n) +
                     " entries, like 'position' (" + where + ")");
  // An empty optional dataset reads as absent, as a whole read of it did.
  for (H5Shape* optional : {&l.material, &l.bonds, &l.velocity, &l.spin, &l.temperature})
    if (optional->rows == 0) optional->exists = false;
  return l;
}

// Opens an HDF5 particle file for reading (the caller closes it).
hid_t open_h5_particles(const std::string& path, const std::string& where) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw InputError(where + ": " + path + ": no such file (or not a regular file)");
  if (H5Fis_hdf5(path.c_str()) <= 0) {
    H5Eclear2(H5E_DEFAULT);
    throw InputError(where + ": " + path + ": not an HDF5 file");
  }
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (file < 0) throw InputError(where + ": " + path + ": cannot open" + hdf5_detail());
  return file;
}

// Rows [first, first + count) of the file's particles, each checked, appended to `set` (messages name the file's
// row numbers).
void read_h5_particle_rows(hid_t file, const H5Layout& l, std::size_t first, std::size_t count, int dimension,
                           const std::vector<std::string>& names, const std::string& path, const std::string& where,
                           ParticleSet& set) {
  const std::vector<double> position =
      read_h5_rows<double>(file, "position", H5T_NATIVE_DOUBLE, l.position, first, count, path, where);
  const std::vector<double> radius =
      read_h5_rows<double>(file, "radius", H5T_NATIVE_DOUBLE, l.radius, first, count, path, where);
  const std::vector<std::int64_t> material =
      read_h5_rows<std::int64_t>(file, "material", H5T_NATIVE_INT64, l.material, first, count, path, where);
  const std::vector<double> velocity =
      read_h5_rows<double>(file, "velocity", H5T_NATIVE_DOUBLE, l.velocity, first, count, path, where);
  const std::size_t velocity_stride = l.velocity.columns;
  const std::vector<double> spin =
      read_h5_rows<double>(file, "angular_velocity", H5T_NATIVE_DOUBLE, l.spin, first, count, path, where);
  const std::size_t spin_stride = dimension == 2 ? 1 : 3;
  const std::vector<double> temperature =
      read_h5_rows<double>(file, "temperature", H5T_NATIVE_DOUBLE, l.temperature, first, count, path, where);
  auto motion_row = [&](const std::vector<double>& values, std::size_t stride, int first_axis, const char* name,
                        const char* unit, std::size_t a, std::size_t row) {
    Vec3 v{};
    for (std::size_t k = 0; k < stride; ++k) {
      const double value = values[a * stride + k];
      const int axis = first_axis + static_cast<int>(k);
      if (!std::isfinite(value))
        throw InputError(path + ": dataset '" + name + "', row " + std::to_string(row) + ", column " +
                         std::to_string(k) + ": " + std::to_string(value) + "; expected a finite number (" + unit +
                         ") (" + where + ")");
      v[axis] = value;
    }
    if (dimension == 2 && first_axis == 0 && v[2] != 0.0)
      throw InputError(path + ": dataset 'velocity', row " + std::to_string(row) + ": vz = " + std::to_string(v[2]) +
                       "; a 2D scene needs vz = 0 (" + where + ")");
    return v;
  };
  const std::size_t stride = l.position.columns;
  for (std::size_t a = 0; a < count; ++a) {
    const std::size_t row = first + a;
    Vec3 x{};
    for (std::size_t k = 0; k < stride; ++k) x[k] = position[a * stride + k];
    for (int k = 0; k < 3; ++k)
      if (!std::isfinite(x[k]) || std::abs(x[k]) > kCoordinateMax)
        throw InputError(path + ": position of row " + std::to_string(row) + " is not finite or beyond +-1e9 m (" +
                         where + ")");
    if (dimension == 2 && x[2] != 0.0)
      throw InputError(path + ": row " + std::to_string(row) + " has z = " + std::to_string(x[2]) +
                       "; a 2D scene needs z = 0 (" + where + ")");
    if (!radius_in_range(radius[a])) {
      std::ostringstream shown;
      shown << radius[a];
      throw InputError(path + ": radius of row " + std::to_string(row) + " is " + shown.str() + "; expected " +
                       kRadiusExpected + " (" + where + ")");
    }
    set.position.push_back(x);
    set.radius.push_back(radius[a]);
    if (!velocity.empty()) set.velocity.push_back(motion_row(velocity, velocity_stride, 0, "velocity", "m/s", a, row));
    if (!spin.empty())
      set.angular_velocity.push_back(
          motion_row(spin, spin_stride, dimension == 2 ? 2 : 0, "angular_velocity", "rad/s", a, row));
    if (!temperature.empty()) {
      if (!temperature_in_range(temperature[a])) {
        std::ostringstream shown;
        shown << temperature[a];
        throw InputError(path + ": temperature of row " + std::to_string(row) + " is " + shown.str() + "; expected " +
                         kTemperatureExpected + " (" + where + ")");
      }
      set.temperature.push_back(temperature[a]);
    }
    if (!material.empty()) {
      if (material[a] < 0 || material[a] >= static_cast<std::int64_t>(names.size()))
        throw InputError(path + ": material of row " + std::to_string(row) + " is " + std::to_string(material[a]) +
                         "; expected an index 0.." + std::to_string(names.size() - 1) + " into packing.materials (" +
                         where + ")");
      set.material.push_back(static_cast<std::uint16_t>(material[a]));
    }
  }
}

ParticleSet read_h5_particles(const std::string& path, int dimension, const std::vector<std::string>& names,
                              const std::string& where) {
  Id file{open_h5_particles(path, where), H5Fclose};
  const H5Layout l = h5_layout(file.id, dimension, path, where, true);
  ParticleSet set;
  set.dimension = dimension;
  read_h5_particle_rows(file.id, l, 0, l.n, dimension, names, path, where, set);
  const std::vector<std::int64_t> bonds =
      read_h5_rows<std::int64_t>(file.id, "bonds", H5T_NATIVE_INT64, l.bonds, 0, l.bonds.rows, path, where);
  for (std::size_t b = 0; b < bonds.size() / 2; ++b) set.bonds.push_back({bonds[2 * b], bonds[2 * b + 1]});
  return set;
}

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

void check_bonds(const std::vector<std::array<std::int64_t, 2>>& bonds, std::size_t n, const std::string& path,
                 const std::vector<long>* lines) {
  std::set<std::pair<std::int64_t, std::int64_t>> seen;
  for (std::size_t b = 0; b < bonds.size(); ++b) {
    const std::string at =
        lines ? path + ":" + std::to_string((*lines)[b]) + ": " : path + ": bond " + std::to_string(b) + ": ";
    const auto [i, j] = bonds[b];
    if (i < 0 || j < 0 || i >= static_cast<std::int64_t>(n) || j >= static_cast<std::int64_t>(n))
      throw InputError(at + "ends " + std::to_string(i) + ", " + std::to_string(j) + ": expected row numbers 0.." +
                       std::to_string(n - 1) + " of the particle file");
    if (i == j) throw InputError(at + "a bond from particle " + std::to_string(i) + " to itself");
    if (!seen.insert({std::min(i, j), std::max(i, j)}).second)
      throw InputError(at + "the bond " + std::to_string(i) + "-" + std::to_string(j) + " is listed twice");
  }
}

}  // namespace

ParticleSet read_particle_file(const std::string& path, int dimension, const std::vector<std::string>& names,
                               const std::string& where) {
  ParticleSet set;
  if (ends_with(path, ".csv")) set = read_csv_particles(path, dimension, names, where);
  else if (ends_with(path, ".h5") || ends_with(path, ".hdf5")) set = read_h5_particles(path, dimension, names, where);
  else throw InputError(where + ": " + path + ": expected a .csv or .h5 particle file");
  check_bonds(set.bonds, set.size(), path, nullptr);
  return set;
}

std::vector<std::array<std::int64_t, 2>> read_bond_file(const std::string& path, std::size_t particles,
                                                        const std::string& where) {
  if (!ends_with(path, ".csv")) throw InputError(where + ": " + path + ": expected a .csv bond file (columns i,j)");
  const CsvTable t = read_csv(path, where);
  const int ci = column(t, "i", path, where, true), cj = column(t, "j", path, where, true);
  std::vector<std::array<std::int64_t, 2>> bonds;
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    std::array<std::int64_t, 2> b{};
    for (int e = 0; e < 2; ++e) {
      const std::string& cell = t.rows[r][e == 0 ? ci : cj];
      if (!parse_index(cell, b[e]))
        throw InputError(path + ":" + std::to_string(t.line[r]) + ": column '" + (e == 0 ? "i" : "j") +
                         "': expected a row number (integer), got '" + cell + "'");
    }
    bonds.push_back(b);
  }
  // An empty list would read as "no bonds given" and bond by proximity instead: say so rather than do it.
  if (bonds.empty())
    throw InputError(where + ": " + path +
                     ": holds no bond rows (only a header); give at least one 'i,j' row, or leave the key out to "
                     "bond by proximity");
  check_bonds(bonds, particles, path, &t.line);
  return bonds;
}

namespace {

void add_to_scan(ParticleFileScan& scan, const ParticleSet& rows, const Vec3& offset) {
  for (std::size_t a = 0; a < rows.size(); ++a) {
    const Vec3 x = rows.position[a] + offset;
    if (scan.rows == 0) scan.lo = scan.hi = x;
    for (int k = 0; k < 3; ++k) {
      scan.lo[k] = std::min(scan.lo[k], x[k]);
      scan.hi[k] = std::max(scan.hi[k], x[k]);
    }
    scan.radius_max = std::max(scan.radius_max, rows.radius[a]);
    scan.radius_sum += rows.radius[a];
    ++scan.rows;
  }
}

void clear_rows(ParticleSet& set) {
  set.position.clear();
  set.radius.clear();
  set.material.clear();
  set.velocity.clear();
  set.angular_velocity.clear();
  set.temperature.clear();
}

}  // namespace

ParticleFileScan scan_particle_file(const std::string& path, int dimension, const std::vector<std::string>& names,
                                    const std::string& where, const Vec3& offset) {
  ParticleFileScan scan;
  ParticleSet rows;
  rows.dimension = dimension;
  if (ends_with(path, ".csv")) {
    const CsvHead h = read_csv_head(path, where);
    const CsvColumns c = csv_columns(h.table, path, dimension, where);
    scan.temperature = c.temperature >= 0;
    long number = h.header_line;
    for_csv_lines(path, h, h.data_begin, h.size, [&](const std::string& text) {
      ++number;
      if (!csv_particle_line(text, number, h, c, dimension, names, path, where, rows)) return;
      add_to_scan(scan, rows, offset);
      clear_rows(rows);
    });
    if (scan.rows == 0) throw InputError(path + ": no particle rows after the header (" + where + ")");
    return scan;
  }
  if (!(ends_with(path, ".h5") || ends_with(path, ".hdf5")))
    throw InputError(where + ": " + path + ": expected a .csv or .h5 particle file");
  Id file{open_h5_particles(path, where), H5Fclose};
  const H5Layout l = h5_layout(file.id, dimension, path, where, false);
  scan.temperature = l.temperature.exists;
  scan.bonds = l.bonds.exists;
  constexpr std::size_t chunk = 1 << 16;  // rows read at a time
  for (std::size_t first = 0; first < l.n; first += chunk) {
    read_h5_particle_rows(file.id, l, first, std::min(chunk, l.n - first), dimension, names, path, where, rows);
    add_to_scan(scan, rows, offset);
    clear_rows(rows);
  }
  return scan;
}

ParticleBlock read_particle_block(
    const std::string& path, int dimension, const std::vector<std::string>& names, const std::string& where,
    const Vec3& offset, int part, int parts,
    const std::function<std::pair<std::int64_t, std::int64_t>(std::int64_t, std::int64_t)>& before) {
  ParticleBlock block;
  block.set.dimension = dimension;
  const auto P = static_cast<std::uint64_t>(parts), p = static_cast<std::uint64_t>(part);
  if (ends_with(path, ".csv")) {
    // First the lines and rows of this part, so that every part knows its first line and row number.
    std::optional<CsvHead> h;
    std::uint64_t begin = 0, end = 0;
    std::int64_t lines = 0, rows = 0;
    std::exception_ptr failed;
    try {
      h = read_csv_head(path, where);
      const std::uint64_t data = h->size - h->data_begin;
      begin = h->data_begin + data * p / P;
      end = h->data_begin + data * (p + 1) / P;
      for_csv_lines(path, *h, begin, end, [&](const std::string& text) {
        ++lines;
        const std::string line = trim(text);
        rows += !(line.empty() || line[0] == '#');
      });
    } catch (...) {
      failed = std::current_exception();
      lines = rows = 0;
    }
    const auto [lines_before, rows_before] = before(lines, rows);
    if (failed) std::rethrow_exception(failed);
    const CsvColumns c = csv_columns(h->table, path, dimension, where);
    long number = h->header_line + static_cast<long>(lines_before);
    for_csv_lines(path, *h, begin, end, [&](const std::string& text) {
      ++number;
      csv_particle_line(text, number, *h, c, dimension, names, path, where, block.set);
    });
    block.first_row = rows_before;
  } else {
    Id file{-1, H5Fclose};
    std::optional<H5Layout> l;
    std::exception_ptr failed;
    std::size_t first = 0, count = 0;
    try {
      if (!(ends_with(path, ".h5") || ends_with(path, ".hdf5")))
        throw InputError(where + ": " + path + ": expected a .csv or .h5 particle file");
      file.id = open_h5_particles(path, where);
      l = h5_layout(file.id, dimension, path, where, false);
      first = static_cast<std::size_t>(l->n * p / P);
      count = static_cast<std::size_t>(l->n * (p + 1) / P) - first;
    } catch (...) {
      failed = std::current_exception();
    }
    before(0, static_cast<std::int64_t>(count));
    if (failed) std::rethrow_exception(failed);
    read_h5_particle_rows(file.id, *l, first, count, dimension, names, path, where, block.set);
    block.first_row = static_cast<std::int64_t>(first);
  }
  for (Vec3& x : block.set.position) x = x + offset;
  return block;
}

std::vector<std::string> write_particle_file(const std::string& path, const ParticleSet& set,
                                             const std::vector<std::string>& names) {
  const int D = set.dimension;
  auto commit = [](const std::string& temporary, const std::string& final_path) {
    std::error_code ec;
    fs::rename(temporary, final_path, ec);
    if (ec) throw std::runtime_error(final_path + ": cannot rename " + temporary + " into place: " + ec.message());
  };
  if (ends_with(path, ".csv")) {
    const std::string bonds_path = path.substr(0, path.size() - 4) + ".bonds.csv";
    auto write = [&](const std::string& target, auto&& body) {
      const std::string temporary = target + ".tmp";
      {
        std::ofstream out(temporary);
        if (!out) throw std::runtime_error(target + ": cannot open for writing");
        out.precision(17);
        body(out);
        out.flush();
        if (!out) throw std::runtime_error(target + ": write failed (disk full?)");
      }
      commit(temporary, target);
    };
    write(path, [&](std::ostream& out) {
      out << "# numfrac particle set: " << set.size() << " particles, " << D
          << "D; radius in m; material names from packing.materials\n";
      const bool moving = !set.velocity.empty(), spinning = !set.angular_velocity.empty();
      out << (D == 2 ? "x,y,radius,material" : "x,y,z,radius,material")
          << (moving ? (D == 2 ? ",vx,vy" : ",vx,vy,vz") : "") << (spinning ? (D == 2 ? ",wz" : ",wx,wy,wz") : "")
          << (set.temperature.empty() ? "" : ",temperature") << "\n";
      for (std::size_t a = 0; a < set.size(); ++a) {
        for (int k = 0; k < D; ++k) out << set.position[a][k] << ",";
        const std::size_t m = set.material.empty() ? 0 : set.material[a];
        out << set.radius[a] << "," << (m < names.size() ? names[m] : std::to_string(m));
        if (moving)
          for (int k = 0; k < D; ++k) out << "," << set.velocity[a][k];
        if (spinning)
          for (int k = D == 2 ? 2 : 0; k < 3; ++k) out << "," << set.angular_velocity[a][k];
        if (!set.temperature.empty()) out << "," << set.temperature[a];
        out << "\n";
      }
    });
    std::vector<std::string> written{path};
    if (!set.bonds.empty()) {
      write(bonds_path, [&](std::ostream& out) {
        out << "# bonds of " << fs::path(path).filename().string() << ": 0-based row numbers\ni,j\n";
        for (const auto& b : set.bonds) out << b[0] << "," << b[1] << "\n";
      });
      written.push_back(bonds_path);
    }
    return written;
  }
  if (!(ends_with(path, ".h5") || ends_with(path, ".hdf5")))
    throw InputError("command line: --out " + path + ": expected a file name ending in .csv or .h5");
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const std::string temporary = path + ".tmp";
  {
    Id file{H5Fcreate(temporary.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose};
    if (file.id < 0) throw std::runtime_error(path + ": cannot create" + hdf5_detail());
    auto write = [&](const char* name, hid_t file_type, hid_t memory_type, const void* data, hsize_t rows,
                     hsize_t columns) {
      const hsize_t dims[2] = {rows, columns};
      Id space{H5Screate_simple(columns ? 2 : 1, dims, nullptr), H5Sclose};
      Id dataset{H5Dcreate2(file.id, name, file_type, space.id, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose};
      if (dataset.id < 0 || H5Dwrite(dataset.id, memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
        throw std::runtime_error(path + ": cannot write dataset '" + name + "'" + hdf5_detail());
    };
    std::vector<double> position(3 * set.size());
    for (std::size_t a = 0; a < set.size(); ++a)
      for (int k = 0; k < 3; ++k) position[3 * a + k] = set.position[a][k];
    write("position", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, position.data(), set.size(), 3);
    write("radius", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, set.radius.data(), set.size(), 0);
    std::vector<std::int64_t> material(set.size(), 0);
    for (std::size_t a = 0; a < set.material.size(); ++a) material[a] = set.material[a];
    write("material", H5T_STD_I64LE, H5T_NATIVE_INT64, material.data(), set.size(), 0);
    if (!set.temperature.empty())
      write("temperature", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, set.temperature.data(), set.temperature.size(), 0);
    if (!set.velocity.empty()) {
      std::vector<double> velocity(3 * set.size());
      for (std::size_t a = 0; a < set.size(); ++a)
        for (int k = 0; k < 3; ++k) velocity[3 * a + k] = set.velocity[a][k];
      write("velocity", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, velocity.data(), set.size(), 3);
    }
    if (!set.angular_velocity.empty()) {
      std::vector<double> spin;
      for (std::size_t a = 0; a < set.size(); ++a)
        for (int k = D == 2 ? 2 : 0; k < 3; ++k) spin.push_back(set.angular_velocity[a][k]);
      write("angular_velocity", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, spin.data(), set.size(), D == 2 ? 0 : 3);
    }
    std::vector<std::int64_t> bonds;
    for (const auto& b : set.bonds) bonds.insert(bonds.end(), b.begin(), b.end());
    write("bonds", H5T_STD_I64LE, H5T_NATIVE_INT64, bonds.data(), set.bonds.size(), 2);
    std::string list;
    for (const auto& n : names) list += (list.empty() ? "" : ",") + n;
    Id type{H5Tcopy(H5T_C_S1), H5Tclose};
    H5Tset_size(type.id, std::max<std::size_t>(list.size(), 1));
    Id scalar{H5Screate(H5S_SCALAR), H5Sclose};
    Id attribute{H5Acreate2(file.id, "materials", type.id, scalar.id, H5P_DEFAULT, H5P_DEFAULT), H5Aclose};
    if (attribute.id < 0 || H5Awrite(attribute.id, type.id, list.empty() ? " " : list.c_str()) < 0)
      throw std::runtime_error(path + ": cannot write attribute 'materials'" + hdf5_detail());
    const std::int32_t dimension = D;
    Id dim_attribute{H5Acreate2(file.id, "dimension", H5T_STD_I32LE, scalar.id, H5P_DEFAULT, H5P_DEFAULT), H5Aclose};
    if (dim_attribute.id < 0 || H5Awrite(dim_attribute.id, H5T_NATIVE_INT32, &dimension) < 0)
      throw std::runtime_error(path + ": cannot write attribute 'dimension'" + hdf5_detail());
  }
  commit(temporary, path);
  return {path};
}

}  // namespace numfrac

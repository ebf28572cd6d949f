#include "io/particle_file.hpp"

#include <hdf5.h>

#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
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

ParticleSet read_csv_particles(const std::string& path, int dimension, const std::vector<std::string>& names,
                               const std::string& where) {
  const CsvTable t = read_csv(path, where);
  const char* axes[] = {"x", "y", "z"};
  std::array<int, 3> axis{-1, -1, -1};
  for (int k = 0; k < dimension; ++k) axis[k] = column(t, axes[k], path, where, true);
  if (dimension == 2 && column(t, "z", path, where, false) >= 0)
    throw InputError(path + ": a 2D scene reads x and y; the file has a 'z' column (" + where + ")");
  const int radius = column(t, "radius", path, where, true);
  const int material = column(t, "material", path, where, false);
  // The optional initial motion: velocity vx, vy(, vz) and angular velocity wz (2D) or wx, wy, wz (3D), each
  // all of its columns or none.
  const char* velocity_names[] = {"vx", "vy", "vz"};
  const char* spin_names[] = {"wx", "wy", "wz"};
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
  const std::vector<int> velocity = motion_columns(velocity_names, 0, "velocity");
  const std::vector<int> spin = motion_columns(spin_names, dimension == 2 ? 2 : 0, "angular velocity");
  const int temperature = column(t, "temperature", path, where, false);
  ParticleSet set;
  set.dimension = dimension;
  if (t.rows.empty()) throw InputError(path + ": no particle rows after the header (" + where + ")");
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    const auto& row = t.rows[r];
    const std::string at = path + ":" + std::to_string(t.line[r]) + ": ";
    Vec3 x{};
    for (int k = 0; k < dimension; ++k)
      if (!parse_number(row[axis[k]], x[k]) || std::abs(x[k]) > kCoordinateMax)
        throw InputError(at + "column '" + axes[k] + "': expected a number (m) within +-1e9, got '" + row[axis[k]] +
                         "'");
    double rad = 0.0;
    if (!parse_number(row[radius], rad) || !radius_in_range(rad))
      throw InputError(at + "column 'radius': expected " + kRadiusExpected + ", got '" + row[radius] + "'");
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
    read_motion(velocity, velocity_names, 0, "m/s", set.velocity);
    read_motion(spin, spin_names, dimension == 2 ? 2 : 0, "rad/s", set.angular_velocity);
    if (temperature >= 0) {
      double value = 0.0;
      if (!parse_number(row[static_cast<std::size_t>(temperature)], value) || !temperature_in_range(value))
        throw InputError(at + "column 'temperature': expected " + kTemperatureExpected + ", got '" +
                         row[static_cast<std::size_t>(temperature)] + "'");
      set.temperature.push_back(value);
    }
    if (material >= 0) {
      const std::string& m = row[material];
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
  return set;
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

// A 1- or 2-dimensional dataset, converted to T; absent + optional = empty.
template <class T>
std::vector<T> read_h5(hid_t file, const char* name, hid_t memory_type, std::size_t& rows, std::size_t& columns,
                       bool optional, const std::string& path, const std::string& where) {
  rows = columns = 0;
  const htri_t exists = H5Lexists(file, name, H5P_DEFAULT);
  if (exists <= 0) {
    H5Eclear2(H5E_DEFAULT);
    if (optional) return {};
    throw InputError(path + ": no dataset '" + name + "' (" + where + ")");
  }
  Id dataset{H5Dopen2(file, name, H5P_DEFAULT), H5Dclose};
  if (dataset.id < 0) throw InputError(path + ": cannot open dataset '" + name + "'" + hdf5_detail());
  Id space{H5Dget_space(dataset.id), H5Sclose};
  const int rank = H5Sget_simple_extent_ndims(space.id);
  hsize_t dims[2] = {0, 1};
  if (rank < 1 || rank > 2 || H5Sget_simple_extent_dims(space.id, dims, nullptr) < 0)
    throw InputError(path + ": dataset '" + std::string(name) + "' must be 1- or 2-dimensional (" + where + ")");
  // The dimensions are the file's word, not its size (a chunked dataset that was never written takes no
  // space): refuse what cannot fit before allocating it.
  const double bytes = static_cast<double>(dims[0]) * static_cast<double>(rank == 2 ? dims[1] : 1) * sizeof(T);
  const double memory = physical_memory_bytes();
  if (memory > 0.0 && bytes > memory)
    throw InputError(path + ": dataset '" + std::string(name) + "' declares " + std::to_string(dims[0]) +
                     (rank == 2 ? " x " + std::to_string(dims[1]) : std::string()) + " values, " +
                     std::to_string(bytes / (1024.0 * 1024.0 * 1024.0)) + " GiB, more than this machine's " +
                     std::to_string(memory / (1024.0 * 1024.0 * 1024.0)) + " GiB of memory (" + where + ")");
  rows = dims[0];
  columns = rank == 2 ? dims[1] : 0;
  std::vector<T> values(rows * std::max<std::size_t>(columns, 1));
  if (!values.empty() && H5Dread(dataset.id, memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) < 0)
    throw InputError(path + ": cannot read dataset '" + std::string(name) + "' as numbers" + hdf5_detail());
  return values;
}

ParticleSet read_h5_particles(const std::string& path, int dimension, const std::vector<std::string>& names,
                              const std::string& where) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw InputError(where + ": " + path + ": no such file (or not a regular file)");
  if (H5Fis_hdf5(path.c_str()) <= 0) {
    H5Eclear2(H5E_DEFAULT);
    throw InputError(where + ": " + path + ": not an HDF5 file");
  }
  Id file{H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose};
  if (file.id < 0) throw InputError(where + ": " + path + ": cannot open" + hdf5_detail());
  std::size_t rows = 0, columns = 0;
  const std::vector<double> position =
      read_h5<double>(file.id, "position", H5T_NATIVE_DOUBLE, rows, columns, false, path, where);
  const std::size_t n = rows;
  if (n == 0) throw InputError(path + ": dataset 'position' holds no particles (" + where + ")");
  if (!(columns == 3 || (dimension == 2 && columns == 2)))
    throw InputError(path + ": dataset 'position' is " + std::to_string(n) + " x " + std::to_string(columns) +
                     "; expected N x 3" + (dimension == 2 ? " or N x 2" : "") + " (" + where + ")");
  const std::vector<double> radius =
      read_h5<double>(file.id, "radius", H5T_NATIVE_DOUBLE, rows, columns, false, path, where);
  if (rows != n || columns != 0)
    throw InputError(path + ": dataset 'radius' must be one-dimensional with " + std::to_string(n) +
                     " entries, like 'position' (" + where + ")");
  const std::vector<std::int64_t> material =
      read_h5<std::int64_t>(file.id, "material", H5T_NATIVE_INT64, rows, columns, true, path, where);
  if (!material.empty() && (rows != n || columns != 0))
    throw InputError(path + ": dataset 'material' must be one-dimensional with " + std::to_string(n) + " entries (" +
                     where + ")");
  const std::vector<std::int64_t> bonds =
      read_h5<std::int64_t>(file.id, "bonds", H5T_NATIVE_INT64, rows, columns, true, path, where);
  if (!bonds.empty() && columns != 2)
    throw InputError(path + ": dataset 'bonds' must be M x 2 (row numbers of the two ends) (" + where + ")");
  // The optional initial motion: velocity N x 3 (2D: N x 2 too, or z = 0) in m/s, angular velocity N x 3 (3D)
  // or N (2D: about z) in rad/s.
  const std::vector<double> velocity =
      read_h5<double>(file.id, "velocity", H5T_NATIVE_DOUBLE, rows, columns, true, path, where);
  if (!velocity.empty() && !(rows == n && (columns == 3 || (dimension == 2 && columns == 2))))
    throw InputError(path + ": dataset 'velocity' must be " + std::to_string(n) + " x 3" +
                     (dimension == 2 ? " or " + std::to_string(n) + " x 2" : "") + ", like 'position' (" + where + ")");
  const std::size_t velocity_stride = velocity.empty() ? 0 : columns;
  const std::vector<double> spin =
      read_h5<double>(file.id, "angular_velocity", H5T_NATIVE_DOUBLE, rows, columns, true, path, where);
  if (!spin.empty() && !(rows == n && columns == (dimension == 2 ? 0u : 3u)))
    throw InputError(path + ": dataset 'angular_velocity' must be " +
                     (dimension == 2 ? "one-dimensional with " + std::to_string(n) + " entries (about z)"
                                     : std::to_string(n) + " x 3") +
                     " (" + where + ")");
  const std::size_t spin_stride = dimension == 2 ? 1 : 3;
  const std::vector<double> temperature =
      read_h5<double>(file.id, "temperature", H5T_NATIVE_DOUBLE, rows, columns, true, path, where);
  if (!temperature.empty() && (rows != n || columns != 0))
    throw InputError(path + ": dataset 'temperature' must be one-dimensional with " + std::to_string(n) +
                     " entries, like 'position' (" + where + ")");
  auto motion_row = [&](const std::vector<double>& values, std::size_t stride, int first, const char* name,
                        const char* unit, std::size_t a) {
    Vec3 v{};
    for (std::size_t k = 0; k < stride; ++k) {
      const double value = values[a * stride + k];
      const int axis = first + static_cast<int>(k);
      if (!std::isfinite(value))
        throw InputError(path + ": dataset '" + name + "', row " + std::to_string(a) + ", column " + std::to_string(k) +
                         ": " + std::to_string(value) + "; expected a finite number (" + unit + ") (" + where + ")");
      v[axis] = value;
    }
    if (dimension == 2 && first == 0 && v[2] != 0.0)
      throw InputError(path + ": dataset 'velocity', row " + std::to_string(a) + ": vz = " + std::to_string(v[2]) +
                       "; a 2D scene needs vz = 0 (" + where + ")");
    return v;
  };
  ParticleSet set;
  set.dimension = dimension;
  const std::size_t stride = position.size() / n;
  for (std::size_t a = 0; a < n; ++a) {
    Vec3 x{};
    for (std::size_t k = 0; k < stride; ++k) x[k] = position[a * stride + k];
    for (int k = 0; k < 3; ++k)
      if (!std::isfinite(x[k]) || std::abs(x[k]) > kCoordinateMax)
        throw InputError(path + ": position of row " + std::to_string(a) + " is not finite or beyond +-1e9 m (" +
                         where + ")");
    if (dimension == 2 && x[2] != 0.0)
      throw InputError(path + ": row " + std::to_string(a) + " has z = " + std::to_string(x[2]) +
                       "; a 2D scene needs z = 0 (" + where + ")");
    if (!radius_in_range(radius[a])) {
      std::ostringstream shown;
      shown << radius[a];
      throw InputError(path + ": radius of row " + std::to_string(a) + " is " + shown.str() + "; expected " +
                       kRadiusExpected + " (" + where + ")");
    }
    set.position.push_back(x);
    set.radius.push_back(radius[a]);
    if (!velocity.empty()) set.velocity.push_back(motion_row(velocity, velocity_stride, 0, "velocity", "m/s", a));
    if (!spin.empty())
      set.angular_velocity.push_back(
          motion_row(spin, spin_stride, dimension == 2 ? 2 : 0, "angular_velocity", "rad/s", a));
    if (!temperature.empty()) {
      if (!temperature_in_range(temperature[a])) {
        std::ostringstream shown;
        shown << temperature[a];
        throw InputError(path + ": temperature of row " + std::to_string(a) + " is " + shown.str() + "; expected " +
                         kTemperatureExpected + " (" + where + ")");
      }
      set.temperature.push_back(temperature[a]);
    }
    if (!material.empty()) {
      if (material[a] < 0 || material[a] >= static_cast<std::int64_t>(names.size()))
        throw InputError(path + ": material of row " + std::to_string(a) + " is " + std::to_string(material[a]) +
                         "; expected an index 0.." + std::to_string(names.size() - 1) + " into packing.materials (" +
                         where + ")");
      set.material.push_back(static_cast<std::uint16_t>(material[a]));
    }
  }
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

#include "io/snapshot_writer.hpp"

#include "io/hdf5_error.hpp"

#include <hdf5.h>
#include <mpi.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>
#include <system_error>
#include <tuple>
#include <type_traits>
#include <utility>
#include <variant>

namespace numfrac {

namespace {

// What a value of a declared field becomes in its snapshot column: the element type and the values per row
// (0: a one-dimensional dataset), and the values themselves (vectors with z = 0 in 2D, quaternions w, x, y, z).
template <class T>
struct ColumnForm {
  static_assert(std::is_integral_v<T>, "a written field's value type has no snapshot column form (ColumnForm)");
  // Integers keep their value: 64-bit ones and unsigned 32-bit ones need int64, narrower ones fit int32.
  static constexpr bool wide = sizeof(T) > 4 || (sizeof(T) == 4 && std::is_unsigned_v<T>);
  using element = std::conditional_t<wide, std::int64_t, std::int32_t>;
  static constexpr std::size_t width = 0;
  static void append(std::vector<element>& out, T value) { out.push_back(static_cast<element>(value)); }
};
template <>
struct ColumnForm<double> {
  using element = double;
  static constexpr std::size_t width = 0;
  static void append(std::vector<double>& out, double value) { out.push_back(value); }
};
template <int D>
struct ColumnForm<Vec<D>> {
  using element = double;
  static constexpr std::size_t width = 3;
  static void append(std::vector<double>& out, const Vec<D>& value) {
    for (int k = 0; k < 3; ++k) out.push_back(k < D ? value[k] : 0.0);
  }
};
template <>
struct ColumnForm<Quat> {
  using element = double;
  static constexpr std::size_t width = 4;
  static void append(std::vector<double>& out, const Quat& value) {
    out.insert(out.end(), {value.w, value.x, value.y, value.z});
  }
};

template <class E>
constexpr ColumnType column_type() {
  if constexpr (std::is_same_v<E, double>) return ColumnType::real;
  else if constexpr (std::is_same_v<E, std::int64_t>) return ColumnType::int64;
  else return ColumnType::int32;
}

constexpr const char* kRowIdColumn = "global_id";    // the rows' identity: written and read first
constexpr const char* kGeometryColumn = "position";  // the XDMF geometry

// One dimension's columns, in the file's order (snapshot_columns()).
struct DeclaredColumn {
  std::string name;
  ColumnType type;
  std::size_t width;
  const char* after;  // a derived field: the column it follows
};

template <int D>
std::vector<DeclaredColumn> declared_columns() {
  std::vector<DeclaredColumn> columns;
  Particles<D>::List::for_each([&](const auto& field) {
    using Form = ColumnForm<typename std::decay_t<decltype(field)>::value_type>;
    if (field.use & kFieldWritten)
      columns.push_back({field.name, column_type<typename Form::element>(), Form::width, nullptr});
  });
  std::apply(
      [&](const auto&... quantity) {
        const auto place = [&](const auto& q) {
          using Form = ColumnForm<typename std::decay_t<decltype(q)>::value_type>;
          const DeclaredColumn column{q.name, column_type<typename Form::element>(), Form::width, q.after};
          if (q.after == nullptr) return columns.push_back(column);
          auto at =
              std::find_if(columns.begin(), columns.end(), [&](const DeclaredColumn& c) { return c.name == q.after; });
          if (at == columns.end())
            throw std::logic_error(std::string("the derived field '") + q.name + "' follows '" + q.after +
                                   "', which is no snapshot column");
          // After the derived ones already placed there, so that they keep their declaration order.
          ++at;
          while (at != columns.end() && at->after != nullptr && std::string_view(at->after) == q.after) ++at;
          columns.insert(at, column);
        };
        (place(quantity), ...);
      },
      derived_fields<D>());
  const auto id =
      std::find_if(columns.begin(), columns.end(), [](const DeclaredColumn& c) { return c.name == kRowIdColumn; });
  if (id == columns.end()) throw std::logic_error("no particle field 'global_id' is marked kFieldWritten");
  std::rotate(columns.begin(), id, id + 1);
  return columns;
}

std::vector<SnapshotColumn> build_snapshot_columns() {
  const std::vector<DeclaredColumn> two = declared_columns<2>(), three = declared_columns<3>();
  std::vector<SnapshotColumn> columns;
  for (std::size_t k = 0; k < three.size(); ++k) {
    // Both dimensions declare the same fields; only their widths differ (vectors and orientations).
    if (k >= two.size() || two[k].name != three[k].name || two[k].type != three[k].type)
      throw std::logic_error("the 2D and 3D snapshot columns differ at '" + three[k].name + "'");
    for (const SnapshotColumn& c : columns)
      if (c.name == three[k].name) throw std::logic_error("two snapshot columns are named '" + c.name + "'");
    const bool required = three[k].name == kRowIdColumn || three[k].name == kGeometryColumn;
    columns.push_back({three[k].name, three[k].type, two[k].width, three[k].width, required});
  }
  if (two.size() != three.size()) throw std::logic_error("the 2D and 3D snapshot columns differ in number");
  // Columns a run part supplies where it is on (one int64 per row), after the declared ones:
  // calving_label (src/run/parts/calving.hpp): 0 the glacier, an iceberg's id, -1 debris.
  for (const char* name : {"calving_label"}) {
    for (const SnapshotColumn& c : columns)
      if (c.name == name) throw std::logic_error("two snapshot columns are named '" + c.name + "'");
    columns.push_back({name, ColumnType::int64, 0, 0, false, true});
  }
  const auto geometry =
      std::find_if(columns.begin(), columns.end(), [](const SnapshotColumn& c) { return c.name == kGeometryColumn; });
  if (geometry == columns.end() || geometry->width_2d != 3 || geometry->width_3d != 3)
    throw std::logic_error("the particle field 'position' must be written, as a vector");
  return columns;
}

static_assert(std::is_same_v<std::variant_alternative_t<static_cast<std::size_t>(ColumnType::real), ColumnValues>,
                             std::vector<double>> &&
                  std::is_same_v<std::variant_alternative_t<static_cast<std::size_t>(ColumnType::int64), ColumnValues>,
                                 std::vector<std::int64_t>> &&
                  std::is_same_v<std::variant_alternative_t<static_cast<std::size_t>(ColumnType::int32), ColumnValues>,
                                 std::vector<std::int32_t>>,
              "a ColumnType is the index of its alternative of ColumnValues");

// An empty column of each element type (ColumnValues' alternatives), for a column a snapshot has no values of.
const ColumnValues& empty_values(ColumnType type) {
  static const std::array<ColumnValues, 3> empty{
      ColumnValues(std::in_place_index<0>), ColumnValues(std::in_place_index<1>), ColumnValues(std::in_place_index<2>)};
  return empty[static_cast<std::size_t>(type)];
}

}  // namespace

const std::vector<SnapshotColumn>& snapshot_columns() {
  static const std::vector<SnapshotColumn> columns = build_snapshot_columns();
  return columns;
}

const SnapshotColumn& snapshot_column(std::string_view name) {
  for (const SnapshotColumn& c : snapshot_columns())
    if (c.name == name) return c;
  throw std::logic_error("no snapshot column is named '" + std::string(name) + "'");
}

std::vector<std::string> snapshot_field_names() {
  std::vector<std::string> names;
  for (const SnapshotColumn& c : snapshot_columns()) names.push_back(c.name);
  names.emplace_back("bonds");
  return names;
}

ColumnValues& SnapshotData::values(std::string_view name) {
  const SnapshotColumn& c = snapshot_column(name);
  auto at = columns_.find(name);
  if (at == columns_.end()) at = columns_.emplace(c.name, empty_values(c.type)).first;
  return at->second;
}

const ColumnValues& SnapshotData::values(std::string_view name) const {
  const SnapshotColumn& c = snapshot_column(name);
  const auto at = columns_.find(name);
  return at == columns_.end() ? empty_values(c.type) : at->second;
}

namespace {
void check_column_type(std::string_view name, const ColumnValues& values, std::size_t type_index) {
  static const char* const type_names[] = {"double", "int64", "int32"};
  if (values.index() != type_index)
    throw std::logic_error("the snapshot column '" + std::string(name) + "' holds " + type_names[values.index()] +
                           " values, not " + type_names[type_index]);
}
}  // namespace

ColumnValues& SnapshotData::values_checked(std::string_view name, std::size_t type_index) {
  ColumnValues& v = values(name);
  check_column_type(name, v, type_index);
  return v;
}

const ColumnValues& SnapshotData::values_checked(std::string_view name, std::size_t type_index) const {
  const ColumnValues& v = values(name);
  check_column_type(name, v, type_index);
  return v;
}

bool SnapshotData::holds(const std::string& column) const {
  // A supplied column (a run part's) is held where values were given for it, never listed as omitted.
  const auto& all = snapshot_columns();
  const auto c = std::find_if(all.begin(), all.end(), [&](const SnapshotColumn& c) { return c.name == column; });
  if (c != all.end() && c->supplied) return columns_.count(column) > 0;
  return std::find(omitted.begin(), omitted.end(), column) == omitted.end();
}

namespace {

namespace fs = std::filesystem;

constexpr const char* kFormatAttribute = "format";
constexpr const char* kFormatName = "numfrac-snapshots-1";
constexpr const char* kH5FileName = "snapshots.h5";
constexpr const char* kXdmfFileName = "snapshots.xdmf";
constexpr const char* kXdmfTempSuffix = ".tmp";

// Row numbers 0..N-1 of a snapshot: the explicit Polyvertex connectivity. XDMF 2 readers generate it when the
// Topology has no DataItem, XDMF 3 readers (ParaView's Xdmf3 reader) do not and would show no cells.
constexpr const char* kParticleIndexDataset = "particle_index";

[[noreturn]] void fail(const std::string& file, const std::string& what) {
  const std::string detail = take_hdf5_error_detail();
  throw std::runtime_error(file + ": " + what + (detail.empty() ? "" : " (HDF5: " + detail + ")"));
}

// We report failures ourselves, as exceptions; HDF5's default handler would also print the stack to stderr.
void silence_hdf5_error_printing() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

// Owns one HDF5 identifier; closes it on destruction, ignoring the result (release paths must not throw).
class Handle {
 public:
  using Closer = herr_t (*)(hid_t);

  Handle() = default;
  Handle(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  ~Handle() { close(); }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle(Handle&& other) noexcept : id_(std::exchange(other.id_, H5I_INVALID_HID)), closer_(other.closer_) {}
  Handle& operator=(Handle&& other) noexcept {
    if (this != &other) {
      close();
      id_ = std::exchange(other.id_, H5I_INVALID_HID);
      closer_ = other.closer_;
    }
    return *this;
  }

  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }

  // Closes now and reports whether HDF5 managed to (for the file, where a failed close loses data).
  bool close() {
    if (!valid()) return true;
    const herr_t status = closer_(id_);
    id_ = H5I_INVALID_HID;
    return status >= 0;
  }

 private:
  hid_t id_ = H5I_INVALID_HID;
  Closer closer_ = nullptr;
};

Handle checked(hid_t id, Handle::Closer closer, const std::string& file, const std::string& what);
void check(herr_t status, const std::string& file, const std::string& what);

// File access without HDF5's file lock: a user opens snapshots.h5 in ParaView while the run is still writing
// it; readers only see the snapshots the XDMF lists, which are complete and flushed. Writer and readers in one
// process must open the file with the same locking setting.
Handle unlocked_file_access(const std::string& file);

Handle checked(hid_t id, Handle::Closer closer, const std::string& file, const std::string& what) {
  if (id < 0) fail(file, what);
  return Handle(id, closer);
}

void check(herr_t status, const std::string& file, const std::string& what) {
  if (status < 0) fail(file, what);
}

Handle unlocked_file_access(const std::string& file) {
  Handle access = checked(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, file, "cannot create a file access property list");
  check(H5Pset_file_locking(access.get(), false, true), file, "cannot disable file locking");
  return access;
}

// Element types: little-endian fixed-width in the file (portable), native in memory (HDF5 converts).
template <class T>
struct H5Types;
template <>
struct H5Types<double> {
  static hid_t file() { return H5T_IEEE_F64LE; }
  static hid_t memory() { return H5T_NATIVE_DOUBLE; }
  static constexpr const char* xdmf = R"(NumberType="Float" Precision="8")";
};
template <>
struct H5Types<std::int64_t> {
  static hid_t file() { return H5T_STD_I64LE; }
  static hid_t memory() { return H5T_NATIVE_INT64; }
  static constexpr const char* xdmf = R"(NumberType="Int" Precision="8")";
};
template <>
struct H5Types<std::int32_t> {
  static hid_t file() { return H5T_STD_I32LE; }
  static hid_t memory() { return H5T_NATIVE_INT32; }
  static constexpr const char* xdmf = R"(NumberType="Int" Precision="4")";
};

std::string group_name(std::size_t index) {
  char name[32];
  std::snprintf(name, sizeof name, "snapshot_%06zu", index);
  return name;
}

// Shortest text that reads back as the same double, so XDMF times match the HDF5 ones exactly.
std::string exact_text(double value) {
  std::array<char, 64> buffer{};
  const auto result = std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
  return std::string(buffer.data(), result.ptr);
}

template <class T>
void write_scalar_attribute(hid_t object, const char* name, T value, const std::string& file,
                            const std::string& where) {
  const std::string what = "cannot write attribute '" + std::string(name) + "' of " + where;
  Handle space = checked(H5Screate(H5S_SCALAR), H5Sclose, file, what);
  Handle attribute = checked(H5Acreate2(object, name, H5Types<T>::file(), space.get(), H5P_DEFAULT, H5P_DEFAULT),
                             H5Aclose, file, what);
  check(H5Awrite(attribute.get(), H5Types<T>::memory(), &value), file, what);
}

void write_string_attribute(hid_t object, const char* name, const std::string& value, const std::string& file) {
  const std::string what = "cannot write attribute '" + std::string(name) + "'";
  Handle type = checked(H5Tcopy(H5T_C_S1), H5Tclose, file, what);
  check(H5Tset_size(type.get(), value.size()), file, what);
  check(H5Tset_strpad(type.get(), H5T_STR_NULLPAD), file, what);
  Handle space = checked(H5Screate(H5S_SCALAR), H5Sclose, file, what);
  Handle attribute =
      checked(H5Acreate2(object, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose, file, what);
  check(H5Awrite(attribute.get(), type.get(), value.data()), file, what);
}

// Where this process's rows go in a dataset of total_rows rows, and how they are transferred (collectively
// on several ranks).
struct RowBlock {
  hsize_t total = 0, offset = 0, rows = 0;
  hid_t transfer = H5P_DEFAULT;
};

// Writes a total x columns dataset (columns == 0: one-dimensional), this process's rows at block.offset.
// Zero rows gives a valid empty dataset.
template <class T>
void write_dataset(hid_t group, const std::string& path, const std::vector<T>& values, const RowBlock& block,
                   std::size_t columns, const std::string& file) {
  const std::string what = "cannot write dataset " + path;
  const int rank = columns == 0 ? 1 : 2;
  const std::array<hsize_t, 2> dims{block.total, columns};
  Handle space = checked(H5Screate_simple(rank, dims.data(), nullptr), H5Sclose, file, what);
  const std::string name = path.substr(path.rfind('/') + 1);
  Handle dataset =
      checked(H5Dcreate2(group, name.c_str(), H5Types<T>::file(), space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
              H5Dclose, file, what);
  const bool collective = block.transfer != H5P_DEFAULT;
  // An empty dataset (say every bond broken) has no storage to write to, on every rank alike.
  if ((!collective && values.empty()) || block.total == 0) return;
  const std::array<hsize_t, 2> start{block.offset, 0}, count{block.rows, columns == 0 ? 1 : columns};
  const std::array<hsize_t, 2> memory_dims{block.rows, columns};
  Handle memory = checked(H5Screate_simple(rank, memory_dims.data(), nullptr), H5Sclose, file, what);
  if (block.rows > 0) {
    check(H5Sselect_hyperslab(space.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr), file, what);
  } else {
    check(H5Sselect_none(space.get()), file, what);
    check(H5Sselect_none(memory.get()), file, what);
  }
  static const T none{};
  check(H5Dwrite(dataset.get(), H5Types<T>::memory(), memory.get(), space.get(), block.transfer,
                 values.empty() ? &none : values.data()),
        file, what);
}

void validate(const SnapshotData& s) {
  const auto bad = [&](const std::string& what) {
    throw std::invalid_argument("snapshot of step " + std::to_string(s.step) + ": " + what);
  };
  if (s.dimension != 2 && s.dimension != 3) bad("dimension must be 2 or 3, not " + std::to_string(s.dimension));
  if (!std::isfinite(s.time)) bad("time is not finite");
  const std::size_t n = s.global_id().size();
  const auto rows = static_cast<std::size_t>(s.rows_in_file());
  const auto expect = [&](const char* field, std::size_t actual, std::size_t expected) {
    if (actual != expected)
      bad(std::string(field) + " has " + std::to_string(actual) + " values, expected " + std::to_string(expected) +
          " for " + std::to_string(n) + " particles");
  };
  for (const std::string& name : s.omitted) {
    const auto& columns = snapshot_columns();
    const auto c =
        std::find_if(columns.begin(), columns.end(), [&](const SnapshotColumn& c) { return c.name == name; });
    if (c == columns.end() || c->required) bad("column '" + name + "' cannot be omitted");
  }
  for (const SnapshotColumn& c : snapshot_columns()) {
    const std::size_t size = std::visit([](const auto& values) { return values.size(); }, s.values(c.name));
    expect(c.name.c_str(), size, s.holds(c.name) ? c.values_per_row(s.dimension) * n : 0);
  }
  if (s.bonds.size() % 2 != 0) bad("bonds has an odd number of particle indices");
  for (const std::int64_t row : s.bonds)
    if (row < 0 || static_cast<std::size_t>(row) >= rows)
      bad("bond end " + std::to_string(row) + " is not a particle row (0.." + std::to_string(rows) + ")");
}

// A Uniform grid's DataItem referencing one dataset of snapshots.h5.
template <class T>
std::string data_item(const std::string& dims, const std::string& path) {
  return "<DataItem Dimensions=\"" + dims + "\" " + H5Types<T>::xdmf + " Format=\"HDF\">" + kH5FileName + ":" + path +
         "</DataItem>";
}

template <class T>
std::string xdmf_attribute(const std::string& name, const char* type, const std::string& dims,
                           const std::string& path) {
  return std::string("          <Attribute Name=\"") + name + "\" AttributeType=\"" + type + "\" Center=\"Node\">\n" +
         "            " + data_item<T>(dims, path) + "\n          </Attribute>\n";
}

// What the XDMF file needs to know about one stored snapshot; the datasets shared with an earlier snapshot are
// referenced by the path that really holds them.
struct StoredSnapshot {
  std::string group;
  double time = 0.0;
  int dimension = 3;
  std::size_t particles = 0;
  std::size_t bonds = 0;
  std::string particle_index_path;
  std::string bonds_path;
  std::set<std::string> omitted;
};

std::string xdmf_fragment(const StoredSnapshot& s) {
  const std::string n = std::to_string(s.particles);
  const std::string vectors = n + " 3";
  const std::string base = "/" + s.group + "/";
  std::ostringstream out;
  out << "      <Grid Name=\"" << s.group << "\" GridType=\"Collection\" CollectionType=\"Spatial\">\n"
      << "        <Time Value=\"" << exact_text(s.time) << "\"/>\n";
  // ParaView cannot build a grid from zero points, so an empty snapshot is an empty collection.
  if (s.particles > 0) {
    const std::string geometry = "          <Geometry GeometryType=\"XYZ\">\n            " +
                                 data_item<double>(vectors, base + "position") + "\n          </Geometry>\n";
    out << "        <Grid Name=\"particles\" GridType=\"Uniform\">\n"
        << "          <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << n << "\" NodesPerElement=\"1\">\n"
        << "            " << data_item<std::int64_t>(n, s.particle_index_path) << "\n"
        << "          </Topology>\n"
        << geometry;
    // Every column but the geometry, global_id last.
    const auto attribute = [&](const SnapshotColumn& c) {
      const std::string path = base + c.name;
      const std::size_t width = c.width(s.dimension);
      const char* type = width == 0 ? "Scalar" : width == 3 ? "Vector" : "Matrix";
      const std::string dims = width == 0 ? n : n + " " + std::to_string(width);
      switch (c.type) {
        case ColumnType::real: return xdmf_attribute<double>(c.name, type, dims, path);
        case ColumnType::int64: return xdmf_attribute<std::int64_t>(c.name, type, dims, path);
        case ColumnType::int32: break;
      }
      return xdmf_attribute<std::int32_t>(c.name, type, dims, path);
    };
    for (const SnapshotColumn& c : snapshot_columns())
      if (c.name != kGeometryColumn && c.name != kRowIdColumn && s.omitted.count(c.name) == 0) out << attribute(c);
    out << attribute(snapshot_column(kRowIdColumn)) << "        </Grid>\n";
    if (s.bonds > 0) {
      const std::string m = std::to_string(s.bonds);
      out << "        <Grid Name=\"bonds\" GridType=\"Uniform\">\n"
          << "          <Topology TopologyType=\"Polyline\" NumberOfElements=\"" << m << "\" NodesPerElement=\"2\">\n"
          << "            " << data_item<std::int64_t>(m + " 2", s.bonds_path) << "\n"
          << "          </Topology>\n"
          << geometry << "        </Grid>\n";
    }
  }
  out << "      </Grid>\n";
  return out.str();
}

// Opens a snapshots file for reading and checks it is one of ours.
Handle open_snapshot_file(const std::string& h5_file) {
  silence_hdf5_error_printing();
  std::error_code ec;
  if (!fs::is_regular_file(h5_file, ec)) throw std::runtime_error(h5_file + ": no such snapshot file");
  const htri_t is_hdf5 = H5Fis_hdf5(h5_file.c_str());
  if (is_hdf5 < 0) fail(h5_file, "cannot be read");
  if (is_hdf5 == 0) {
    H5Eclear2(H5E_DEFAULT);
    throw std::runtime_error(h5_file + ": not an HDF5 file (corrupt or not a numfrac snapshot file)");
  }
  Handle file = checked(H5Fopen(h5_file.c_str(), H5F_ACC_RDONLY, unlocked_file_access(h5_file).get()), H5Fclose,
                        h5_file, "cannot open HDF5 file");

  const std::string not_ours = "not a numfrac snapshot file: ";
  const htri_t has_format = H5Aexists(file.get(), kFormatAttribute);
  if (has_format < 0) fail(h5_file, "cannot read the root attributes (corrupt?)");
  if (has_format == 0) throw std::runtime_error(h5_file + ": " + not_ours + "no root attribute 'format'");
  const std::string what = "cannot read the root attribute 'format'";
  Handle attribute = checked(H5Aopen(file.get(), kFormatAttribute, H5P_DEFAULT), H5Aclose, h5_file, what);
  Handle type = checked(H5Aget_type(attribute.get()), H5Tclose, h5_file, what);
  if (H5Tget_class(type.get()) != H5T_STRING)
    throw std::runtime_error(h5_file + ": " + not_ours + "root attribute 'format' is not a string");
  std::string format;
  const htri_t variable = H5Tis_variable_str(type.get());
  if (variable < 0) fail(h5_file, what);
  if (variable > 0) {
    char* text = nullptr;
    Handle memory_type = checked(H5Tcopy(H5T_C_S1), H5Tclose, h5_file, what);
    check(H5Tset_size(memory_type.get(), H5T_VARIABLE), h5_file, what);
    check(H5Aread(attribute.get(), memory_type.get(), &text), h5_file, what);
    if (text != nullptr) format = text;
    H5free_memory(text);
  } else {
    const std::size_t size = H5Tget_size(type.get());
    if (size == 0) fail(h5_file, what);
    std::string buffer(size, '\0');
    check(H5Aread(attribute.get(), type.get(), buffer.data()), h5_file, what);
    format = buffer.substr(0, buffer.find('\0'));
  }
  if (format != kFormatName)
    throw std::runtime_error(h5_file + ": " + not_ours + "format is '" + format + "', expected '" + kFormatName + "'");
  return file;
}

std::size_t count_snapshots(hid_t file, const std::string& h5_file) {
  std::size_t count = 0;
  for (;; ++count) {
    const htri_t exists = H5Lexists(file, group_name(count).c_str(), H5P_DEFAULT);
    if (exists < 0) fail(h5_file, "cannot list the snapshot groups (corrupt?)");
    if (exists == 0) return count;
  }
}

template <class T>
T read_scalar_attribute(hid_t group, const char* name, const std::string& file, const std::string& where) {
  const htri_t exists = H5Aexists(group, name);
  if (exists < 0) fail(file, "cannot read the attributes of " + where);
  if (exists == 0)
    throw std::runtime_error(file + ": " + where + " has no attribute '" + name + "' (incomplete snapshot?)");
  const std::string what = "cannot read attribute '" + std::string(name) + "' of " + where;
  Handle attribute = checked(H5Aopen(group, name, H5P_DEFAULT), H5Aclose, file, what);
  Handle space = checked(H5Aget_space(attribute.get()), H5Sclose, file, what);
  if (H5Sget_simple_extent_npoints(space.get()) != 1)
    throw std::runtime_error(file + ": attribute '" + name + "' of " + where + " is not a single value");
  T value{};
  check(H5Aread(attribute.get(), H5Types<T>::memory(), &value), file, what);
  return value;
}

// Reads a dataset and checks its shape: `columns` == 0 for one-dimensional, `rows` < 0 to accept any count.
template <class T>
std::vector<T> read_dataset(hid_t group, const std::string& group_path, const char* name, long long rows,
                            std::size_t columns, const std::string& file, std::size_t* rows_read = nullptr) {
  const std::string path = group_path + "/" + name;
  const htri_t exists = H5Lexists(group, name, H5P_DEFAULT);
  if (exists < 0) fail(file, "cannot look up dataset " + path);
  if (exists == 0) throw std::runtime_error(file + ": dataset " + path + " is missing (incomplete snapshot?)");
  const std::string what = "cannot read dataset " + path;
  Handle dataset = checked(H5Dopen2(group, name, H5P_DEFAULT), H5Dclose, file, what + " (dangling link?)");
  Handle space = checked(H5Dget_space(dataset.get()), H5Sclose, file, what);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0) fail(file, what);
  std::array<hsize_t, 2> dims{0, 0};
  const int expected_rank = columns == 0 ? 1 : 2;
  if (rank != expected_rank || H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr) < 0 ||
      (columns != 0 && dims[1] != columns) || (rows >= 0 && dims[0] != static_cast<hsize_t>(rows))) {
    H5Eclear2(H5E_DEFAULT);
    std::string expected = (rows >= 0 ? std::to_string(rows) : std::string("M"));
    if (columns != 0) expected += " x " + std::to_string(columns);
    throw std::runtime_error(file + ": dataset " + path + " has the wrong shape (expected " + expected + ")");
  }
  std::vector<T> values(static_cast<std::size_t>(dims[0]) * (columns == 0 ? 1 : columns));
  if (!values.empty())
    check(H5Dread(dataset.get(), H5Types<T>::memory(), H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()), file, what);
  if (rows_read != nullptr) *rows_read = static_cast<std::size_t>(dims[0]);
  return values;
}

}  // namespace

namespace {

// The kept particles' values of a field (or derived quantity) into the column of its name.
template <class T>
void append_rows(SnapshotData& s, std::string_view name, const std::vector<T>& values,
                 const std::vector<std::size_t>& kept) {
  using Form = ColumnForm<T>;
  std::vector<typename Form::element>& out = s.column<typename Form::element>(name);
  out.reserve(out.size() + kept.size() * std::max<std::size_t>(Form::width, 1));
  for (const std::size_t a : kept) Form::append(out, values[a]);
}

}  // namespace

template <int D>
SnapshotData make_snapshot(const Particles<D>& p, const Bonds<D>& b, std::int64_t step, double time,
                           const SnapshotSelection& selection) {
  SnapshotData s;
  s.step = step;
  s.time = time;
  s.dimension = D;
  const std::size_t n = p.n_owned;
  for (const SnapshotColumn& c : snapshot_columns())
    if (!c.required && !c.supplied && !selection.columns.empty() &&
        std::find(selection.columns.begin(), selection.columns.end(), c.name) == selection.columns.end())
      s.omitted.emplace_back(c.name);
  // Rows: the owned particles the selection keeps, in local order.
  std::vector<std::int64_t> row_of(p.size(), -1);
  std::vector<std::size_t> kept;
  for (std::size_t a = 0; a < n; ++a)
    if (selection.keeps(a)) {
      row_of[a] = static_cast<std::int64_t>(kept.size());
      kept.push_back(a);
    }
  // The written fields (model/particles.hpp), then the derived quantities (model/bonds.hpp), each into the
  // column of its name.
  Particles<D>::List::for_each([&](const auto& field) {
    if ((field.use & kFieldWritten) && s.holds(field.name)) append_rows(s, field.name, p.*field.member, kept);
  });
  std::apply(
      [&](const auto&... quantity) {
        const auto derive = [&](const auto& q) {
          if (!s.holds(q.name)) return;
          std::vector<typename std::decay_t<decltype(q)>::value_type> values;
          q.evaluate(p, b, values);
          append_rows(s, q.name, values, kept);
        };
        (derive(quantity), ...);
      },
      derived_fields<D>());
  for (const auto& [name, values] : selection.supplied) {
    if (!snapshot_column(name).supplied) throw std::logic_error("the snapshot column '" + name + "' is not supplied");
    if (values.size() < n)
      throw std::logic_error("the supplied column '" + name + "' has " + std::to_string(values.size()) +
                             " values for " + std::to_string(n) + " particles");
    if (selection.columns.empty() ||
        std::find(selection.columns.begin(), selection.columns.end(), name) != selection.columns.end())
      append_rows(s, name, values, kept);
  }
  // Ghost rows are another rank's particles: a bond reaching one is that rank's to draw.
  if (selection.bonds)
    for (std::size_t k = 0; k < b.size(); ++k) {
      if (b.alive[k] == 0) continue;
      const std::int64_t ri = row_of[static_cast<std::size_t>(b.i[k])], rj = row_of[static_cast<std::size_t>(b.j[k])];
      if (ri >= 0 && rj >= 0) s.bonds.insert(s.bonds.end(), {ri, rj});
    }
  return s;
}

template SnapshotData make_snapshot<2>(const Particles<2>&, const Bonds<2>&, std::int64_t, double,
                                       const SnapshotSelection&);
template SnapshotData make_snapshot<3>(const Particles<3>&, const Bonds<3>&, std::int64_t, double,
                                       const SnapshotSelection&);

struct SnapshotWriter::Impl {
  std::string h5_path;
  std::string xdmf_path;
  Handle file;
  bool parallel = false;
  MPI_Comm comm = MPI_COMM_NULL;
  int rank = 0;
  Handle transfer;  // collective data transfer (parallel)
  // Whether every rank says yes (one rank: what it says).
  bool all(bool mine) const {
    if (!parallel) return mine;
    int in = mine ? 1 : 0, out = 0;
    MPI_Allreduce(&in, &out, 1, MPI_INT, MPI_LAND, comm);
    return out != 0;
  }
  RowBlock rows_of(const SnapshotData& s) const {
    return {static_cast<hsize_t>(s.rows_in_file()), static_cast<hsize_t>(s.row_offset), s.global_id().size(),
            parallel ? transfer.get() : H5P_DEFAULT};
  }
  RowBlock bonds_of(const SnapshotData& s) const {
    return {static_cast<hsize_t>(s.bonds_in_file()), static_cast<hsize_t>(s.bond_offset), s.bonds.size() / 2,
            parallel ? transfer.get() : H5P_DEFAULT};
  }
  std::vector<StoredSnapshot> stored;
  std::vector<std::string> xdmf_fragments;  // one per stored snapshot, so a rewrite only concatenates

  // Connectivity of the last snapshot that wrote its own, to detect an unchanged one and link to it instead.
  std::vector<std::int64_t> last_bonds;
  std::int64_t last_bond_offset = 0, last_bond_total = 0;
  std::string last_bonds_path;
  std::size_t last_particle_count = 0;
  std::string last_particle_index_path;

  void write_snapshot(const SnapshotData& s, const std::string& group_path, StoredSnapshot& record);
  void link_or_write_shared(hid_t group, const std::string& group_path, StoredSnapshot& record, const SnapshotData& s);
  void rewrite_xdmf() const;
  // Creates the directory and the file (collectively when parallel).
  void create(const std::string& directory);
  void remove_file();
};

void SnapshotWriter::Impl::write_snapshot(const SnapshotData& s, const std::string& group_path,
                                          StoredSnapshot& record) {
  Handle group = checked(H5Gcreate2(file.get(), group_path.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose,
                         h5_path, "cannot create group " + group_path);
  const RowBlock n = rows_of(s);
  for (const SnapshotColumn& c : snapshot_columns()) {
    if (!s.holds(c.name)) continue;
    const std::string path = group_path + "/" + c.name;
    const std::size_t width = c.width(s.dimension);
    std::visit([&](const auto& values) { write_dataset(group.get(), path, values, n, width, h5_path); },
               s.values(c.name));
  }
  link_or_write_shared(group.get(), group_path, record, s);
  // Attributes last: a group without them was interrupted mid-write, and read_snapshot says so.
  write_scalar_attribute<std::int64_t>(group.get(), "step", s.step, h5_path, group_path);
  write_scalar_attribute<double>(group.get(), "time", s.time, h5_path, group_path);
  write_scalar_attribute<std::int32_t>(group.get(), "dimension", s.dimension, h5_path, group_path);
}

// Bond connectivity (and the particle row index) rarely changes between snapshots but can be large: an unchanged
// one becomes a soft link to the dataset that holds it, which HDF5 readers (and read_snapshot) follow unaided.
void SnapshotWriter::Impl::link_or_write_shared(hid_t group, const std::string& group_path, StoredSnapshot& record,
                                                const SnapshotData& s) {
  const auto n = static_cast<std::size_t>(s.rows_in_file());
  if (!last_particle_index_path.empty() && last_particle_count == n) {
    check(H5Lcreate_soft(last_particle_index_path.c_str(), group, kParticleIndexDataset, H5P_DEFAULT, H5P_DEFAULT),
          h5_path, "cannot link " + group_path + "/" + kParticleIndexDataset);
    record.particle_index_path = last_particle_index_path;
  } else {
    const RowBlock block = rows_of(s);
    std::vector<std::int64_t> rows(block.rows);
    for (std::size_t k = 0; k < block.rows; ++k) rows[k] = static_cast<std::int64_t>(block.offset + k);
    record.particle_index_path = group_path + "/" + kParticleIndexDataset;
    write_dataset(group, record.particle_index_path, rows, block, 0, h5_path);
  }
  // Unchanged on every rank (its block of bonds, at the same place) is unchanged.
  if (all(!last_bonds_path.empty() && last_bonds == s.bonds && last_bond_offset == s.bond_offset &&
          last_bond_total == s.bonds_in_file())) {
    check(H5Lcreate_soft(last_bonds_path.c_str(), group, "bonds", H5P_DEFAULT, H5P_DEFAULT), h5_path,
          "cannot link " + group_path + "/bonds");
    record.bonds_path = last_bonds_path;
  } else {
    record.bonds_path = group_path + "/bonds";
    write_dataset(group, record.bonds_path, s.bonds, bonds_of(s), 2, h5_path);
  }
}

void SnapshotWriter::Impl::rewrite_xdmf() const {
  std::string text =
      "<?xml version=\"1.0\" ?>\n"
      "<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n"
      "<Xdmf Version=\"3.0\" xmlns:xi=\"http://www.w3.org/2001/XInclude\">\n"
      "  <Domain>\n"
      "    <Grid Name=\"numfrac\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (const std::string& fragment : xdmf_fragments) text += fragment;
  text +=
      "    </Grid>\n"
      "  </Domain>\n"
      "</Xdmf>\n";

  // Written under a temporary name and renamed over the old file (atomic on POSIX), so a reader never sees a
  // half-written XDMF and a failure leaves the previous one intact.
  const std::string temp_path = xdmf_path + kXdmfTempSuffix;
  {
    std::ofstream out(temp_path, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error(temp_path + ": cannot open for writing");
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    out.close();
    if (!out) {
      std::error_code ignored;
      fs::remove(temp_path, ignored);
      throw std::runtime_error(temp_path + ": write failed (disk full?)");
    }
  }
  std::error_code ec;
  fs::rename(temp_path, xdmf_path, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(temp_path, ignored);
    throw std::runtime_error(xdmf_path + ": cannot replace with " + temp_path + ": " + ec.message());
  }
}

SnapshotWriter::SnapshotWriter(const std::string& directory) : impl_(std::make_unique<Impl>()) {
  impl_->create(directory);
}

// Any int can be a valid Fortran handle (MPICH's are negative for communicators made at run time, such as
// numfrac's duplicates): so the one-process writer is a constructor of its own, not a sentinel value.
SnapshotWriter::SnapshotWriter(const std::string& directory, int mpi_comm_fortran) : impl_(std::make_unique<Impl>()) {
  Impl& w = *impl_;
  w.comm = MPI_Comm_f2c(mpi_comm_fortran);
  int size = 1;
  MPI_Comm_size(w.comm, &size);
  MPI_Comm_rank(w.comm, &w.rank);
  w.parallel = size > 1;
  w.create(directory);
}

void SnapshotWriter::Impl::create(const std::string& directory) {
  silence_hdf5_error_printing();
  Impl& w = *this;
  const fs::path dir(directory);
  w.h5_path = (dir / kH5FileName).string();
  w.xdmf_path = (dir / kXdmfFileName).string();

  std::string problem;
  if (w.rank == 0) {
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec || !fs::is_directory(dir, ec))
      problem = directory + ": cannot create the snapshot directory" +
                (ec ? ": " + ec.message() : std::string(" (a file has that name)"));
    // A previous run's XDMF would point into the snapshots.h5 we are about to truncate.
    if (problem.empty()) {
      fs::remove(w.xdmf_path, ec);
      if (ec) problem = w.xdmf_path + ": cannot remove the previous run's file: " + ec.message();
    }
  }
  if (!w.all(problem.empty()))
    throw std::runtime_error(problem.empty() ? directory + ": rank 0 could not prepare the snapshot directory"
                                             : problem);

  const Handle access = unlocked_file_access(w.h5_path);
  if (w.parallel) {
    check(H5Pset_fapl_mpio(access.get(), w.comm, MPI_INFO_NULL), w.h5_path, "cannot set MPI-IO file access");
    w.transfer = checked(H5Pcreate(H5P_DATASET_XFER), H5Pclose, w.h5_path, "cannot create a transfer property list");
    check(H5Pset_dxpl_mpio(w.transfer.get(), H5FD_MPIO_COLLECTIVE), w.h5_path, "cannot set collective transfers");
  }
  try {
    w.file = checked(H5Fcreate(w.h5_path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, access.get()), H5Fclose, w.h5_path,
                     "cannot create HDF5 file");
    write_string_attribute(w.file.get(), kFormatAttribute, kFormatName, w.h5_path);
    check(H5Fflush(w.file.get(), H5F_SCOPE_LOCAL), w.h5_path, "cannot flush");
  } catch (...) {
    w.remove_file();
    throw;
  }
}

// A file that holds no snapshot yet (its creation or first write failed: a full disk) goes, rather than stay
// as an empty or header-only snapshots.h5.
void SnapshotWriter::Impl::remove_file() {
  if (file.valid()) file.close();
  H5Eclear2(H5E_DEFAULT);
  if (rank == 0) {
    std::error_code ignored;
    fs::remove(h5_path, ignored);
  }
}

SnapshotWriter::~SnapshotWriter() {
  try {
    close();
  } catch (...) {
    // Nothing sensible to do with a close failure while unwinding or tearing down; close() reports it.
  }
}

void SnapshotWriter::write(const SnapshotData& snapshot) {
  Impl& w = *impl_;
  if (!w.file.valid()) throw std::runtime_error(w.h5_path + ": snapshot written after the writer was closed");
  validate(snapshot);

  StoredSnapshot record;
  record.group = group_name(w.stored.size());
  record.time = snapshot.time;
  record.dimension = snapshot.dimension;
  record.particles = static_cast<std::size_t>(snapshot.rows_in_file());
  record.bonds = static_cast<std::size_t>(snapshot.bonds_in_file());
  for (const SnapshotColumn& c : snapshot_columns())
    if (!snapshot.holds(c.name)) record.omitted.insert(c.name);
  const std::string group_path = "/" + record.group;
  try {
    w.write_snapshot(snapshot, group_path, record);
    check(H5Fflush(w.file.get(), H5F_SCOPE_LOCAL), w.h5_path, "cannot flush after writing " + group_path);
  } catch (...) {
    // Drop the partial group so the file holds only whole snapshots and the next write can reuse the name.
    if (H5Lexists(w.file.get(), record.group.c_str(), H5P_DEFAULT) > 0)
      H5Ldelete(w.file.get(), record.group.c_str(), H5P_DEFAULT);
    H5Eclear2(H5E_DEFAULT);
    if (w.stored.empty()) w.remove_file();
    throw;
  }

  if (record.bonds_path == group_path + "/bonds") {
    w.last_bonds = snapshot.bonds;
    w.last_bond_offset = snapshot.bond_offset;
    w.last_bond_total = snapshot.bonds_in_file();
    w.last_bonds_path = record.bonds_path;
  }
  w.last_particle_count = record.particles;
  w.last_particle_index_path = record.particle_index_path;
  w.xdmf_fragments.push_back(xdmf_fragment(record));
  w.stored.push_back(std::move(record));
  // The snapshot is in the HDF5 file whatever happens next; a failed XDMF rewrite leaves the previous XDMF,
  // and the next successful one lists this snapshot too.
  if (w.rank == 0) w.rewrite_xdmf();
}

void SnapshotWriter::close() {
  if (!impl_->file.valid()) return;
  const bool flushed = H5Fflush(impl_->file.get(), H5F_SCOPE_LOCAL) >= 0;
  const bool closed = impl_->file.close();
  if (!flushed || !closed) fail(impl_->h5_path, "cannot close HDF5 file (data may be lost)");
}

std::size_t SnapshotWriter::count() const { return impl_->stored.size(); }

SnapshotData read_snapshot(const std::string& h5_file, std::size_t index) {
  Handle file = open_snapshot_file(h5_file);
  const std::string name = group_name(index);
  const htri_t exists = H5Lexists(file.get(), name.c_str(), H5P_DEFAULT);
  if (exists < 0) fail(h5_file, "cannot look up group /" + name);
  if (exists == 0)
    throw std::runtime_error(h5_file + ": no snapshot " + std::to_string(index) + " (the file holds " +
                             std::to_string(count_snapshots(file.get(), h5_file)) + ")");
  const std::string group_path = "/" + name;
  Handle group =
      checked(H5Gopen2(file.get(), name.c_str(), H5P_DEFAULT), H5Gclose, h5_file, "cannot open group " + group_path);

  SnapshotData s;
  s.step = read_scalar_attribute<std::int64_t>(group.get(), "step", h5_file, group_path);
  s.time = read_scalar_attribute<double>(group.get(), "time", h5_file, group_path);
  s.dimension = read_scalar_attribute<std::int32_t>(group.get(), "dimension", h5_file, group_path);
  if (s.dimension != 2 && s.dimension != 3)
    throw std::runtime_error(h5_file + ": " + group_path + " has dimension " + std::to_string(s.dimension));

  std::size_t n = 0;
  s.global_id() = read_dataset<std::int64_t>(group.get(), group_path, kRowIdColumn, -1, 0, h5_file, &n);
  const auto rows = static_cast<long long>(n);
  for (const SnapshotColumn& c : snapshot_columns()) {
    if (c.name == kRowIdColumn) continue;
    // A snapshot limited to some fields lacks the others; a missing required one is an incomplete snapshot.
    if (!c.required && H5Lexists(group.get(), c.name.c_str(), H5P_DEFAULT) == 0) {
      if (!c.supplied) s.omitted.push_back(c.name);  // a supplied one is held only where it has values
      continue;
    }
    const std::size_t width = c.width(s.dimension);
    std::visit(
        [&](auto& values) {
          using T = typename std::decay_t<decltype(values)>::value_type;
          values = read_dataset<T>(group.get(), group_path, c.name.c_str(), rows, width, h5_file);
        },
        s.values(c.name));
  }
  s.bonds = read_dataset<std::int64_t>(group.get(), group_path, "bonds", -1, 2, h5_file);
  return s;
}

std::size_t snapshot_count(const std::string& h5_file) {
  Handle file = open_snapshot_file(h5_file);
  return count_snapshots(file.get(), h5_file);
}

}  // namespace numfrac

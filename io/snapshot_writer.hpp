// Snapshots: one HDF5 file per run (snapshots.h5) with a group per snapshot, and an XDMF file
// (snapshots.xdmf) that ParaView opens: particles as a Polyvertex grid and live bonds as Polyline cells,
// one temporal collection. The XDMF file is rewritten (temporary name, then rename) after every snapshot,
// so it only ever points at complete snapshots; the HDF5 file is flushed after each.
#pragma once

#include <algorithm>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "model/bonds.hpp"
#include "model/particles.hpp"

namespace numfrac {

// The particle columns of a snapshot, derived from the declarations, so that marking a particle field
// kFieldWritten (model/particles.hpp) or adding a derived field (model/bonds.hpp, derived_fields) is all a new
// column takes: make_snapshot, the writer, its checks, the XDMF index, the reader and the distributed gather
// iterate this table. Each column has the name of its field, and its width and element type follow the field's
// value type: a vector takes 3 values per row (z = 0 in 2D), the orientation 1 (2D angle, a one-dimensional
// dataset) or 4 (3D quaternion w, x, y, z), a double 1, a 64-bit integer int64 and a narrower one int32 (a
// compile error for any other type). Order: global_id first (the rows' identity, read first), then the written
// fields in declaration order, each derived field after the column its declaration names.
enum class ColumnType { real, int64, int32 };
struct SnapshotColumn {
  std::string name;
  ColumnType type = ColumnType::real;
  std::size_t width_2d = 0, width_3d = 0;  // values per row; 0: a one-dimensional dataset
  bool required = false;                   // global_id and position (the XDMF geometry): every snapshot holds them
  bool supplied = false;  // a run part's column (SnapshotSelection::supplied): only where that part is on
  std::size_t width(int dimension) const { return dimension == 2 ? width_2d : width_3d; }
  std::size_t values_per_row(int dimension) const { return std::max<std::size_t>(width(dimension), 1); }
};
const std::vector<SnapshotColumn>& snapshot_columns();
// The column of that name; std::logic_error for a name that is none.
const SnapshotColumn& snapshot_column(std::string_view name);

// One column's values, in the element type of its column.
using ColumnValues = std::variant<std::vector<double>, std::vector<std::int64_t>, std::vector<std::int32_t>>;

// Plain, dimension-independent copy of one snapshot (what the writer stores; what tests read back): per column
// of snapshot_columns(), values_per_row values per particle row, looked up by the column's name.
class SnapshotData {
 public:
  std::int64_t step = 0;
  double time = 0.0;
  int dimension = 3;
  std::vector<std::int64_t> bonds;  // live bonds, 2 particle indices (rows of the columns) per bond
  // Columns of snapshot_columns() this snapshot does not hold ([output] snapshot_fields); empty: it holds all
  // (a supplied column is never listed: it is held where it has values).
  std::vector<std::string> omitted;
  bool holds(const std::string& column) const;

  // A column's values (empty where none were given, as in a column not held). The non-const forms create the
  // column on first use. std::logic_error for a name that is no column or the wrong element type.
  template <class T>
  std::vector<T>& column(std::string_view name) {
    return std::get<std::vector<T>>(values_checked(name, ColumnValues(std::in_place_type<std::vector<T>>).index()));
  }
  template <class T>
  const std::vector<T>& column(std::string_view name) const {
    return std::get<std::vector<T>>(values_checked(name, ColumnValues(std::in_place_type<std::vector<T>>).index()));
  }
  std::vector<double>& real(std::string_view name) { return column<double>(name); }
  const std::vector<double>& real(std::string_view name) const { return column<double>(name); }
  std::vector<std::int64_t>& int64(std::string_view name) { return column<std::int64_t>(name); }
  const std::vector<std::int64_t>& int64(std::string_view name) const { return column<std::int64_t>(name); }
  std::vector<std::int32_t>& int32(std::string_view name) { return column<std::int32_t>(name); }
  const std::vector<std::int32_t>& int32(std::string_view name) const { return column<std::int32_t>(name); }
  // Any column, in its element type (for code that handles every column alike).
  ColumnValues& values(std::string_view name);
  const ColumnValues& values(std::string_view name) const;
  // The two columns every snapshot holds.
  std::vector<std::int64_t>& global_id() { return int64("global_id"); }
  const std::vector<std::int64_t>& global_id() const { return int64("global_id"); }
  std::vector<double>& position() { return real("position"); }  // m, 3 per particle
  const std::vector<double>& position() const { return real("position"); }

  // A collective write on several ranks: this rank holds rows [row_offset, row_offset + rows) of total_rows,
  // and bonds [bond_offset, bond_offset + bonds) of total_bonds; bond ends are global rows. Negative totals:
  // one writer holds everything (the defaults).
  std::int64_t row_offset = 0, total_rows = -1;
  std::int64_t bond_offset = 0, total_bonds = -1;
  std::int64_t rows_in_file() const {
    return total_rows >= 0 ? total_rows : static_cast<std::int64_t>(global_id().size());
  }
  std::int64_t bonds_in_file() const {
    return total_bonds >= 0 ? total_bonds : static_cast<std::int64_t>(bonds.size() / 2);
  }

 private:
  // The column's values, checked to hold the alternative `type_index` of ColumnValues (the caller's type).
  ColumnValues& values_checked(std::string_view name, std::size_t type_index);
  const ColumnValues& values_checked(std::string_view name, std::size_t type_index) const;
  std::map<std::string, ColumnValues, std::less<>> columns_;
};

// Names a snapshot may be limited to ([output] snapshot_fields): the columns, and "bonds" (the connectivity).
std::vector<std::string> snapshot_field_names();

// What a snapshot holds: the columns (empty: all; the required ones always), whether it holds the live bonds,
// and which particles (keep: per local particle, owned and ghosts, 1 = written; empty: every owned one).
struct SnapshotSelection {
  std::vector<std::string> columns;
  bool bonds = true;
  std::vector<std::uint8_t> keep;
  bool keeps(std::size_t a) const { return keep.empty() || keep[a] != 0; }
  // The supplied columns' values (snapshot_columns(), SnapshotColumn::supplied), one per owned particle, by
  // column name; a supplied column not given here is omitted, so runs without its part keep their files.
  std::map<std::string, std::vector<std::int64_t>, std::less<>> supplied;
};

// The owned particles (those the selection keeps) and the live bonds between them.
template <int D>
SnapshotData make_snapshot(const Particles<D>& p, const Bonds<D>& b, std::int64_t step, double time,
                           const SnapshotSelection& selection = {});

class SnapshotWriter {
 public:
  // Creates (truncates) DIR/snapshots.h5; writes DIR/snapshots.xdmf after each snapshot.
  explicit SnapshotWriter(const std::string& directory);
  // Collective over the ranks of an MPI communicator (its Fortran handle, MPI_Comm_c2f: io/ takes no
  // Communicator). Every rank calls write() with its block of rows (SnapshotData::row_offset); parallel HDF5
  // writes them collectively into one file, and rank 0 writes the XDMF.
  SnapshotWriter(const std::string& directory, int mpi_comm_fortran);
  ~SnapshotWriter();
  SnapshotWriter(const SnapshotWriter&) = delete;
  SnapshotWriter& operator=(const SnapshotWriter&) = delete;

  void write(const SnapshotData& snapshot);
  void close();
  std::size_t count() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Reads snapshot number `index` (0-based, in writing order) back from an snapshots.h5 file.
SnapshotData read_snapshot(const std::string& h5_file, std::size_t index);
std::size_t snapshot_count(const std::string& h5_file);

}  // namespace numfrac

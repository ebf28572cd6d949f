// Snapshots: one HDF5 file per run (snapshots.h5) with a group per snapshot, and an XDMF file
// (snapshots.xdmf) that ParaView opens: particles as a Polyvertex grid and live bonds as Polyline cells,
// one temporal collection. The XDMF file is rewritten (temporary name, then rename) after every snapshot,
// so it only ever points at complete snapshots; the HDF5 file is flushed after each.
#pragma once

#include <algorithm>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "model/bonds.hpp"
#include "model/particles.hpp"

namespace numfrac {

// Plain, dimension-independent copy of one snapshot (what the writer stores; what tests read back).
// Vectors are 3 components per particle (z = 0 in 2D); orientation is 1 value (2D angle, rad) or
// 4 (3D quaternion w, x, y, z) per particle.
struct SnapshotData {
  std::int64_t step = 0;
  double time = 0.0;
  int dimension = 3;
  std::vector<std::int64_t> global_id;
  std::vector<double> position;            // m, 3 per particle
  std::vector<double> velocity;            // m/s, 3 per particle
  std::vector<double> displacement;        // m, 3 per particle
  std::vector<double> orientation;         // 1 or 4 per particle
  std::vector<std::int32_t> broken_bonds;  // per particle
  std::vector<double> mass;                // kg, per particle
  std::vector<std::int64_t> bonds;         // live bonds, 2 particle indices (rows of the arrays above) per bond
  // Columns of snapshot_columns() this snapshot does not hold ([output] snapshot_fields); empty: it holds all.
  std::vector<std::string> omitted;
  bool holds(const std::string& column) const;

  // A collective write on several ranks: this rank holds rows [row_offset, row_offset + rows) of total_rows,
  // and bonds [bond_offset, bond_offset + bonds) of total_bonds; bond ends are global rows. Negative totals:
  // one writer holds everything (the defaults).
  std::int64_t row_offset = 0, total_rows = -1;
  std::int64_t bond_offset = 0, total_bonds = -1;
  std::int64_t rows_in_file() const {
    return total_rows >= 0 ? total_rows : static_cast<std::int64_t>(global_id.size());
  }
  std::int64_t bonds_in_file() const {
    return total_bonds >= 0 ? total_bonds : static_cast<std::int64_t>(bonds.size() / 2);
  }
};

// The particle columns of a snapshot, declared once: make_snapshot, the writer, its checks, the XDMF index and
// the reader all iterate this table, in its order. Each is a particle field marked kFieldWritten
// (model/particles.hpp) or a derived quantity (model/bonds.hpp, derived_fields) of the same name; make_snapshot
// fails on a written field without a column. Vectors take 3 values per row (z = 0 in 2D), the orientation 1
// (2D angle, a one-dimensional dataset) or 4 (3D quaternion w, x, y, z).
struct SnapshotColumn {
  const char* name;
  std::size_t width_2d, width_3d;                     // values per row; 0: a one-dimensional dataset
  std::vector<double> SnapshotData::*real = nullptr;  // the member that holds it: one of the three
  std::vector<std::int64_t> SnapshotData::*int64 = nullptr;
  std::vector<std::int32_t> SnapshotData::*int32 = nullptr;
  bool required = false;  // global_id and position: every snapshot holds them
  std::size_t width(int dimension) const { return dimension == 2 ? width_2d : width_3d; }
  std::size_t values_per_row(int dimension) const { return std::max<std::size_t>(width(dimension), 1); }
};
const std::vector<SnapshotColumn>& snapshot_columns();
// Names a snapshot may be limited to ([output] snapshot_fields): the columns, and "bonds" (the connectivity).
std::vector<std::string> snapshot_field_names();

// What a snapshot holds: the columns (empty: all; the required ones always), whether it holds the live bonds,
// and which particles (keep: per local particle, owned and ghosts, 1 = written; empty: every owned one).
struct SnapshotSelection {
  std::vector<std::string> columns;
  bool bonds = true;
  std::vector<std::uint8_t> keep;
  bool keeps(std::size_t a) const { return keep.empty() || keep[a] != 0; }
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

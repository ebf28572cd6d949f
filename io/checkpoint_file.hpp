// Checkpoint files (docs/checkpoint-restart.md): one HDF5 file per checkpoint, written collectively by every
// rank (parallel HDF5, as the snapshots are) under a temporary name in the same directory, flushed to disk and
// renamed, so that a checkpoint is complete or absent. The file holds tables of rows (each row a record of
// whole 64-bit words, stored as the words' bits so nothing is converted), strings, and per table a checksum
// that the reader verifies. What the tables hold is the run layer's business (src/run/checkpoint.hpp); this
// layer knows rows, words and files.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace numfrac {

inline constexpr std::int64_t kCheckpointFormatVersion = 1;

// One table: total_rows rows of `width` words each. A writer holds its block [row_offset, row_offset + rows) in
// values (rows x width doubles whose bits are stored); a reader gets every row, or with a row filter only the
// rows it keeps, their indices in row_index.
struct CheckpointTable {
  std::string name;
  std::string layout;  // what a row holds ("field:words,..."), checked against the reader's own on restore
  std::size_t width = 0;
  std::int64_t total_rows = 0, row_offset = 0;
  std::vector<double> values;
  bool filtered = false;                // read through a row filter: values hold the kept rows only
  std::vector<std::int64_t> row_index;  // filtered: each held row's index in the table, ascending
  std::size_t rows() const { return width ? values.size() / width : 0; }
  const double* row(std::size_t r) const { return values.data() + r * width; }
  // The row of table index `index`, or nullptr when the table has no such row or it was not kept.
  const double* find_row(std::int64_t index) const;
};

// Which rows of a table a reader keeps: keep(index, row) for each row of the table (`width` words, the file's).
struct CheckpointRowFilter {
  std::string table;
  std::function<bool(std::int64_t index, const double* row, std::size_t width)> keep;
};

struct CheckpointContents {
  std::int64_t format_version = kCheckpointFormatVersion;
  std::vector<std::pair<std::string, std::string>> strings;  // name -> text (the scene, its hash, ...)
  std::vector<CheckpointTable> tables;
  const std::string* string(const std::string& name) const;
  const CheckpointTable* table(const std::string& name) const;
};

// Writes `contents` to path collectively over the MPI communicator (its Fortran handle; one process: a serial
// file): every rank passes the same strings and tables of the same names and widths, each with its own block
// of rows. Temporary name path + ".tmp", fsync, rename. Throws std::runtime_error naming the file.
void write_checkpoint_file(const std::string& path, const CheckpointContents& contents, int mpi_comm_fortran);

// Reads a whole checkpoint file (every row of every table), verifying its format version and every table's and
// string's checksum. Throws InputError naming the file and what is wrong.
CheckpointContents read_checkpoint_file(const std::string& path);
// The same, keeping of the tables named in `filters` only the rows their filter keeps: the tables are read in
// blocks of rows, each block's checksum added up and the block dropped but for its kept rows, so that memory
// holds the kept rows and one block (every table's checksum is still verified over all its rows).
CheckpointContents read_checkpoint_file(const std::string& path, const std::vector<CheckpointRowFilter>& filters);

// Only the strings (scene text and hash, ...), verified: what the command line needs before a run is set up.
CheckpointContents read_checkpoint_strings(const std::string& path);

// DIR/checkpoint_<step>.h5, the step zero-padded so that names sort by step.
std::string checkpoint_path(const std::string& directory, std::int64_t step);
// The checkpoints in directory, oldest first; the older ones beyond the newest `keep` are removed (rank 0 only),
// with any temporary file left by an interrupted write.
void prune_checkpoints(const std::string& directory, int keep);

// A table's checksum as its "checksum" attribute holds it (16 hex digits): the sum (mod 2^64) over the rows
// [first_row, first_row + rows) of a hash of the row's global index and its words' bits. A whole table's is
// the sum of its blocks'.
std::uint64_t checkpoint_rows_checksum(const double* values, std::size_t rows, std::size_t width,
                                       std::int64_t first_row);
std::string checkpoint_checksum_text(std::uint64_t checksum);

// A 64-bit FNV-1a hash of text, as 16 hex digits (the scene hash).
std::string text_hash(const std::string& text);

// The dotted keys whose values differ between two TOML texts (added, removed or changed), sorted.
std::vector<std::string> changed_toml_keys(const std::string& text_a, const std::string& text_b);

// Output continuation: a CSV file (header, then rows whose first column is the step) cut to the rows of steps
// below `step` (a partial last row goes too); the kept rows are returned as values (empty when the file is absent
// or its header differs from `columns`, in which case the caller starts the file afresh).
std::vector<std::vector<double>> csv_rows_before(const std::string& path, const std::vector<std::string>& columns,
                                                 std::int64_t step);

}  // namespace numfrac

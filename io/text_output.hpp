// Plain-text outputs: the diagnostics CSV (one row per diagnostics step, written through as it comes, never a
// partial row) and files written whole through a temporary name and a rename, so that they are complete or
// absent.
#pragma once

#include <cstdio>
#include <string>
#include <vector>

namespace numfrac {

// Writes `content` to path.tmp, flushes it to disk and renames it over `path`. Throws std::runtime_error
// naming the file on failure.
void write_file_atomically(const std::string& path, const std::string& content);

class CsvWriter {
 public:
  CsvWriter(const std::string& path, const std::vector<std::string>& columns);
  ~CsvWriter();
  CsvWriter(const CsvWriter&) = delete;
  CsvWriter& operator=(const CsvWriter&) = delete;
  // Throws std::runtime_error naming the file when the row cannot be written whole (the file then ends at
  // the previous row).
  void row(const std::vector<double>& values);

 private:
  void append(const std::string& text);
  std::string path_;
  int fd_ = -1;
  std::size_t size_ = 0;  // bytes of whole rows (and the header) in the file
  std::size_t columns_ = 0;
};

// Minimal JSON object builder for summary.json (keys in insertion order, numbers at full precision).
class JsonObject {
 public:
  JsonObject& add(const std::string& key, double value);
  JsonObject& add(const std::string& key, long long value);
  JsonObject& add(const std::string& key, const std::string& value);
  JsonObject& add(const std::string& key, const JsonObject& value);
  // An array of numbers on one line (null for a value that is not finite).
  JsonObject& add(const std::string& key, const std::vector<double>& values);
  std::string str(int indent = 0) const;

 private:
  std::vector<std::pair<std::string, std::string>> members_;
};

}  // namespace numfrac

#include "io/text_output.hpp"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include <unistd.h>

namespace numfrac {

void write_file_atomically(const std::string& path, const std::string& content) {
  const std::string tmp = path + ".tmp";
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw std::runtime_error(tmp + ": cannot create: " + std::strerror(errno));
  const bool ok = std::fwrite(content.data(), 1, content.size(), f) == content.size() && std::fflush(f) == 0 &&
                  fsync(fileno(f)) == 0;
  const int err = errno;
  std::fclose(f);
  if (!ok) {
    std::remove(tmp.c_str());
    throw std::runtime_error(tmp + ": write failed: " + std::strerror(err));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int rename_err = errno;
    std::remove(tmp.c_str());
    throw std::runtime_error(path + ": cannot rename the temporary file into place: " + std::strerror(rename_err));
  }
}

CsvWriter::CsvWriter(const std::string& path, const std::vector<std::string>& columns)
    : path_(path), columns_(columns.size()) {
  file_ = std::fopen(path.c_str(), "w");
  if (!file_) throw std::runtime_error(path + ": cannot create: " + std::strerror(errno));
  for (std::size_t k = 0; k < columns.size(); ++k) std::fprintf(file_, "%s%s", k ? "," : "", columns[k].c_str());
  std::fprintf(file_, "\n");
  std::fflush(file_);
}

CsvWriter::~CsvWriter() {
  if (file_) std::fclose(file_);
}

void CsvWriter::row(const std::vector<double>& values) {
  if (values.size() != columns_) throw std::logic_error(path_ + ": row has the wrong number of columns");
  for (std::size_t k = 0; k < values.size(); ++k) std::fprintf(file_, "%s%.17g", k ? "," : "", values[k]);
  std::fprintf(file_, "\n");
  // Flushed per row: a run that dies keeps every row written so far.
  if (std::fflush(file_) != 0) throw std::runtime_error(path_ + ": write failed: " + std::strerror(errno));
}

namespace {
std::string quote(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out += buf;
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}
}  // namespace

JsonObject& JsonObject::add(const std::string& key, double value) {
  char buf[32];
  if (std::isfinite(value)) std::snprintf(buf, sizeof buf, "%.17g", value);
  else std::snprintf(buf, sizeof buf, "null");  // JSON has no inf/nan
  members_.emplace_back(key, buf);
  return *this;
}
JsonObject& JsonObject::add(const std::string& key, long long value) {
  members_.emplace_back(key, std::to_string(value));
  return *this;
}
JsonObject& JsonObject::add(const std::string& key, const std::string& value) {
  members_.emplace_back(key, quote(value));
  return *this;
}
JsonObject& JsonObject::add(const std::string& key, const JsonObject& value) {
  members_.emplace_back(key, value.str(1));
  return *this;
}

std::string JsonObject::str(int indent) const {
  const std::string pad(2 * (indent + 1), ' '), end_pad(2 * indent, ' ');
  std::string out = "{\n";
  for (std::size_t k = 0; k < members_.size(); ++k)
    out += pad + quote(members_[k].first) + ": " + members_[k].second + (k + 1 < members_.size() ? ",\n" : "\n");
  return out + end_pad + "}";
}

}  // namespace numfrac

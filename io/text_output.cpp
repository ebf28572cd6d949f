#include "io/text_output.hpp"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include <fcntl.h>
#include <sys/stat.h>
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

// Rows go to the file with write(2) in one piece each; a write that fails or is cut short (a full disk, a file
// size limit) is undone by truncating the file back to its last whole row, so the file never ends in a partial
// row, and the error names the file.
CsvWriter::CsvWriter(const std::string& path, const std::vector<std::string>& columns)
    : path_(path), columns_(columns.size()) {
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) throw std::runtime_error(path + ": cannot create: " + std::strerror(errno));
  std::string header;
  for (std::size_t k = 0; k < columns.size(); ++k) header += (k ? "," : "") + columns[k];
  header += "\n";
  try {
    append(header);
  } catch (...) {
    // Not even the header fits: no file rather than an empty one (a regular file only: never /dev/full).
    struct stat status {};
    const bool regular = ::fstat(fd_, &status) == 0 && S_ISREG(status.st_mode);
    ::close(fd_);
    fd_ = -1;
    if (regular) std::remove(path.c_str());
    throw;
  }
}

CsvWriter::~CsvWriter() {
  if (fd_ >= 0) ::close(fd_);
}

void CsvWriter::append(const std::string& text) {
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd_, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = n < 0 ? errno : ENOSPC;
      // Back to the last whole row; where even that fails, the file is at least no longer than it was.
      if (::ftruncate(fd_, static_cast<off_t>(size_)) == 0) ::lseek(fd_, static_cast<off_t>(size_), SEEK_SET);
      throw std::runtime_error(path_ + ": write failed after " + std::to_string(size_) +
                               " bytes (the file keeps its whole rows): " + std::strerror(err));
    }
    done += static_cast<std::size_t>(n);
  }
  size_ += text.size();
}

void CsvWriter::row(const std::vector<double>& values) {
  if (values.size() != columns_) throw std::logic_error(path_ + ": row has the wrong number of columns");
  std::string line;
  char cell[40];
  for (std::size_t k = 0; k < values.size(); ++k) {
    std::snprintf(cell, sizeof cell, "%s%.17g", k ? "," : "", values[k]);
    line += cell;
  }
  line += "\n";
  // Written through at once (no stdio buffer): a run that dies keeps every row written so far.
  append(line);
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

JsonObject& JsonObject::add(const std::string& key, const std::vector<double>& values) {
  std::string array = "[";
  char buf[32];
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (std::isfinite(values[i])) std::snprintf(buf, sizeof buf, "%.17g", values[i]);
    else std::snprintf(buf, sizeof buf, "null");
    array += (i > 0 ? ", " : "") + std::string(buf);
  }
  members_.emplace_back(key, array + "]");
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

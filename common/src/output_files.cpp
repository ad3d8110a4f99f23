#include "quicksand/output_files.hpp"

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>

#include <fmt/format.h>

#include "quicksand/error.hpp"
#include "quicksand/log.hpp"

namespace qs {

namespace {

constexpr const char* kIoRule =
    "output files are written to '<path>.tmp' and renamed onto <path> when complete";
constexpr const char* kIoFix =
    "check that the output folder exists and is writable and that the disk is not full";

}  // namespace

void io_error(const std::string& path, const std::string& action, int err) {
  throw RunError(path, fmt::format("cannot {}: {}", action, std::strerror(err)), kIoRule, kIoFix);
}

AtomicFile::AtomicFile(std::string path) : path_(std::move(path)), tmp_(path_ + ".tmp") {
  file_ = std::fopen(tmp_.c_str(), "wb");
  if (!file_) io_error(path_, fmt::format("open '{}' for writing", tmp_), errno);
}

AtomicFile::~AtomicFile() {
  if (file_) {
    std::fclose(file_);
    std::remove(tmp_.c_str());
  }
}

void AtomicFile::write(const void* data, std::size_t n) {
  if (n > 0 && std::fwrite(data, 1, n, file_) != n) io_error(path_, fmt::format("write '{}'", tmp_), errno);
}

void AtomicFile::commit() {
  std::FILE* f = file_;
  file_ = nullptr;
  const bool flushed = std::fflush(f) == 0 && !std::ferror(f);
  const int err = errno;
  const bool closed = std::fclose(f) == 0;
  if (!flushed || !closed) {
    const int e = flushed ? errno : err;
    std::remove(tmp_.c_str());
    io_error(path_, fmt::format("write '{}'", tmp_), e);
  }
  if (std::rename(tmp_.c_str(), path_.c_str()) != 0) {
    const int e = errno;
    std::remove(tmp_.c_str());
    io_error(path_, fmt::format("rename '{}' onto it", tmp_), e);
  }
}

std::string xml_escape(const std::string& s) {
  std::string out;
  for (const char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

// ---- PvdSeries ----------------------------------------------------------------------------------

void PvdSeries::write() const {
  std::string xml =
      "<?xml version=\"1.0\"?>\n"
      "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
      "  <Collection>\n";
  for (const Entry& e : entries_)
    fmt::format_to(std::back_inserter(xml),
                   "    <DataSet timestep=\"{}\" group=\"\" part=\"0\" file=\"{}\"/>\n", e.time_s,
                   xml_escape(e.file));
  xml +=
      "  </Collection>\n"
      "</VTKFile>\n";
  AtomicFile f(path_);
  f.write(xml);
  f.commit();
}

// ---- CsvWriter ----------------------------------------------------------------------------------

namespace {

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\r\n") == std::string::npos) return s;
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

constexpr std::size_t kCsvFlushBytes = 4u << 20;

}  // namespace

CsvWriter::CsvWriter(std::string path, std::vector<std::string> header)
    : path_(std::move(path)), columns_(header.size()) {
  file_ = std::fopen(path_.c_str(), "wb");
  if (!file_) io_error(path_, "create the CSV file", errno);
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (i) pending_ += ',';
    pending_ += csv_field(header[i]);
  }
  pending_ += '\n';
  flush();
}

CsvWriter::~CsvWriter() {
  if (!file_) return;
  try {
    flush();
  } catch (const Error& e) {
    log::error("{}", format_error(e));
  }
  close();
}

CsvWriter::CsvWriter(CsvWriter&& o) noexcept
    : path_(std::move(o.path_)), columns_(o.columns_), file_(o.file_), pending_(std::move(o.pending_)) {
  o.file_ = nullptr;
  o.pending_.clear();
}

CsvWriter& CsvWriter::operator=(CsvWriter&& o) noexcept {
  if (this != &o) {
    if (file_) {
      try {
        flush();
      } catch (const Error& e) {
        log::error("{}", format_error(e));
      }
      close();
    }
    path_ = std::move(o.path_);
    columns_ = o.columns_;
    file_ = o.file_;
    pending_ = std::move(o.pending_);
    o.file_ = nullptr;
    o.pending_.clear();
  }
  return *this;
}

void CsvWriter::close() noexcept {
  if (file_) std::fclose(file_);
  file_ = nullptr;
}

void CsvWriter::row(const std::vector<double>& values) {
  QS_ASSERT(values.size() == columns_);
  auto out = std::back_inserter(pending_);
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (i) pending_ += ',';
    fmt::format_to(out, "{}", values[i]);  // shortest text that reads back to the same double
  }
  pending_ += '\n';
  if (pending_.size() > kCsvFlushBytes) flush();
}

void CsvWriter::flush() {
  QS_ASSERT(file_ != nullptr);
  if (!pending_.empty() && std::fwrite(pending_.data(), 1, pending_.size(), file_) != pending_.size())
    io_error(path_, "write the CSV file", errno);
  pending_.clear();
  if (std::fflush(file_) != 0) io_error(path_, "write the CSV file", errno);
}


double peak_rss_bytes() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::atof(line.c_str() + 6) * 1024.0;
  return 0;
}

}  // namespace qs

// Output files shared by the nodes: a file written whole or not at all (AtomicFile), the ParaView
// collection (.pvd) of a snapshot series, CSV time series, and the process's peak memory.
//
// Snapshots and collections are written to "<path>.tmp" and renamed onto <path> when complete, so a
// crash leaves either the previous file or the new one, never half of one (rename is atomic within
// a filesystem; no fsync is done, so a power loss may still lose the latest file).
// CSV files are time series that grow: a CsvWriter creates its file (and writes the header) at
// construction and appends whole rows on flush(); a process killed during a flush can leave a
// half-written last line, nothing else can.
//
// Any I/O failure throws qs::RunError whose `where` is the file's path and whose message has the
// system's error text (strerror(errno)).
#pragma once

#include <cstdio>
#include <string>
#include <vector>

namespace qs {

[[noreturn]] void io_error(const std::string& path, const std::string& action, int err);

// A file written under "<path>.tmp" and renamed onto <path> by commit(); removed if not committed.
class AtomicFile {
 public:
  explicit AtomicFile(std::string path);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;
  void write(const void* data, std::size_t n);
  void write(const std::string& s) { write(s.data(), s.size()); }
  void commit();

 private:
  std::string path_, tmp_;
  std::FILE* file_ = nullptr;
};

// The text with XML's five special characters escaped.
std::string xml_escape(const std::string& s);

// A ParaView collection: <DataSet timestep="t" file="..."/> per snapshot. add() only records an
// entry; write() (re)writes the whole file atomically each time it is called.
class PvdSeries {
 public:
  struct Entry {
    double time_s;
    std::string file;  // relative to the .pvd's folder
  };
  explicit PvdSeries(std::string path) : path_(std::move(path)) {}
  void add(double time_s, const std::string& relative_file) { entries_.push_back({time_s, relative_file}); }
  void write() const;
  const std::vector<Entry>& entries() const { return entries_; }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::vector<Entry> entries_;
};

// A CSV time series: header row first, then one row of doubles per sample, each written as the
// shortest text that reads back to the same double ("nan" and "inf" for those). Header names that
// contain a comma, quote or line break are quoted (RFC 4180). Rows are kept in memory and written
// on flush(), in the destructor, and whenever more than 4 MiB wait.
class CsvWriter {
 public:
  // Creates (truncates) the file and writes the header. Throws RunError when it cannot.
  CsvWriter(std::string path, std::vector<std::string> header);
  ~CsvWriter();  // flushes; an error there is logged, not thrown
  CsvWriter(const CsvWriter&) = delete;
  CsvWriter& operator=(const CsvWriter&) = delete;
  CsvWriter(CsvWriter&& o) noexcept;
  CsvWriter& operator=(CsvWriter&& o) noexcept;

  // One value per header column (an internal error otherwise).
  void row(const std::vector<double>& values);
  void flush();
  const std::string& path() const { return path_; }

 private:
  void close() noexcept;

  std::string path_;
  std::size_t columns_ = 0;
  std::FILE* file_ = nullptr;
  std::string pending_;
};

// Peak resident memory of this process (VmHWM), bytes; 0 where /proc is not available.
double peak_rss_bytes();

}  // namespace qs

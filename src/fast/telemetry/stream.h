// Telemetry streamed to files while a run goes. The simulation thread hands rows over (Append
// copies them into a block); a writer thread gives each block to the sink: CSV (whole lines, the
// same text as FormatCsv, written with write(2), so a file on disk is always its header and whole
// rows, also after SIGKILL: what was written is in the kernel's page cache) or HDF5 (hdf5.h). At
// most max_queued_bytes of rows wait for the writer; Append blocks beyond that, so memory stays
// bounded however long the run, and a writer that falls behind slows the run instead of growing a
// queue.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <utility>
#include <vector>

#include "fast/core/error.h"
#include "fast/spacecraft/spacecraft.h"
#include "fast/telemetry/telemetry.h"

namespace fast::telemetry {

// Where a stream's rows go, called from its writer thread only (one at a time): a sink holds
// files 0..n-1, each a telemetry table with the columns given when it was made.
class RowSink {
 public:
  virtual ~RowSink() = default;
  // Rows of file k: `rows` rows of nt int64 time cells and nv double value cells each.
  virtual core::Status Write(std::size_t k, const std::int64_t* times, std::size_t nt, const double* values,
                             std::size_t nv, std::size_t rows) = 0;
  // Everything on disk and closed; the first error.
  virtual core::Status Close() = 0;
};

// The CSV sink: one file per telemetry (replacing one there), its header line written before
// OpenCsvSink returns; rows as whole lines (FormatCsvRows) with write(2).
core::Result<std::unique_ptr<RowSink>> OpenCsvSink(const std::vector<std::filesystem::path>& files,
                                                   const std::vector<const spacecraft::Telemetry*>& columns);

class TelemetryStream {
 public:
  struct Options {
    std::size_t max_queued_bytes = std::size_t{16} << 20;  // rows handed over, not yet written
  };
  // A stream into `sink`, whose file k has the columns of columns[k]; its writer thread starts.
  static std::unique_ptr<TelemetryStream> Start(std::unique_ptr<RowSink> sink,
                                                const std::vector<const spacecraft::Telemetry*>& columns,
                                                Options o);
  // CSV files (OpenCsvSink); the error names the file and the reason.
  static core::Result<std::unique_ptr<TelemetryStream>> OpenCsv(
      const std::vector<std::filesystem::path>& files,
      const std::vector<const spacecraft::Telemetry*>& columns, Options o);
  static core::Result<std::unique_ptr<TelemetryStream>> OpenCsv(
      const std::vector<std::filesystem::path>& files,
      const std::vector<const spacecraft::Telemetry*>& columns) {
    return OpenCsv(files, columns, Options{});
  }
  ~TelemetryStream();
  TelemetryStream(const TelemetryStream&) = delete;
  TelemetryStream& operator=(const TelemetryStream&) = delete;

  // Hands rows [r0, r1) of `t` (the telemetry of file k, with the columns it was opened with) to the
  // writer; waits while the queue is full. Returns the writer's first error once it has one (the
  // rows are then dropped: the caller should end the run).
  core::Status Append(std::size_t k, const spacecraft::Telemetry& t, std::size_t r0, std::size_t r1);
  // Every row handed over written, the thread stopped, the sink closed; the first error.
  core::Status Finish();
  // The writer's first error so far (any thread).
  core::Status status() const;
  // Rows written to file k so far (by the writer thread, whole).
  std::size_t rows_written(std::size_t k) const;

 private:
  struct Block {
    std::size_t file = 0;
    std::size_t nt = 0, nv = 0;
    std::vector<std::int64_t> times;
    std::vector<double> values;
    std::size_t bytes() const { return times.size() * 8 + values.size() * 8 + 64; }
  };
  TelemetryStream() = default;
  void Loop();

  std::unique_ptr<RowSink> sink_;
  std::vector<std::size_t> widths_;  // time and value columns per file
  Options o_;
  mutable std::mutex mu_;
  std::condition_variable cv_;  // the writer waits for blocks, Append for room, Finish for the end
  std::deque<Block> queue_;
  std::size_t queued_bytes_ = 0;
  bool closing_ = false, finished_ = false;
  core::Status error_;
  std::vector<std::size_t> rows_written_;
  std::thread thread_;
};

// Appends one CSV line per row [r0, r1) of raw telemetry (nt time columns, nv value columns a row)
// to `out`: the cells as FormatCsv writes them.
void FormatCsvRows(const std::int64_t* times, std::size_t nt, const double* values, std::size_t nv,
                   std::size_t rows, std::string& out);
// The header line of `t`'s columns, as FormatCsv writes it.
std::string CsvHeader(const spacecraft::Telemetry& t);

// Feeds a digest with CSV text line by line as FormatCsv feeds it (the wall-clock column left out,
// found from the first line, the header); every line must be whole and have the header's cells.
class CsvDigester {
 public:
  CsvDigester(Sha256& digest, std::string what) : digest_(digest), what_(std::move(what)) {}
  // One line, its '\n' included.
  core::Status Line(std::string_view line);
  std::size_t lines() const { return lines_; }

 private:
  Sha256& digest_;
  std::string what_;  // the file, for errors
  std::size_t lines_ = 0, cells_ = 0, wall_ = std::string::npos;
};

// Feeds the digest with a telemetry CSV file as FormatCsv feeds it (every line, the wall-clock
// column left out), reading the file in pieces. A file whose last line is not whole, or whose rows
// have another number of cells than its header, is an error naming the file and the line.
core::Status DigestCsvFile(const std::filesystem::path& path, Sha256& digest);

}  // namespace fast::telemetry

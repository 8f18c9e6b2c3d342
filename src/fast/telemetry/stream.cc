#include "fast/telemetry/stream.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string_view>
#include <utility>

namespace fast::telemetry {

namespace fs = std::filesystem;

void FormatCsvRows(const std::int64_t* times, std::size_t nt, const double* values, std::size_t nv,
                   std::size_t rows, std::string& out) {
  auto it = std::back_inserter(out);
  for (std::size_t r = 0; r < rows; ++r) {
    for (std::size_t c = 0; c < nt; ++c) {
      if (c) out += ',';
      fmt::format_to(it, "{}", times[r * nt + c]);
    }
    for (std::size_t c = 0; c < nv; ++c) {
      if (c || nt) out += ',';
      fmt::format_to(it, "{}", values[r * nv + c]);
    }
    out += '\n';
  }
}

std::string CsvHeader(const spacecraft::Telemetry& t) {
  std::string h;
  for (const auto& c : t.time_columns) h += (h.empty() ? "" : ",") + c;
  for (const auto& c : t.columns) h += (h.empty() ? "" : ",") + c;
  return h + "\n";
}

namespace {

class CsvSink final : public RowSink {
 public:
  ~CsvSink() override { (void)Close(); }
  core::Status Open(const std::vector<fs::path>& files,
                    const std::vector<const spacecraft::Telemetry*>& columns) {
    paths_ = files;
    for (std::size_t k = 0; k < files.size(); ++k) {
      const int fd = ::open(files[k].c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
      if (fd < 0)
        return core::Error{
            fmt::format("{}: cannot open for writing: {}", files[k].string(), std::strerror(errno))};
      fds_.push_back(fd);
      if (auto w = WriteAll(k, CsvHeader(*columns[k])); !w.ok()) return w;
    }
    return {};
  }
  core::Status Write(std::size_t k, const std::int64_t* times, std::size_t nt, const double* values,
                     std::size_t nv, std::size_t rows) override {
    text_.clear();
    FormatCsvRows(times, nt, values, nv, rows, text_);
    return WriteAll(k, text_);
  }
  core::Status Close() override {
    core::Status first;
    for (std::size_t k = 0; k < fds_.size(); ++k)
      if (::close(fds_[k]) != 0 && first.ok())
        first = core::Error{fmt::format("{}: close failed: {}", paths_[k].string(), std::strerror(errno))};
    fds_.clear();
    return first;
  }

 private:
  core::Status WriteAll(std::size_t k, const std::string& text) {
    std::size_t done = 0;
    while (done < text.size()) {
      const ssize_t n = ::write(fds_[k], text.data() + done, text.size() - done);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0)
        return core::Error{fmt::format("{}: write failed: {}", paths_[k].string(),
                                       n < 0 ? std::strerror(errno) : "nothing written")};
      done += static_cast<std::size_t>(n);
    }
    return {};
  }
  std::vector<fs::path> paths_;
  std::vector<int> fds_;
  std::string text_;
};

}  // namespace

core::Result<std::unique_ptr<RowSink>> OpenCsvSink(const std::vector<fs::path>& files,
                                                   const std::vector<const spacecraft::Telemetry*>& columns) {
  FAST_CHECK(files.size() == columns.size(), "a file per telemetry");
  auto sink = std::make_unique<CsvSink>();
  if (auto o = sink->Open(files, columns); !o.ok()) return o.error();
  return std::unique_ptr<RowSink>(std::move(sink));
}

std::unique_ptr<TelemetryStream> TelemetryStream::Start(
    std::unique_ptr<RowSink> sink, const std::vector<const spacecraft::Telemetry*>& columns, Options o) {
  std::unique_ptr<TelemetryStream> s(new TelemetryStream());
  s->o_ = o;
  s->sink_ = std::move(sink);
  for (const auto* c : columns) {
    s->widths_.push_back(c->time_columns.size() + c->columns.size());
    s->rows_written_.push_back(0);
  }
  s->thread_ = std::thread([p = s.get()] { p->Loop(); });
  return s;
}

core::Result<std::unique_ptr<TelemetryStream>> TelemetryStream::OpenCsv(
    const std::vector<fs::path>& files, const std::vector<const spacecraft::Telemetry*>& columns, Options o) {
  auto sink = OpenCsvSink(files, columns);
  if (!sink.ok()) return sink.error();
  return Start(std::move(*sink), columns, o);
}

TelemetryStream::~TelemetryStream() {
  (void)Finish();
}

core::Status TelemetryStream::Append(std::size_t k, const spacecraft::Telemetry& t, std::size_t r0,
                                     std::size_t r1) {
  FAST_CHECK(k < widths_.size() && r0 <= r1 && r1 <= t.rows(), "rows of an open file");
  const std::size_t nt = t.time_columns.size(), nv = t.columns.size();
  FAST_CHECK(nt + nv == widths_[k], "the columns the file was opened with");
  if (r0 == r1) return status();
  Block b;
  b.file = k;
  b.nt = nt;
  b.nv = nv;
  b.times.assign(t.times.begin() + static_cast<std::ptrdiff_t>(r0 * nt),
                 t.times.begin() + static_cast<std::ptrdiff_t>(r1 * nt));
  b.values.assign(t.values.begin() + static_cast<std::ptrdiff_t>(r0 * nv),
                  t.values.begin() + static_cast<std::ptrdiff_t>(r1 * nv));
  std::unique_lock lock(mu_);
  FAST_CHECK(!closing_, "Append after Finish");
  // Room for it (one block alone may exceed the bound: it is let through once the queue is empty).
  cv_.wait(lock, [&] {
    return !error_.ok() || queue_.empty() || queued_bytes_ + b.bytes() <= o_.max_queued_bytes;
  });
  if (!error_.ok()) return error_;
  queued_bytes_ += b.bytes();
  queue_.push_back(std::move(b));
  cv_.notify_all();
  return {};
}

void TelemetryStream::Loop() {
  for (;;) {
    Block b;
    bool failed = false;
    {
      std::unique_lock lock(mu_);
      cv_.wait(lock, [&] { return closing_ || !queue_.empty(); });
      if (queue_.empty()) return;  // closing, everything written
      b = std::move(queue_.front());
      queue_.pop_front();
      failed = !error_.ok();
    }
    const std::size_t rows = b.nt ? b.times.size() / b.nt : b.values.size() / std::max<std::size_t>(b.nv, 1);
    core::Status w;
    if (!failed) w = sink_->Write(b.file, b.times.data(), b.nt, b.values.data(), b.nv, rows);
    std::lock_guard lock(mu_);
    queued_bytes_ -= b.bytes();
    if (failed) {
    } else if (w.ok()) {
      rows_written_[b.file] += rows;
    } else {
      error_ = w;
    }
    cv_.notify_all();
  }
}

core::Status TelemetryStream::Finish() {
  {
    std::lock_guard lock(mu_);
    if (finished_) return error_;
    closing_ = true;
    cv_.notify_all();
  }
  if (thread_.joinable()) thread_.join();
  std::lock_guard lock(mu_);
  finished_ = true;
  if (auto c = sink_->Close(); !c.ok() && error_.ok()) error_ = c;
  return error_;
}

core::Status TelemetryStream::status() const {
  std::lock_guard lock(mu_);
  return error_;
}

std::size_t TelemetryStream::rows_written(std::size_t k) const {
  std::lock_guard lock(mu_);
  return rows_written_.at(k);
}

core::Status CsvDigester::Line(std::string_view l) {
  ++lines_;
  if (l.empty() || l.back() != '\n')
    return core::Error{fmt::format("{}:{}: the last line is not whole", what_, lines_)};
  const std::size_t n = static_cast<std::size_t>(std::count(l.begin(), l.end(), ',')) + 1;
  if (lines_ == 1) {
    cells_ = n;
    std::size_t at = 0;
    for (std::size_t c = 0; c < n; ++c) {
      const std::size_t end = std::min(l.find(',', at), l.size() - 1);
      if (l.substr(at, end - at) == kWallColumn) wall_ = c;
      at = end + 1;
    }
  } else if (n != cells_) {
    return core::Error{fmt::format("{}:{}: {} cells, the header has {}", what_, lines_, n, cells_)};
  }
  if (wall_ == std::string::npos) {
    digest_.Update(l);
    return {};
  }
  std::size_t at = 0;
  for (std::size_t c = 0; c < wall_; ++c) at = l.find(',', at) + 1;
  const std::size_t end = std::min(l.find(',', at), l.size() - 1);  // the cell's comma or '\n'
  if (wall_ == 0) {
    digest_.Update(l.substr(end + (l[end] == ',' ? 1 : 0)));
  } else {
    digest_.Update(l.substr(0, at - 1));
    digest_.Update(l.substr(end));
  }
  return {};
}

core::Status DigestCsvFile(const fs::path& path, Sha256& digest) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return core::Error{fmt::format("{}: cannot open: {}", path.string(), std::strerror(errno))};
  CsvDigester d(digest, path.string());
  std::string buf, carry;
  buf.resize(std::size_t{1} << 20);
  while (f) {
    f.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    const auto got = static_cast<std::size_t>(f.gcount());
    if (got == 0) break;
    std::string_view v(buf.data(), got);
    std::size_t from = 0;
    if (!carry.empty()) {
      const std::size_t nl = v.find('\n');
      if (nl == std::string_view::npos) {
        carry.append(v);
        continue;
      }
      carry.append(v.substr(0, nl + 1));
      if (auto s = d.Line(carry); !s.ok()) return s;
      carry.clear();
      from = nl + 1;
    }
    for (std::size_t nl; (nl = v.find('\n', from)) != std::string_view::npos; from = nl + 1)
      if (auto s = d.Line(v.substr(from, nl + 1 - from)); !s.ok()) return s;
    carry.append(v.substr(from));
  }
  if (f.bad()) return core::Error{fmt::format("{}: read failed: {}", path.string(), std::strerror(errno))};
  if (!carry.empty()) return d.Line(carry);  // not whole: the error
  if (d.lines() == 0) return core::Error{fmt::format("{}: no header line", path.string())};
  return {};
}

}  // namespace fast::telemetry

// Live observation of runs whose spacecraft tick on threads that must not wait for an observer:
// real time (one process) and split runs (`fast run --view` with `--mode realtime` or
// `--processes`). In lockstep, one process, the observer runs between chunks on the running thread
// (RunOptions::observe); here it runs on a thread of its own and sees copies:
//
//   RowTap      every telemetry row a spacecraft records, copied by the thread that ticks it (a
//               kAfterAdvance callback) into a bounded single-producer ring of its own; a full
//               ring drops the row and counts it, so the ticking thread never waits.
//   LiveMirror  the observer's copy: per spacecraft a Telemetry with the same columns, the rows
//               drained so far, and the ISC records so far; LiveState() is what an observer sees.
//   ViewFeed    a split run's copy in transit: each spacecraft process provides the HYDRA Service
//               "<run>.view@<index>" (type ViewFeed v1) and publishes its columns (again every
//               second, for a consumer that joins late), its new rows and its new ISC records
//               every 50 ms, and an end packet last; `fast run --processes` consumes every
//               spacecraft's into one mirror and withdraws from a feed at its end packet, which
//               the publisher waits for (a second at most) before it leaves, so nothing sent is
//               lost with the link.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "fast/core/error.h"
#include "fast/run/run.h"
#include "fast/spacecraft/formation.h"

namespace fast::run {

class RowTap {
 public:
  // Rings of `capacity_rows` rows for every local spacecraft of `f` (`only` >= 0: that one alone),
  // fed from their ticks from now on. One thread drains a tap.
  static std::shared_ptr<RowTap> Attach(spacecraft::Formation& f, std::size_t capacity_rows = 4096,
                                        int only = -1);

  // From one observer thread: moves the rows captured since the last call onto the end of
  // `mirrors[i]` (whose columns Columns() set).
  void Drain(std::vector<spacecraft::Telemetry>& mirrors);
  // Empty Telemetry objects with every spacecraft's columns (none for a spacecraft not local).
  std::vector<spacecraft::Telemetry> Columns() const;
  // Rows a full ring dropped, over every spacecraft.
  std::int64_t dropped() const;

  RowTap() = default;  // use Attach

 private:
  struct Ring {
    std::size_t nt = 0, nv = 0, capacity = 0;
    std::vector<std::int64_t> times;  // capacity x nt
    std::vector<double> values;       // capacity x nv
    std::atomic<std::uint64_t> head{0}, tail{0};
    std::atomic<std::int64_t> dropped{0};
    std::size_t seen = 0;  // rows of the spacecraft's telemetry already copied (producer only)
    bool local = false;
    spacecraft::Telemetry columns;  // names only
  };
  void Capture(std::size_t i, const spacecraft::Telemetry& t);
  std::vector<std::unique_ptr<Ring>> rings_;
};

// What an observer of a real-time or split run holds.
struct LiveMirror {
  std::vector<spacecraft::Telemetry> telemetry;  // per spacecraft; no columns: none known yet
  std::vector<IscRecord> isc;
  // The state of the rows drained so far: sim_s is the earliest of every spacecraft's latest row
  // (true time), so that every spacecraft has a row there.
  LiveState State() const;
};

// One packet of the view feed.
struct ViewFeedPacket {
  static constexpr std::uint32_t kTypeId = 0x56574601u;  // "VWF", 1
  static constexpr const char* kTypeName = "ViewFeed";
  static constexpr std::uint32_t kTypeVersion = 1;
  // kEnd: the publisher's last packet; the observer then withdraws, which the publisher waits for
  // before it leaves (a link's unread packets go with it).
  enum Kind : std::uint8_t { kColumns = 0, kRows = 1, kIsc = 2, kEnd = 3 };
  std::uint8_t kind = kRows;
  std::uint32_t spacecraft = 0;
  std::vector<std::string> time_columns, columns;  // kColumns
  std::uint64_t first_row = 0;                     // kRows: the index of the first row here
  std::vector<std::int64_t> times;                 // kRows: rows x time columns
  std::vector<double> values;                      // kRows: rows x columns
  // kIsc: 5 values per record (sent_true_ns, from, to, delivered, deliver_true_ns).
  std::vector<std::int64_t> isc;
  template <typename V>
  void Fields(V& v) {
    v(kind, spacecraft, time_columns, columns, first_row, times, values, isc);
  }
};

// Applies one packet to `m` (sized to the formation). Refuses a packet whose spacecraft, row width
// or columns do not fit; rows before their columns are refused too (the columns come again).
core::Status ApplyViewFeed(const ViewFeedPacket& p, LiveMirror& m);

// The HYDRA Service of spacecraft `index`'s view feed in run `run`.
std::string ViewFeedServiceName(const std::string& run);

// A spacecraft process's side: publishes its local spacecraft's rows (from a RowTap) and ISC
// records every 50 ms from a thread of its own, until destroyed.
class ViewFeedPublisher {
 public:
  // `isc`: copies the ISC records from an index on (Simulation::IscSince).
  using IscSource = std::function<void(std::size_t from, std::vector<IscRecord>* out)>;
  static core::Result<std::unique_ptr<ViewFeedPublisher>> Start(const std::string& server,
                                                                const std::string& run, int index,
                                                                std::shared_ptr<RowTap> tap, IscSource isc,
                                                                const std::string& host_id = {});
  ~ViewFeedPublisher();
  ViewFeedPublisher(const ViewFeedPublisher&) = delete;
  ViewFeedPublisher& operator=(const ViewFeedPublisher&) = delete;
  std::uint64_t packets() const { return packets_.load(); }
  std::size_t consumers() const;

  class Impl;

 private:
  ViewFeedPublisher() = default;
  std::unique_ptr<Impl> impl_;
  std::atomic<std::uint64_t> packets_{0};
};

// `fast run --processes --view`'s side: consumes every spacecraft's feed into a mirror and calls
// `observe` with it every 50 ms from a thread of its own; observe returning false, or Stop, ends it.
class ViewFeedObserver {
 public:
  static core::Result<std::unique_ptr<ViewFeedObserver>> Start(const std::string& server,
                                                               const std::string& run, int spacecraft,
                                                               std::function<bool(const LiveState&)> observe);
  ~ViewFeedObserver();
  ViewFeedObserver(const ViewFeedObserver&) = delete;
  ViewFeedObserver& operator=(const ViewFeedObserver&) = delete;
  // True once observe has returned false (the page's stop).
  bool stop_requested() const { return stop_requested_.load(); }
  // Packets applied and refused.
  std::uint64_t applied() const { return applied_.load(); }
  std::uint64_t refused() const { return refused_.load(); }
  void Stop();

  class Impl;

 private:
  ViewFeedObserver() = default;
  std::unique_ptr<Impl> impl_;
  std::atomic<bool> stop_requested_{false};
  std::atomic<std::uint64_t> applied_{0}, refused_{0};
};

}  // namespace fast::run

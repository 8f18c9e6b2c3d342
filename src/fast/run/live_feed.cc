#include "fast/run/live_feed.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

#include "fast/hydra/client.h"
#include "fast/hydra/marshal.h"

namespace fast::run {

namespace {

constexpr auto kFeedPeriod = std::chrono::milliseconds(50);
constexpr std::int64_t kColumnsEveryNs = 1'000'000'000;
// Rows a publisher keeps while no consumer is connected.
constexpr std::size_t kHeldRows = 100'000;
// Largest feed payload: a packet holds at most this many bytes of rows (more rows go in more packets).
constexpr std::uint32_t kMaxFeedPayload = 256 * 1024;

hydra::Service FeedService(const std::string& run, int index) {
  hydra::Service s;
  s.name = ViewFeedServiceName(run);
  s.spacecraft = index;
  s.type = hydra::TypeOf<ViewFeedPacket>();
  s.period_ns = std::chrono::nanoseconds(kFeedPeriod).count();
  s.delivery = hydra::Delivery::kReliable;
  s.max_payload = kMaxFeedPayload + 4096;
  s.depth = 64;
  return s;
}

std::int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

std::string ViewFeedServiceName(const std::string& run) {
  return run + ".view";
}

// RowTap

std::shared_ptr<RowTap> RowTap::Attach(spacecraft::Formation& f, std::size_t capacity_rows, int only) {
  auto tap = std::make_shared<RowTap>();
  auto tapped = [&](int i) { return f.is_local(i) && (only < 0 || i == only); };
  for (int i = 0; i < f.size(); ++i) {
    auto r = std::make_unique<Ring>();
    if (tapped(i)) {
      const spacecraft::Telemetry& t = f.at(i).telemetry();
      r->local = true;
      r->nt = t.time_columns.size();
      r->nv = t.columns.size();
      r->capacity = std::max<std::size_t>(capacity_rows, 1);
      r->times.resize(r->capacity * r->nt);
      r->values.resize(r->capacity * r->nv);
      r->seen = t.rows();
      r->columns.time_columns = t.time_columns;
      r->columns.columns = t.columns;
    }
    tap->rings_.push_back(std::move(r));
  }
  for (int i = 0; i < f.size(); ++i) {
    if (!tapped(i)) continue;
    // A weak reference: the formation may outlive the tap.
    std::weak_ptr<RowTap> weak = tap;
    f.at(i).On(spacecraft::Phase::kAfterAdvance, [weak, i](spacecraft::TickContext& c) {
      if (auto t = weak.lock()) t->Capture(static_cast<std::size_t>(i), c.sc.telemetry());
    });
  }
  return tap;
}

void RowTap::Capture(std::size_t i, const spacecraft::Telemetry& t) {
  Ring& r = *rings_[i];
  const std::size_t rows = t.rows();
  if (rows < r.seen) r.seen = 0;  // the rows held were handed to disk and dropped: these are new
  for (; r.seen < rows; ++r.seen) {
    const std::uint64_t head = r.head.load(std::memory_order_relaxed);
    if (head - r.tail.load(std::memory_order_acquire) >= r.capacity) {
      r.dropped.fetch_add(1, std::memory_order_relaxed);
      continue;
    }
    const std::size_t slot = static_cast<std::size_t>(head % r.capacity);
    std::copy_n(t.times.begin() + static_cast<std::ptrdiff_t>(r.seen * r.nt), r.nt,
                r.times.begin() + static_cast<std::ptrdiff_t>(slot * r.nt));
    std::copy_n(t.values.begin() + static_cast<std::ptrdiff_t>(r.seen * r.nv), r.nv,
                r.values.begin() + static_cast<std::ptrdiff_t>(slot * r.nv));
    r.head.store(head + 1, std::memory_order_release);
  }
}

void RowTap::Drain(std::vector<spacecraft::Telemetry>& mirrors) {
  for (std::size_t i = 0; i < rings_.size() && i < mirrors.size(); ++i) {
    Ring& r = *rings_[i];
    if (!r.local) continue;
    const std::uint64_t tail = r.tail.load(std::memory_order_relaxed);
    const std::uint64_t head = r.head.load(std::memory_order_acquire);
    spacecraft::Telemetry& m = mirrors[i];
    for (std::uint64_t k = tail; k < head; ++k) {
      const std::size_t slot = static_cast<std::size_t>(k % r.capacity);
      m.times.insert(m.times.end(), r.times.begin() + static_cast<std::ptrdiff_t>(slot * r.nt),
                     r.times.begin() + static_cast<std::ptrdiff_t>((slot + 1) * r.nt));
      m.values.insert(m.values.end(), r.values.begin() + static_cast<std::ptrdiff_t>(slot * r.nv),
                      r.values.begin() + static_cast<std::ptrdiff_t>((slot + 1) * r.nv));
    }
    r.tail.store(head, std::memory_order_release);
  }
}

std::vector<spacecraft::Telemetry> RowTap::Columns() const {
  std::vector<spacecraft::Telemetry> out(rings_.size());
  for (std::size_t i = 0; i < rings_.size(); ++i) out[i] = rings_[i]->columns;
  return out;
}

std::int64_t RowTap::dropped() const {
  std::int64_t n = 0;
  for (const auto& r : rings_) n += r->dropped.load(std::memory_order_relaxed);
  return n;
}

// LiveMirror

LiveState LiveMirror::State() const {
  LiveState s;
  std::int64_t at = -1;
  for (const auto& t : telemetry) {
    const std::size_t rows = t.rows();
    if (rows == 0) {
      s.telemetry.push_back(nullptr);
      continue;
    }
    s.telemetry.push_back(&t);
    // The true_ns column (the second time column) of its latest row.
    const std::size_t nt = t.time_columns.size();
    const std::int64_t last = nt > 1 ? t.times[(rows - 1) * nt + 1] : 0;
    at = at < 0 ? last : std::min(at, last);
  }
  s.sim_s = at < 0 ? 0.0 : static_cast<double>(at) * 1e-9;
  s.isc = &isc;
  return s;
}

core::Status ApplyViewFeed(const ViewFeedPacket& p, LiveMirror& m) {
  if (p.spacecraft >= m.telemetry.size())
    return core::Error{fmt::format("view feed: spacecraft {} of {}", p.spacecraft, m.telemetry.size())};
  spacecraft::Telemetry& t = m.telemetry[p.spacecraft];
  switch (p.kind) {
    case ViewFeedPacket::kColumns:
      if (p.time_columns.empty()) return core::Error{"view feed: columns without time columns"};
      if (!t.time_columns.empty()) {
        if (t.time_columns != p.time_columns || t.columns != p.columns)
          return core::Error{fmt::format("view feed: spacecraft {} changed its columns", p.spacecraft)};
        return {};
      }
      t.time_columns = p.time_columns;
      t.columns = p.columns;
      return {};
    case ViewFeedPacket::kRows: {
      if (t.time_columns.empty())
        return core::Error{fmt::format("view feed: rows of spacecraft {} before its columns", p.spacecraft)};
      const std::size_t nt = t.time_columns.size(), nv = t.columns.size();
      if (p.times.size() % nt != 0 || (nv > 0 && p.values.size() % nv != 0) ||
          p.times.size() / nt != (nv > 0 ? p.values.size() / nv : p.times.size() / nt))
        return core::Error{fmt::format("view feed: rows of spacecraft {} of the wrong width", p.spacecraft)};
      // Rows already held (a packet seen twice) are skipped; a gap is closed by the rows that came.
      const std::uint64_t have = t.rows();
      const std::size_t n = p.times.size() / nt;
      const std::size_t skip =
          p.first_row < have ? static_cast<std::size_t>(std::min<std::uint64_t>(have - p.first_row, n)) : 0;
      t.times.insert(t.times.end(), p.times.begin() + static_cast<std::ptrdiff_t>(skip * nt), p.times.end());
      t.values.insert(t.values.end(), p.values.begin() + static_cast<std::ptrdiff_t>(skip * nv),
                      p.values.end());
      return {};
    }
    case ViewFeedPacket::kEnd:
      return {};
    case ViewFeedPacket::kIsc:
      if (p.isc.size() % 5 != 0) return core::Error{"view feed: ISC records of the wrong width"};
      for (std::size_t k = 0; k < p.isc.size(); k += 5) {
        IscRecord r;
        r.sent_true_ns = p.isc[k];
        r.from = static_cast<std::uint32_t>(p.isc[k + 1]);
        r.to = static_cast<std::uint32_t>(p.isc[k + 2]);
        r.delivered = p.isc[k + 3] != 0;
        r.deliver_true_ns = p.isc[k + 4];
        m.isc.push_back(r);
      }
      return {};
  }
  return core::Error{fmt::format("view feed: unknown packet kind {}", p.kind)};
}

// ViewFeedPublisher

class ViewFeedPublisher::Impl {
 public:
  std::unique_ptr<hydra::Client> client;
  std::shared_ptr<hydra::Publisher> pub;
  std::shared_ptr<RowTap> tap;
  IscSource isc;
  int index = 0;
  std::mutex mu;
  std::condition_variable cv;
  bool done = false;
  std::thread thread;

  void Run(std::atomic<std::uint64_t>& packets) {
    std::vector<spacecraft::Telemetry> mirror = tap->Columns();
    const auto i = static_cast<std::size_t>(index);
    std::uint64_t rows_sent = 0;
    std::size_t isc_from = 0;
    std::int64_t columns_at = 0;
    std::size_t consumers = 0;
    ViewFeedPacket p;
    auto publish = [&] {
      if (pub->PublishValue(p).ok()) packets.fetch_add(1);
    };
    for (bool last = false; !last;) {
      {
        std::unique_lock lock(mu);
        cv.wait_for(lock, kFeedPeriod, [&] { return done; });
        last = done;
      }
      const std::int64_t now = NowNs();
      const std::size_t c = pub->consumer_count();
      if (c > consumers || now - columns_at >= kColumnsEveryNs) {
        p = {};
        p.kind = ViewFeedPacket::kColumns;
        p.spacecraft = static_cast<std::uint32_t>(index);
        p.time_columns = mirror[i].time_columns;
        p.columns = mirror[i].columns;
        publish();
        columns_at = now;
      }
      consumers = c;
      tap->Drain(mirror);
      spacecraft::Telemetry& t = mirror[i];
      // Nobody to send to yet (the viewer's link is still coming up): the rows wait, up to a bound.
      if (c == 0) {
        const std::size_t nt = t.time_columns.size(), nv = t.columns.size();
        if (t.rows() > kHeldRows) {
          const std::size_t drop = t.rows() - kHeldRows;
          t.times.erase(t.times.begin(), t.times.begin() + static_cast<std::ptrdiff_t>(drop * nt));
          t.values.erase(t.values.begin(), t.values.begin() + static_cast<std::ptrdiff_t>(drop * nv));
          rows_sent += drop;
        }
        if (!last) continue;
      }
      const std::size_t nt = t.time_columns.size(), nv = t.columns.size();
      const std::size_t per = std::max<std::size_t>(1, kMaxFeedPayload / (8 * (nt + nv) + 1));
      for (std::size_t r = 0; r < t.rows(); r += per) {
        const std::size_t n = std::min(per, t.rows() - r);
        p = {};
        p.kind = ViewFeedPacket::kRows;
        p.spacecraft = static_cast<std::uint32_t>(index);
        p.first_row = rows_sent + r;
        p.times.assign(t.times.begin() + static_cast<std::ptrdiff_t>(r * nt),
                       t.times.begin() + static_cast<std::ptrdiff_t>((r + n) * nt));
        p.values.assign(t.values.begin() + static_cast<std::ptrdiff_t>(r * nv),
                        t.values.begin() + static_cast<std::ptrdiff_t>((r + n) * nv));
        publish();
      }
      rows_sent += t.rows();
      t.times.clear();
      t.values.clear();
      std::vector<IscRecord> records;
      if (isc) isc(isc_from, &records);
      isc_from += records.size();
      for (std::size_t r = 0; r < records.size(); r += 4096) {
        p = {};
        p.kind = ViewFeedPacket::kIsc;
        p.spacecraft = static_cast<std::uint32_t>(index);
        for (std::size_t k = r; k < std::min(records.size(), r + 4096); ++k) {
          const IscRecord& x = records[k];
          p.isc.insert(p.isc.end(),
                       {x.sent_true_ns, static_cast<std::int64_t>(x.from), static_cast<std::int64_t>(x.to),
                        x.delivered ? 1 : 0, x.deliver_true_ns});
        }
        publish();
      }
    }
    // The end; then the observer withdraws (every packet before it read), or a second passes.
    if (pub->consumer_count() == 0) return;
    p = {};
    p.kind = ViewFeedPacket::kEnd;
    p.spacecraft = static_cast<std::uint32_t>(index);
    publish();
    const std::int64_t until = NowNs() + 1'000'000'000;
    while (pub->consumer_count() > 0 && NowNs() < until)
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
};

core::Result<std::unique_ptr<ViewFeedPublisher>> ViewFeedPublisher::Start(const std::string& server,
                                                                          const std::string& run, int index,
                                                                          std::shared_ptr<RowTap> tap,
                                                                          IscSource isc,
                                                                          const std::string& host_id) {
  std::unique_ptr<ViewFeedPublisher> v(new ViewFeedPublisher());
  v->impl_ = std::make_unique<Impl>();
  Impl& im = *v->impl_;
  hydra::ClientOptions co;
  co.name = fmt::format("{}-{}.view", run, index);
  co.server = server;
  co.host_id = host_id;
  co.lease_ns = 2'000'000'000;
  auto c = hydra::Client::Connect(co);
  if (!c.ok()) return core::Error{"view feed: " + c.error().message};
  im.client = std::move(*c);
  auto pub = im.client->Provide(FeedService(run, index));
  if (!pub.ok()) return core::Error{"view feed: " + pub.error().message};
  im.pub = std::move(*pub);
  im.tap = std::move(tap);
  im.isc = std::move(isc);
  im.index = index;
  im.thread = std::thread([&im, &packets = v->packets_] { im.Run(packets); });
  return v;
}

std::size_t ViewFeedPublisher::consumers() const {
  return impl_->pub->consumer_count();
}

ViewFeedPublisher::~ViewFeedPublisher() {
  if (!impl_) return;
  {
    std::lock_guard lock(impl_->mu);
    impl_->done = true;
  }
  impl_->cv.notify_all();
  if (impl_->thread.joinable()) impl_->thread.join();
}

// ViewFeedObserver

class ViewFeedObserver::Impl {
 public:
  std::unique_ptr<hydra::Client> client;
  std::vector<std::shared_ptr<hydra::Subscription>> subs;
  std::function<bool(const LiveState&)> observe;
  std::mutex mu;  // done, and the packets the delivery threads have taken off the links
  std::condition_variable cv;
  std::vector<ViewFeedPacket> arrived;
  bool done = false;
  LiveMirror mirror;  // the observer thread's
  std::thread thread;

  // On a subscription's delivery thread, as each packet arrives: decoded and queued, never waiting
  // for the observer, so that it is off its link at once (what a process sends just before it
  // leaves goes with the link if still on it).
  void Arrived(ViewFeedObserver& o, const hydra::Message& m) {
    ViewFeedPacket p;
    hydra::Decoder dec(m.payload);
    dec.Get(p);
    if (!dec.Done()) {
      o.refused_.fetch_add(1);
      return;
    }
    std::lock_guard lock(mu);
    arrived.push_back(std::move(p));
  }

  void Run(ViewFeedObserver& o) {
    std::vector<ViewFeedPacket> batch;
    for (bool last = false; !last;) {
      {
        std::unique_lock lock(mu);
        cv.wait_for(lock, kFeedPeriod, [&] { return done; });
        last = done;  // once more, for what came before the end
        batch.swap(arrived);
      }
      for (const auto& p : batch) {
        if (!ApplyViewFeed(p, mirror).ok()) {
          o.refused_.fetch_add(1);
          continue;
        }
        o.applied_.fetch_add(1);
        // The feed's end: every packet of it is in; withdrawing tells its publisher so.
        if (p.kind == ViewFeedPacket::kEnd) subs[p.spacecraft].reset();
      }
      batch.clear();
      if (!observe(mirror.State())) {
        o.stop_requested_.store(true);
        return;
      }
    }
  }
};

core::Result<std::unique_ptr<ViewFeedObserver>> ViewFeedObserver::Start(
    const std::string& server, const std::string& run, int spacecraft,
    std::function<bool(const LiveState&)> observe) {
  std::unique_ptr<ViewFeedObserver> v(new ViewFeedObserver());
  v->impl_ = std::make_unique<Impl>();
  Impl& im = *v->impl_;
  im.mirror.telemetry.resize(static_cast<std::size_t>(spacecraft));
  im.observe = std::move(observe);
  hydra::ClientOptions co;
  co.name = run + ".viewer";
  co.server = server;
  co.lease_ns = 2'000'000'000;
  auto c = hydra::Client::Connect(co);
  if (!c.ok()) return core::Error{"view feed: " + c.error().message};
  im.client = std::move(*c);
  ViewFeedObserver* self = v.get();
  for (int i = 0; i < spacecraft; ++i) {
    hydra::Service s = FeedService(run, i);
    s.role = hydra::Role::kConsumer;
    auto sub = im.client->Consume(s, hydra::WaitMode::kBlocking,
                                  [&im, self](const hydra::Message& m) { im.Arrived(*self, m); });
    if (!sub.ok()) return core::Error{"view feed: " + sub.error().message};
    im.subs.push_back(std::move(*sub));
  }
  im.thread = std::thread([&im, self] { im.Run(*self); });
  return v;
}

void ViewFeedObserver::Stop() {
  if (!impl_) return;
  {
    std::lock_guard lock(impl_->mu);
    impl_->done = true;
  }
  impl_->cv.notify_all();
  if (impl_->thread.joinable()) impl_->thread.join();
  // No delivery after this (the delivery threads use the mirror).
  impl_->subs.clear();
  impl_->client.reset();
}

ViewFeedObserver::~ViewFeedObserver() {
  Stop();
}

}  // namespace fast::run

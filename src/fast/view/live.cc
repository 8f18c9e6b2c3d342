#include "fast/view/live.h"

#include <fmt/format.h>
#include <time.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <chrono>
#include <thread>

#include "fast/telemetry/telemetry.h"
#include "fast/view/report.h"

namespace fast::view {

using telemetry::JsonNumber;
using telemetry::JsonString;

namespace {

constexpr std::int64_t kSnapshotPeriodNs = 100'000'000;  // between document snapshots, at most 10 a second

std::int64_t MonoNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

const char* StateName(hydra::RunState s) {
  switch (s) {
    case hydra::RunState::kRunning:
      return "running";
    case hydra::RunState::kPaused:
      return "paused";
    case hydra::RunState::kStopped:
      return "stopped";
  }
  return "stopped";
}

}  // namespace

bool LiveView::Interrupted() const {
  return o_.stop && o_.stop->load();
}

core::Result<std::unique_ptr<LiveView>> LiveView::Start(const scenario::FormationSpec& resolved,
                                                        LiveOptions o) {
  std::unique_ptr<LiveView> v(new LiveView());
  v->o_ = o;
  auto a = Sampler::Create(resolved);
  if (!a.ok()) return a.error();
  auto b = Sampler::Create(resolved);
  if (!b.ok()) return b.error();
  auto c = Sampler::Create(resolved);
  if (!c.ok()) return c.error();
  v->doc_sampler_ = std::move(*a);
  v->stream_sampler_ = std::move(*b);
  v->head_sampler_ = std::move(*c);
  v->Publish("null", nullptr);  // the document with no frame yet
  std::string page = o.page;
  if (page.empty()) page = ViewerBuilt() ? std::string(ViewerHtml()) : FallbackReportHtml("null");
  v->page_ = std::make_shared<const std::string>(std::move(page));

  // Run control through HYDRA: our own server on loopback, and a client of it.
  hydra::ServerOptions so;
  so.listen = "127.0.0.1:0";
  so.pps_period_ns = 0;
  auto hs = hydra::Server::Start(so);
  if (!hs.ok()) return core::Error{fmt::format("run control (HYDRA server): {}", hs.error().message)};
  v->hydra_server_ = std::move(*hs);
  v->hydra_server_->SetRunState(hydra::RunState::kRunning);
  hydra::ClientOptions co;
  co.name = "fast-run-view";
  co.server = v->hydra_server_->address();
  // A long lease: with the default 200 ms a loaded machine (a software-rendering browser beside the
  // run) can starve the heartbeat, the server then drops the client as dead and every later pause,
  // resume or stop from the page goes unanswered.
  co.lease_ns = 10'000'000'000;
  auto hc = hydra::Client::Connect(co);
  if (!hc.ok()) return core::Error{fmt::format("run control (HYDRA client): {}", hc.error().message)};
  v->hydra_client_ = std::move(*hc);
  LiveView* self = v.get();
  v->hydra_client_->OnRunControl([self](hydra::RunState s, const std::string&) { self->OnRunControl(s); });

  ServerOptions wo;
  wo.address = o.address;
  wo.port = o.port;
  wo.page = [self] { return self->page_; };
  wo.document = [self] { return self->Document(); };
  wo.on_connect = [self] {
    std::lock_guard lock(self->mu_);
    return self->StateMessage();
  };
  wo.on_message = [self](const std::string& m) { return self->OnMessage(m); };
  auto ws = Server::Start(std::move(wo));
  if (!ws.ok()) return ws.error();
  v->server_ = std::move(*ws);
  v->wall0_ns_ = MonoNs();
  return v;
}

LiveView::~LiveView() {
  {
    std::lock_guard lock(mu_);
    finished_ = true;
  }
  cv_.notify_all();
  server_.reset();
  hydra_client_.reset();
  hydra_server_.reset();
}

hydra::RunState LiveView::run_state() const {
  std::lock_guard lock(mu_);
  return state_;
}

LiveStats LiveView::stats() const {
  std::lock_guard lock(mu_);
  LiveStats s = stats_;
  s.snapshots = snapshots_.load();
  s.documents_built = documents_built_.load();
  return s;
}

std::string LiveView::StateMessage() const {
  return fmt::format("{{\"type\": \"state\", \"run_state\": \"{}\", \"t_s\": {}}}", StateName(state_),
                     JsonNumber(sim_s_));
}

void LiveView::OnRunControl(hydra::RunState s) {
  std::string msg;
  {
    std::lock_guard lock(mu_);
    if (finished_) return;
    if (state_ == hydra::RunState::kStopped) return;  // a stopped run stays stopped
    if (s == state_) {
      msg = StateMessage();
    } else {
      state_ = s;
      ++stats_.state_changes;
      msg = StateMessage();
    }
  }
  cv_.notify_all();
  if (server_) server_->Broadcast(std::move(msg));
}

std::string LiveView::OnMessage(const std::string& text) {
  std::string type, command;
  try {
    const YAML::Node n = YAML::Load(text);
    if (n.IsMap()) {
      if (n["type"]) type = n["type"].as<std::string>("");
      if (n["command"]) command = n["command"].as<std::string>("");
    }
  } catch (const std::exception&) {
    type.clear();
  }
  if (type != "control")
    return R"({"type": "error", "message": "expected {\"type\": \"control\", \"command\": \"pause\" | \"resume\" | \"stop\"}"})";
  hydra::RunState s;
  if (command == "pause" && !o_.no_pause.empty()) {
    return fmt::format(R"({{"type": "error", "message": {}}})", JsonString(o_.no_pause));
  } else if (command == "pause") {
    s = hydra::RunState::kPaused;
  } else if (command == "resume") {
    s = hydra::RunState::kRunning;
  } else if (command == "stop") {
    s = hydra::RunState::kStopped;
  } else {
    return fmt::format(R"({{"type": "error", "message": {}}})",
                       JsonString("unknown command '" + command + "' (pause, resume or stop)"));
  }
  {
    std::lock_guard lock(mu_);
    if (finished_) return StateMessage();
  }
  auto r = hydra_client_->RequestRunControl(s);
  if (!r.ok())
    return fmt::format(R"({{"type": "error", "message": {}}})", JsonString("run control: " + r.message()));
  return "";  // the state message follows from HYDRA's run control, to every client
}

void LiveView::Publish(std::string summary_json, std::shared_ptr<const std::string> final_doc) {
  auto s = std::make_shared<Snapshot>();
  s->version = snapshots_.load() + 1;
  s->frames = frames_;  // pointers: the frames themselves are shared
  s->series = doc_sampler_->series();
  s->summary_json = std::move(summary_json);
  s->final_doc = std::move(final_doc);
  published_frames_ = frames_.size();
  last_publish_ns_ = MonoNs();
  std::shared_ptr<const Snapshot> old;  // released after the lock
  {
    std::lock_guard lock(snap_mu_);
    old = std::move(snap_);
    snap_ = std::move(s);
  }
  ++snapshots_;
}

std::shared_ptr<const std::string> LiveView::Document() {
  std::shared_ptr<const Snapshot> snap;
  {
    std::lock_guard lock(snap_mu_);
    snap = snap_;
  }
  if (snap->final_doc) return snap->final_doc;
  std::lock_guard lock(cache_mu_);
  if (cached_doc_ && cached_version_ == snap->version) return cached_doc_;
  if (o_.on_document_build) o_.on_document_build();
  DocumentParts p;
  p.live = true;
  p.summary_json = snap->summary_json;
  p.sampler = head_sampler_.get();
  p.shared_frames = &snap->frames;
  p.series = &snap->series;
  static const std::vector<EventItem> kNone;
  p.events = &kNone;
  cached_doc_ = std::make_shared<const std::string>(AssembleDocument(p));
  cached_version_ = snap->version;
  ++documents_built_;
  return cached_doc_;
}

bool LiveView::Observe(double sim_s, const std::vector<const spacecraft::Telemetry*>& telemetry,
                       const std::vector<IscRecord>& isc) {
  std::string frame_msg;
  {
    std::unique_lock lock(mu_);
    // Paused (while the chunk ran): nothing new is shown until it resumes.
    while (!finished_ && state_ == hydra::RunState::kPaused && !Interrupted()) {
      if (frames_.size() > published_frames_) Publish("null", nullptr);  // paused: all it has
      const std::int64_t p0 = MonoNs();
      cv_.wait_for(lock, std::chrono::milliseconds(100));
      paused_ns_ += MonoNs() - p0;
    }
    if (finished_ || state_ == hydra::RunState::kStopped) return false;
    if (stats_.observed++ == 0 && o_.pace > 0)
      wall0_ns_ = MonoNs() - static_cast<std::int64_t>(sim_s / o_.pace * 1e9);
    sim_s_ = sim_s;
    // Rows every spacecraft of this process has.
    std::size_t rows = SIZE_MAX;
    const spacecraft::Telemetry* ref = nullptr;
    for (const auto* t : telemetry)
      if (t) {
        rows = std::min(rows, t->rows());
        if (!ref) ref = t;
      }
    if (ref && rows != SIZE_MAX && rows > 0) {
      const std::size_t nt = ref->time_columns.size();
      for (; next_row_ < rows; ++next_row_) {
        if (ref->times[next_row_ * nt] % doc_sampler_->sample_ticks() != 0) continue;
        auto f = doc_sampler_->Sample(telemetry, next_row_, isc);
        if (f.ok()) {
          frames_.push_back(std::make_shared<const Frame>(std::move(*f)));
          ++stats_.doc_frames;
        }
      }
      const std::int64_t now = MonoNs();
      const auto min_gap = static_cast<std::int64_t>(1e9 / std::max(1.0, o_.max_frame_rate_hz));
      // A frame when one is due and there is a row it has not shown.
      if ((stats_.frames_sent == 0 || now - last_frame_ns_ >= min_gap) &&
          (stats_.frames_sent == 0 || rows - 1 > last_stream_row_)) {
        last_stream_row_ = rows - 1;
        auto f = stream_sampler_->Sample(telemetry, rows - 1, isc, false);
        if (f.ok()) {
          std::string series;
          const auto& all = doc_sampler_->series();
          series_sent_.resize(all.size(), 0);
          for (std::size_t k = 0; k < all.size(); ++k) {
            const auto& s = all[k];
            if (series_sent_[k] >= s.t_s.size()) continue;
            std::string t = "[", y = "[";
            for (std::size_t j = series_sent_[k]; j < s.t_s.size(); ++j) {
              t += (j > series_sent_[k] ? "," : "") + JsonNumber(s.t_s[j]);
              y += (j > series_sent_[k] ? "," : "") + JsonNumber(s.y[j]);
            }
            series_sent_[k] = s.t_s.size();
            series += fmt::format("{}{{\"plot\": {}, \"label\": {}, \"unit\": {}, \"t_s\": {}], \"y\": {}]}}",
                                  series.empty() ? "" : ", ", JsonString(s.plot), JsonString(s.label),
                                  JsonString(s.unit), t, y);
          }
          frame_msg = fmt::format(
              "{{\"type\": \"frame\", \"t_s\": {}, \"sim_s\": {}, \"spacecraft\": {}, \"links_dropping\": "
              "{}, "
              "\"series\": [{}], \"events\": []}}",
              JsonNumber(f->t_s), JsonNumber(sim_s), FrameSpacecraftJson(*f), BoolArray(f->links_dropping),
              series);
          last_frame_ns_ = now;
          const double wall = static_cast<double>(now) * 1e-9;
          if (stats_.frames_sent == 0) stats_.first_frame_wall_s = wall;
          stats_.last_frame_wall_s = wall;
          ++stats_.frames_sent;
        }
      }
    }
  }
  if (!frame_msg.empty()) server_->Broadcast(std::move(frame_msg));
  // New document frames: a snapshot for /api/run, at most every 100 ms (each copies the series).
  if (frames_.size() > published_frames_ && MonoNs() - last_publish_ns_ >= kSnapshotPeriodNs)
    Publish("null", nullptr);

  std::unique_lock lock(mu_);
  for (;;) {
    if (finished_ || state_ == hydra::RunState::kStopped) return false;
    if (Interrupted()) return true;  // the run stops itself at its next chunk
    if (state_ == hydra::RunState::kPaused) {
      if (frames_.size() > published_frames_) Publish("null", nullptr);  // paused: all it has
      const std::int64_t p0 = MonoNs();
      cv_.wait_for(lock, std::chrono::milliseconds(100));
      paused_ns_ += MonoNs() - p0;
      continue;
    }
    if (o_.pace <= 0) return true;
    // Paced: this much simulated time is due at wall0 + paused + sim / pace.
    const auto due = wall0_ns_ + paused_ns_ + static_cast<std::int64_t>(sim_s / o_.pace * 1e9);
    const std::int64_t now = MonoNs();
    if (now >= due) return true;
    cv_.wait_for(lock, std::chrono::nanoseconds(std::min<std::int64_t>(due - now, 50'000'000)));
  }
}

void LiveView::Finish(const std::filesystem::path& run_dir, const std::string& summary_json) {
  std::shared_ptr<const std::string> doc;
  if (!run_dir.empty()) {
    auto d = BuildDocument(run_dir);
    if (d.ok()) doc = std::make_shared<const std::string>(std::move(*d));
  }
  std::string state;
  {
    std::lock_guard lock(mu_);
    summary_json_ = summary_json.empty() ? "null" : summary_json;
    state_ = hydra::RunState::kStopped;
    finished_ = true;
    state = StateMessage();
  }
  cv_.notify_all();
  Publish(summary_json_, doc);  // the run directory's document, or every frame so far and the summary
  server_->Broadcast(fmt::format("{{\"type\": \"summary\", \"summary\": {}}}", summary_json_));
  server_->Broadcast(std::move(state));
}

}  // namespace fast::view

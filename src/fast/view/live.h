// The live view of a running scenario (fast run --view): the viewer page served while the run goes,
// the document so far at /api/run ("live": true), frames pushed over /ws at most 30 times a second
// of wall time, and the page's pause / resume / stop carried through HYDRA's run control: an
// in-process HYDRA server on loopback and a client of it whose run-control callback is the run's
// gate. The run thread calls Observe between its chunks; Observe paces the run (sim seconds per
// wall second), blocks while the run state is paused and returns false once it is stopped.
//
// /api/run never holds the run: the run thread publishes a snapshot of the document's frames and
// series (at most every 100 ms of wall time, when it has new ones; the frames shared, not copied)
// by swapping a pointer under a lock of its own, and the server's thread builds the JSON of the
// latest snapshot from it, once per snapshot however many ask, holding no lock the run takes.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "fast/core/error.h"
#include "fast/hydra/client.h"
#include "fast/hydra/server.h"
#include "fast/scenario/scenario.h"
#include "fast/view/document.h"
#include "fast/view/server.h"

namespace fast::view {

struct LiveOptions {
  std::string address = "127.0.0.1";
  std::uint16_t port = 0;
  // Simulated seconds per wall second (1: real time); 0: as fast as the run goes.
  double pace = 1.0;
  double max_frame_rate_hz = 30;
  std::string page;  // the viewer page (empty: the embedded one, or a note that it was not built)
  // Set (Ctrl-C): a paused or paced run is let go, so that the run sees it at its next chunk.
  const std::atomic<bool>* stop = nullptr;
  // Tests: called on the server's thread as it starts building a document from a snapshot.
  std::function<void()> on_document_build;
  // Not empty: the run cannot pause (real time, spacecraft processes); the page's pause is refused
  // with this message.
  std::string no_pause;
};

struct LiveStats {
  std::int64_t observed = 0;                             // Observe calls
  std::int64_t frames_sent = 0;                          // frame messages broadcast
  std::int64_t doc_frames = 0;                           // frames of the document (<= 2 per simulated second)
  double first_frame_wall_s = 0, last_frame_wall_s = 0;  // monotonic, of the first and last frame sent
  std::int64_t state_changes = 0;
  std::int64_t snapshots = 0;        // document snapshots published (the first at Start)
  std::int64_t documents_built = 0;  // documents built from them for /api/run (one per snapshot at most)
};

class LiveView {
 public:
  static core::Result<std::unique_ptr<LiveView>> Start(const scenario::FormationSpec& resolved,
                                                       LiveOptions o);
  ~LiveView();
  LiveView(const LiveView&) = delete;
  LiveView& operator=(const LiveView&) = delete;

  std::string url() const { return server_->url(); }
  Server& server() { return *server_; }
  hydra::RunState run_state() const;

  // Observe and Finish come from one thread at a time (the run's, or an observer thread joined
  // before Finish).
  // From the run thread between chunks: `sim_s` simulated so far, every spacecraft's telemetry
  // (not written to while Observe runs; null: not in this process) and the ISC records so far.
  // Samples the new rows, pushes a frame when one is due, paces, waits while paused. False: stop.
  bool Observe(double sim_s, const std::vector<const spacecraft::Telemetry*>& telemetry,
               const std::vector<IscRecord>& isc);
  // The run is over: its run directory written (the document is rebuilt from it, events included,
  // "live": false) or not (`run_dir` empty). Sends the summary and the stopped state.
  void Finish(const std::filesystem::path& run_dir, const std::string& summary_json);

  LiveStats stats() const;

 private:
  LiveView() = default;
  void OnRunControl(hydra::RunState s);
  bool Interrupted() const;
  std::string StateMessage() const;  // under mu_
  std::string OnMessage(const std::string& text);
  std::shared_ptr<const std::string> Document();

  // What /api/run serves: the document's frames and series so far, or the finished run's document.
  struct Snapshot {
    std::int64_t version = 0;
    std::vector<std::shared_ptr<const Frame>> frames;
    std::vector<Series> series;
    std::string summary_json = "null";
    std::shared_ptr<const std::string> final_doc;  // set: served as it is
  };
  // From the run thread (Start, Observe, Finish): a new snapshot in place of the last.
  void Publish(std::string summary_json, std::shared_ptr<const std::string> final_doc);

  LiveOptions o_;
  // doc_sampler_, frames_ and the rows below are the run thread's alone; head_sampler_ (never
  // sampled) gives the server's thread the document's fixed parts.
  std::unique_ptr<Sampler> doc_sampler_, stream_sampler_, head_sampler_;
  std::vector<std::shared_ptr<const Frame>> frames_;
  std::size_t next_row_ = 0;              // the next telemetry row to sample for the document
  std::size_t last_stream_row_ = 0;       // the row of the last frame streamed
  std::vector<std::size_t> series_sent_;  // points of each series already streamed
  std::shared_ptr<const std::string> page_;
  std::string summary_json_ = "null";
  std::size_t published_frames_ = 0;  // frames_ in the last snapshot
  std::int64_t last_publish_ns_ = 0;

  mutable std::mutex snap_mu_;  // held for a pointer copy or swap, nothing else
  std::shared_ptr<const Snapshot> snap_;
  std::atomic<std::int64_t> snapshots_{0}, documents_built_{0};
  std::mutex cache_mu_;  // the server's thread: the document of the last snapshot built
  std::int64_t cached_version_ = -1;
  std::shared_ptr<const std::string> cached_doc_;

  mutable std::mutex mu_;
  std::condition_variable cv_;
  hydra::RunState state_ = hydra::RunState::kRunning;
  bool finished_ = false;
  double sim_s_ = 0;
  std::int64_t wall0_ns_ = 0, paused_ns_ = 0, last_frame_ns_ = 0;
  LiveStats stats_;

  std::unique_ptr<hydra::Server> hydra_server_;
  std::unique_ptr<hydra::Client> hydra_client_;
  std::unique_ptr<Server> server_;  // last: its handlers use the rest
};

}  // namespace fast::view

// The viewer's run document (format fast-run-view/1, web/PROTOCOL.md): what a run directory says
// of a run, in the shape the page draws. Every body's pose comes from the multibody model
// of the resolved scenario evaluated at each telemetry row's generalised coordinates, thrusters and
// wheels from the vehicles' device specs, ISC per link from isc/<sender>.csv, the formation error
// from the plan's reference, events from events.jsonl.
//
// A Sampler turns telemetry rows (of a finished run's CSV files, or of a running formation's
// spacecraft in memory) into frames and series points; BuildDocument runs it over a run directory,
// and the live view (live.h) over the rows a run has written so far.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "fast/core/error.h"
#include "fast/dynamics/multibody.h"
#include "fast/run/run.h"
#include "fast/scenario/scenario.h"
#include "fast/spacecraft/spacecraft.h"

namespace fast::view {

inline constexpr const char* kFormat = "fast-run-view/1";

// One ISC message as the run recorded it (run.h, isc/<sender>.csv).
using IscRecord = run::IscRecord;

struct Pose {
  math::Vec3 p = math::Vec3::Zero();
  math::Vec4 q = math::Vec4(1, 0, 0, 0);  // [w, x, y, z], body to inertial
};

struct BodyInfo {
  std::string name;
  math::Vec3 box_m = math::Vec3::Zero();  // the box of the body's mass and inertia
  math::Vec3 com_m = math::Vec3::Zero();  // its centre (the centre of mass), body frame
  double mass_kg = 0;
};
struct ThrusterInfo {
  std::string name;
  int body = 0;                                // index into the spacecraft's bodies
  math::Vec3 position_m = math::Vec3::Zero();  // node origin, body frame
  math::Vec3 direction = math::Vec3::UnitZ();  // of the force on the body, body frame
  double propellant0_kg = 0;
};
struct SpacecraftInfo {
  std::string name;
  bool leader = false;
  std::vector<BodyInfo> bodies;
  std::vector<ThrusterInfo> thrusters;
  std::vector<std::string> wheels;
};
struct LinkInfo {
  int from = 0, to = 0;
};

// A box of mass m with the principal moments of inertia I (about its centre): edges
// sqrt(6 (I_j + I_k - I_i) / m), at least 1 cm each.
math::Vec3 EquivalentBox(double mass, const math::Vec3& principal_inertia);

// One frame: every spacecraft's body poses and thruster duties (mean over the telemetry rows since
// the previous frame), and which links drop.
struct Frame {
  double t_s = 0;
  std::vector<std::vector<Pose>> poses;     // [spacecraft][body]
  std::vector<std::vector<double>> thrust;  // [spacecraft][thruster]
  std::vector<char> links_dropping;         // [link]
};

struct Series {
  std::string plot, label, unit;
  std::vector<double> t_s, y;
};

struct EventItem {
  double t_s = 0;
  std::string kind, spacecraft, text;
  std::string detail_json = "{}";
};

// The scene of a run and the state of sampling it.
class Sampler {
 public:
  // `spec`: the resolved scenario (scenario.resolved.yaml).
  static core::Result<std::unique_ptr<Sampler>> Create(const scenario::FormationSpec& spec);

  const scenario::FormationSpec& spec() const { return spec_; }
  const std::vector<SpacecraftInfo>& spacecraft() const { return info_; }
  const std::vector<LinkInfo>& links() const { return links_; }
  // Every series, empty until sampled (their order is fixed at creation).
  const std::vector<Series>& series() const { return series_; }
  // Ticks between samples: a multiple of the telemetry and formation rates, 0.5 s or more.
  std::int64_t sample_ticks() const { return sample_ticks_; }

  // Adds a link for every (from, to) pair of the records that no scenario link covers (a message
  // refused for want of a link still counts on its pair). Before the first Sample.
  void AddLinksOf(const std::vector<IscRecord>& isc);

  // Every body's pose of spacecraft i for generalised coordinates q (the model's layout).
  void Poses(int i, const Eigen::VectorXd& q, std::vector<Pose>* out);

  // Samples row `row` of every spacecraft's telemetry (null or short: a lost spacecraft, left at
  // its last pose) and the ISC records sent so far (sorted by send time; `isc_complete`: every
  // record up to this row's time is there). Telemetry columns are bound on first use. Appends the
  // series points when `series` and returns the frame.
  core::Result<Frame> Sample(const std::vector<const spacecraft::Telemetry*>& telemetry, std::size_t row,
                             const std::vector<IscRecord>& isc, bool series = true);
  // Rows r with tick % sample_ticks() == 0 of this telemetry (first rows of every spacecraft).
  std::vector<std::size_t> SampleRows(const spacecraft::Telemetry& t) const;

 private:
  struct Columns {
    bool bound = false;
    std::vector<int> q;                 // nq
    std::vector<int> duty, propellant;  // per thruster
    std::vector<int> wheel_speed;       // per wheel
    int clock_valid = -1;
    std::vector<int> clock_offset;  // per spacecraft index
    std::size_t last_row = 0;       // the previous frame's row (thrust means)
    bool sampled = false;
  };
  Sampler() = default;
  core::Status Bind(int i, const spacecraft::Telemetry& t);
  scenario::FormationSpec spec_;
  std::vector<SpacecraftInfo> info_;
  std::vector<LinkInfo> links_;
  std::vector<Series> series_;
  std::vector<dynamics::Workspace> ws_;
  std::vector<Columns> cols_;
  std::vector<std::vector<Pose>> last_poses_;
  std::vector<std::int64_t> link_dropped_;  // dropped counts at the previous frame
  std::vector<int> link_index_;             // [from * n + to] -> link, -1: none
  std::vector<std::int64_t> link_sent_, link_delivered_;
  std::size_t isc_cursor_ = 0;
  std::int64_t sample_ticks_ = 500;
  // Series indices.
  std::vector<int> s_formation_, s_truth_, s_estimate_, s_propellant_;
  std::vector<std::vector<int>> s_wheel_;
  std::vector<int> s_isc_;  // 3 per link: sent, delivered, dropped
};

// The JSON of the parts of a document.
std::string SpacecraftJson(const std::vector<SpacecraftInfo>& sc);
// Links; with `isc`, each with its totals over the records (sent, delivered, dropped).
std::string LinksJson(const Sampler& s, const std::vector<IscRecord>* isc = nullptr);
// One frame's "spacecraft" array of the live stream (single values).
std::string FrameSpacecraftJson(const Frame& f);
std::string BoolArray(const std::vector<char>& v);
std::string EventJson(const EventItem& e);
std::string EnvironmentJson(const scenario::FormationSpec& spec);

// A run directory read back.
struct RunData {
  scenario::FormationSpec spec;
  std::string summary_json = "null";             // summary.json as written (null if missing)
  std::vector<spacecraft::Telemetry> telemetry;  // per spacecraft (empty if it has none)
  std::vector<IscRecord> isc;                    // every sender's, by send time
  std::vector<EventItem> events;
};
core::Result<RunData> ReadRun(const std::filesystem::path& dir);
// A telemetry CSV as written by fast run (time columns up to wall_ns, then the values).
core::Result<spacecraft::Telemetry> ReadTelemetryCsv(const std::filesystem::path& path);
// isc/<sender>.csv: sent_true_ns,from,to,delivered,deliver_true_ns.
core::Result<std::vector<IscRecord>> ReadIscCsv(const std::filesystem::path& path);
using run::IscCsv;  // the writer, in the run layer
// events.jsonl lines as events of the document.
core::Result<std::vector<EventItem>> ReadEvents(const std::filesystem::path& path);

// The document of a finished run.
struct DocumentStats {
  std::size_t frames = 0, series = 0, bytes = 0;
};
core::Result<std::string> BuildDocument(const std::filesystem::path& run_dir, DocumentStats* stats = nullptr);
core::Result<std::string> BuildDocument(const RunData& run, DocumentStats* stats = nullptr);

// Document assembly from parts (shared with the live view).
struct DocumentParts {
  bool live = false;
  std::string summary_json = "null";
  const Sampler* sampler = nullptr;
  const std::vector<Frame>* frames = nullptr;
  // Instead of `frames` and the sampler's series: a live view's snapshot of them (live.h), which
  // shares its frames with the next one.
  const std::vector<std::shared_ptr<const Frame>>* shared_frames = nullptr;
  const std::vector<Series>* series = nullptr;
  const std::vector<EventItem>* events = nullptr;
  const std::vector<IscRecord>* isc = nullptr;  // every record of the run (link totals)
};
std::string AssembleDocument(const DocumentParts& p);

}  // namespace fast::view

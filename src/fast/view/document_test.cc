// The run document (web/PROTOCOL.md) of a short real FCT run: geometry from the vehicle files,
// body poses from the multibody model, frames every 0.5 s, the formation error against the summary,
// ISC per link against the summary, SCLK truth from the telemetry.
#include "fast/view/document.h"

#include <gtest/gtest.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "fast/run/run.h"
#include "test_run.h"

namespace fast::view {
namespace {

namespace fs = std::filesystem;

TEST(EquivalentBox, BoxOfItsOwnInertia) {
  // A 1 x 2 x 3 m box of 6 kg: I = m/12 (b^2 + c^2), ... = [6.5, 5, 2.5].
  const math::Vec3 b = EquivalentBox(6.0, math::Vec3(6.5, 5.0, 2.5));
  EXPECT_NEAR(b.x(), 1.0, 1e-12);
  EXPECT_NEAR(b.y(), 2.0, 1e-12);
  EXPECT_NEAR(b.z(), 3.0, 1e-12);
  // A point mass: every edge at the 1 cm floor.
  const math::Vec3 p = EquivalentBox(1.0, math::Vec3::Zero());
  EXPECT_EQ(p, math::Vec3(0.01, 0.01, 0.01));
}

TEST(Sampler, FctRobotGeometryFromItsVehicleFile) {
  auto spec = scenario::LoadScenario(FAST_SOURCE_DIR "/scenarios/fct.yaml");
  ASSERT_TRUE(spec.ok()) << spec.error().message;
  auto s = Sampler::Create(*spec);
  ASSERT_TRUE(s.ok()) << s.error().message;
  const auto& sc = (*s)->spacecraft();
  ASSERT_EQ(sc.size(), 3u);
  EXPECT_TRUE(sc[0].leader);
  EXPECT_FALSE(sc[1].leader);
  ASSERT_EQ(sc[0].bodies.size(), 3u);
  EXPECT_EQ(sc[0].bodies[0].name, "translation_stage");
  EXPECT_EQ(sc[0].bodies[2].name, "attitude_platform");
  EXPECT_EQ(sc[0].thrusters.size(), 16u);
  EXPECT_EQ(sc[0].wheels, (std::vector<std::string>{"rw_x", "rw_y", "rw_z"}));
  // Thrusters on the attitude platform's arms, 0.55 m out in the bearing-centre plane.
  for (const auto& t : sc[0].thrusters) {
    EXPECT_EQ(t.body, 2) << t.name;
    EXPECT_NEAR(std::hypot(t.position_m.x(), t.position_m.y()), 0.55, 1e-12) << t.name;
    EXPECT_NEAR(t.direction.norm(), 1.0, 1e-12) << t.name;
  }
  // Directed links of "all -> all".
  EXPECT_EQ((*s)->links().size(), 6u);
  EXPECT_EQ((*s)->sample_ticks(), 500);
}

TEST(Sampler, BodyPosesOfAKnownState) {
  auto spec = scenario::LoadScenario(FAST_SOURCE_DIR "/scenarios/fct.yaml");
  ASSERT_TRUE(spec.ok()) << spec.error().message;
  auto s = Sampler::Create(*spec);
  ASSERT_TRUE(s.ok());
  // Floor x, y, yaw; lift 5 cm; the platform level (spherical 0, 0, 0).
  Eigen::VectorXd q(7);
  q << 1.2, 0.25, 0.3, 0.05, 0, 0, 0;
  std::vector<Pose> p;
  (*s)->Poses(0, q, &p);
  ASSERT_EQ(p.size(), 3u);
  const math::Vec4 yaw(std::cos(0.15), 0, 0, std::sin(0.15));
  // The translation stage on the floor; the vertical stage 0.6 m above it (+ lift); the attitude
  // platform at the bearing seat 0.4 m above that.
  const math::Vec3 expect[3] = {{1.2, 0.25, 0}, {1.2, 0.25, 0.65}, {1.2, 0.25, 1.05}};
  for (int b = 0; b < 3; ++b) {
    EXPECT_NEAR((p[b].p - expect[b]).norm(), 0, 1e-12) << b;
    EXPECT_NEAR((p[b].q - yaw).norm(), 0, 1e-12) << b;
  }
  // Tilted 0.1 rad about the platform's x: its attitude only.
  q << 1.2, 0.25, 0.3, 0.05, 0.1, 0, 0;
  (*s)->Poses(0, q, &p);
  const math::Vec4 tilt(std::cos(0.15) * std::cos(0.05), std::cos(0.15) * std::sin(0.05),
                        std::sin(0.15) * std::sin(0.05), std::sin(0.15) * std::cos(0.05));
  EXPECT_NEAR((p[2].q - tilt).norm(), 0, 1e-12);
  EXPECT_NEAR((p[2].p - expect[2]).norm(), 0, 1e-12);
  EXPECT_NEAR((p[1].q - yaw).norm(), 0, 1e-12);
}

// A failed SetUpTestSuite (the run or its document) fails every test of the suite, never skips it.
#define REQUIRE_DOCUMENT() \
  ASSERT_NE(doc_, nullptr) << "no run document: SetUpTestSuite failed (its message is above)"

class RunDocument : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(TestRunDir("document"));
    auto r = MakeTestRun(*dir_);
    ASSERT_TRUE(r.ok()) << r.message();
    DocumentStats st;
    auto doc = BuildDocument(*dir_, &st);
    ASSERT_TRUE(doc.ok()) << doc.error().message;
    text_ = new std::string(*doc);
    stats_ = st;
    doc_ = new YAML::Node(YAML::Load(*doc));
    summary_ = new YAML::Node(YAML::LoadFile((*dir_ / "summary.json").string()));
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(*dir_, ec);
    delete dir_;
    delete doc_;
    delete summary_;
    delete text_;
  }
  static const YAML::Node& doc() { return *doc_; }
  static const YAML::Node& summary() { return *summary_; }
  static fs::path* dir_;
  static YAML::Node *doc_, *summary_;
  static std::string* text_;
  static DocumentStats stats_;
};
fs::path* RunDocument::dir_ = nullptr;
YAML::Node* RunDocument::doc_ = nullptr;
YAML::Node* RunDocument::summary_ = nullptr;
std::string* RunDocument::text_ = nullptr;
DocumentStats RunDocument::stats_;

TEST_F(RunDocument, Header) {
  REQUIRE_DOCUMENT();
  EXPECT_EQ(doc()["format"].as<std::string>(), "fast-run-view/1");
  EXPECT_FALSE(doc()["live"].as<bool>());
  EXPECT_EQ(doc()["scenario"].as<std::string>(), "fct");
  EXPECT_EQ(doc()["summary"]["telemetry_sha256"].as<std::string>(),
            summary()["telemetry_sha256"].as<std::string>());
  EXPECT_EQ(doc()["environment"]["kind"].as<std::string>(), "room");
  EXPECT_DOUBLE_EQ(doc()["environment"]["wall_radius_m"].as<double>(), 6.095);
  ASSERT_EQ(doc()["spacecraft"].size(), 3u);
  EXPECT_EQ(doc()["spacecraft"][1]["name"].as<std::string>(), "robot2");
  EXPECT_EQ(doc()["spacecraft"][0]["bodies"].size(), 3u);
  EXPECT_EQ(doc()["spacecraft"][0]["thrusters"].size(), 16u);
  EXPECT_EQ(doc()["links"].size(), 6u);
  EXPECT_EQ(stats_.bytes, text_->size());
}

TEST_F(RunDocument, FramesEveryHalfSecondOfTheLeadersClock) {
  REQUIRE_DOCUMENT();
  const auto t = doc()["frames"]["t_s"];
  // 20 s: rows at ticks 0, 500, ..., 20000 of robot1 (its clock runs 5 ppm fast).
  ASSERT_EQ(t.size(), 41u);
  EXPECT_EQ(stats_.frames, 41u);
  auto tel = ReadTelemetryCsv(*dir_ / "telemetry" / "robot1.csv");
  ASSERT_TRUE(tel.ok());
  const std::size_t nt = tel->time_columns.size();
  for (std::size_t k = 0; k < t.size(); ++k) {
    const std::size_t row = k * 5;  // a row every 100 ticks
    ASSERT_EQ(tel->times[row * nt], static_cast<std::int64_t>(k * 500));
    EXPECT_EQ(t[k].as<double>(), static_cast<double>(tel->times[row * nt + 1]) * 1e-9) << k;
    if (k) {
      EXPECT_NEAR(t[k].as<double>() - t[k - 1].as<double>(), 0.5, 1e-5);
    }
  }
  const auto sc = doc()["frames"]["spacecraft"];
  ASSERT_EQ(sc.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    ASSERT_EQ(sc[i]["bodies"].size(), 3u);
    EXPECT_EQ(sc[i]["bodies"][0]["position_m"].size(), 41u);
    EXPECT_EQ(sc[i]["bodies"][2]["attitude"].size(), 41u);
    EXPECT_EQ(sc[i]["thrust"].size(), 41u);
    EXPECT_EQ(sc[i]["thrust"][0].size(), 16u);
  }
  EXPECT_EQ(doc()["frames"]["links_dropping"].size(), 41u);
  EXPECT_EQ(doc()["frames"]["links_dropping"][0].size(), 6u);
}

TEST_F(RunDocument, FirstFrameIsTheInitialState) {
  REQUIRE_DOCUMENT();
  // scenarios/fct.yaml's initial positions, at rest and level; the platform 1.0 m up.
  const double start[3][2] = {{1.2, 0.25}, {-0.4, 1.1}, {-1.0, -1.65}};
  for (std::size_t i = 0; i < 3; ++i) {
    const auto b = doc()["frames"]["spacecraft"][i]["bodies"];
    for (std::size_t k = 0; k < 3; ++k) {
      const auto p = b[k]["position_m"][0];
      EXPECT_DOUBLE_EQ(p[0].as<double>(), start[i][0]) << i << " " << k;
      EXPECT_DOUBLE_EQ(p[1].as<double>(), start[i][1]) << i << " " << k;
      EXPECT_DOUBLE_EQ(p[2].as<double>(), k == 0 ? 0.0 : k == 1 ? 0.6 : 1.0) << i << " " << k;
      const auto q = b[k]["attitude"][0];
      EXPECT_EQ(q[0].as<double>(), 1.0);
      EXPECT_EQ(q[3].as<double>(), 0.0);
    }
  }
}

TEST_F(RunDocument, FormationErrorIsTheSummarysRms) {
  REQUIRE_DOCUMENT();
  // The test run samples the formation every 0.5 s (formation_rate_hz 2): the document's points
  // are the summary's samples, one series per follower.
  std::vector<YAML::Node> fe;
  for (const auto& s : doc()["series"])
    if (s["plot"].as<std::string>() == "formation_error") fe.push_back(s);
  ASSERT_EQ(fe.size(), 2u);
  EXPECT_EQ(fe[0]["label"].as<std::string>(), "robot2");
  EXPECT_EQ(fe[1]["label"].as<std::string>(), "robot3");
  const double settling = summary()["formation"]["settling_s"].as<double>();
  ASSERT_EQ(settling, kTestSettlingS);
  double sq = 0, max = 0, last = 0;
  std::int64_t n = 0;
  // robot2's clock runs 20 ppm slow: its last row (tick 20000) is beyond the 20 s, so the last
  // sample is robot3's alone, and the summary's statistics stop at the samples both have.
  ASSERT_EQ(fe[0]["t_s"].size(), 40u);
  ASSERT_EQ(fe[1]["t_s"].size(), 41u);
  for (std::size_t k = 0; k < fe[0]["t_s"].size(); ++k) {
    ASSERT_EQ(fe[0]["t_s"][k].as<double>(), fe[1]["t_s"][k].as<double>());
    if (fe[0]["t_s"][k].as<double>() < settling) continue;
    const double a = fe[0]["y"][k].as<double>(), b = fe[1]["y"][k].as<double>();
    const double e = std::sqrt((a * a + b * b) / 2);
    sq += e * e;
    max = std::max(max, e);
    last = e;
    ++n;
  }
  EXPECT_EQ(n, summary()["formation"]["samples"].as<std::int64_t>());
  EXPECT_EQ(n, 29);  // 5.5 s .. 19.5 s (robot1 reads 5 s 1.5 ms before true 5 s)
  const double rms = std::sqrt(sq / static_cast<double>(n));
  EXPECT_NEAR(rms, summary()["formation"]["rms_error_m"].as<double>(), 1e-15);
  EXPECT_NEAR(max, summary()["formation"]["max_error_m"].as<double>(), 1e-15);
  EXPECT_NEAR(last, summary()["formation"]["final_error_m"].as<double>(), 1e-15);
  EXPECT_GT(rms, 0.01);  // acquiring: well off the slots
}

TEST_F(RunDocument, IscPerLinkAddsUpToTheSummary) {
  REQUIRE_DOCUMENT();
  std::int64_t sent = 0, delivered = 0, dropped = 0;
  for (const auto& l : doc()["links"]) {
    sent += l["sent"].as<std::int64_t>();
    delivered += l["delivered"].as<std::int64_t>();
    dropped += l["dropped"].as<std::int64_t>();
    EXPECT_EQ(l["sent"].as<std::int64_t>(),
              l["delivered"].as<std::int64_t>() + l["dropped"].as<std::int64_t>());
  }
  EXPECT_EQ(sent, summary()["isc"]["sent"].as<std::int64_t>());
  EXPECT_EQ(delivered, summary()["isc"]["delivered"].as<std::int64_t>());
  EXPECT_EQ(dropped, summary()["isc"]["dropped"].as<std::int64_t>());
  EXPECT_GT(sent, 100);
  // The series: cumulative per link, three per link, never decreasing, their last points the
  // records sent up to the last frame.
  auto records = ReadRun(*dir_);
  ASSERT_TRUE(records.ok());
  const double t_end = doc()["frames"]["t_s"][40].as<double>();
  std::int64_t upto = 0;
  for (const auto& r : records->isc)
    if (static_cast<double>(r.sent_true_ns) * 1e-9 <= t_end) ++upto;
  std::int64_t series_sent = 0;
  int n = 0;
  for (const auto& s : doc()["series"]) {
    if (s["plot"].as<std::string>() != "isc") continue;
    ++n;
    for (std::size_t k = 1; k < s["y"].size(); ++k)
      EXPECT_GE(s["y"][k].as<double>(), s["y"][k - 1].as<double>());
    const std::string label = s["label"].as<std::string>();
    if (label.size() > 5 && label.substr(label.size() - 5) == " sent")
      series_sent += static_cast<std::int64_t>(s["y"][s["y"].size() - 1].as<double>());
  }
  EXPECT_EQ(n, 18);
  EXPECT_EQ(series_sent, upto);
}

TEST_F(RunDocument, SclkOffsetTruthFromTheTelemetry) {
  REQUIRE_DOCUMENT();
  bool found = false;
  for (const auto& s : doc()["series"]) {
    if (s["label"].as<std::string>() != "robot2 truth") continue;
    found = true;
    EXPECT_EQ(s["plot"].as<std::string>(), "sclk_offset");
    EXPECT_EQ(s["unit"].as<std::string>(), "s");
    // robot2: -3 ms at tick 0, drifting -20 ppm.
    EXPECT_NEAR(s["y"][0].as<double>(), -3e-3, 1e-6);
    const std::size_t k = s["y"].size() - 1;
    EXPECT_EQ(k, 39u);
    EXPECT_NEAR(s["y"][k].as<double>(), -3e-3 - 20e-6 * s["t_s"][k].as<double>(), 2e-6);
  }
  EXPECT_TRUE(found);
  int wheels = 0, propellant = 0;
  for (const auto& s : doc()["series"]) {
    wheels += s["plot"].as<std::string>() == "wheel_speed";
    propellant += s["plot"].as<std::string>() == "propellant";
  }
  EXPECT_EQ(wheels, 9);
  EXPECT_EQ(propellant, 3);
  // Propellant used at the end is what the summary says (the last row is the end of the run
  // within one telemetry period).
  for (const auto& s : doc()["series"])
    if (s["plot"].as<std::string>() == "propellant" && s["label"].as<std::string>() == "robot1") {
      EXPECT_NEAR(s["y"][40].as<double>(), summary()["spacecraft"][0]["propellant_used_kg"].as<double>(),
                  2e-4);
    }
}

TEST(ReadRun, ErrorsNameTheFile) {
  auto r = ReadRun("/nonexistent/run");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, "/nonexistent/run: not a run directory");
  const fs::path d = TestRunDir("bad");
  fs::create_directories(d / "telemetry");
  auto e = ReadRun(d);
  ASSERT_FALSE(e.ok());
  EXPECT_EQ(e.error().message, d.string() + ": no scenario.resolved.yaml (not a run directory of fast run)");
  { std::ofstream(d / "x.csv") << "tick,true_ns,sclk_ns,integ_ns,wall_ns,q0\n0,0,0,0,0,1.5\n1,2,3,4\n"; }
  auto t = ReadTelemetryCsv(d / "x.csv");
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.error().message, (d / "x.csv").string() + ":3: 4 cells, the header has 6");
  { std::ofstream(d / "y.csv") << "tick,true_ns,sclk_ns,integ_ns,wall_ns,q0\n0,0,0,0,0,abc\n"; }
  auto y = ReadTelemetryCsv(d / "y.csv");
  ASSERT_FALSE(y.ok());
  EXPECT_EQ(y.error().message, (d / "y.csv").string() + ":2: cell 6 is not a number");
  std::error_code ec;
  fs::remove_all(d, ec);
}

TEST(IscCsv, RoundTrip) {
  const std::vector<IscRecord> recs = {{1000, 0, 1, true, 6000}, {2000, 1, 0, false, -1}};
  const fs::path d = TestRunDir("isc");
  fs::create_directories(d);
  { std::ofstream(d / "a.csv") << IscCsv(recs); }
  auto r = ReadIscCsv(d / "a.csv");
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(*r, recs);
  EXPECT_EQ(IscCsv(recs), "sent_true_ns,from,to,delivered,deliver_true_ns\n1000,0,1,1,6000\n2000,1,0,0,-1\n");
  std::error_code ec;
  fs::remove_all(d, ec);
}

}  // namespace
}  // namespace fast::view

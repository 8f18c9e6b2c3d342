#include "fast/telemetry/telemetry.h"

#include <gtest/gtest.h>

#include <limits>

namespace fast::telemetry {
namespace {

spacecraft::Telemetry Table(std::int64_t wall_offset, double value) {
  spacecraft::Telemetry t;
  t.time_columns = {"tick", "true_ns", "sclk_ns", "integ_ns", "wall_ns"};
  t.columns = {"q0", "imu.rate_x_rad_s"};
  t.times = {0, 0, 5000000, 0, 100 + wall_offset, 10, 10000000, 15000000, 10000000, 200 + wall_offset};
  t.values = {1.0, 0.1, 0.9999999999999999, value};
  return t;
}

TEST(Sha256, KnownAnswers) {
  // FIPS 180-2 appendix B.1 and the empty message.
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  Sha256 h;
  h.Update("ab");
  h.Update("c");
  EXPECT_EQ(h.HexDigest(), Sha256Hex("abc"));
}

TEST(Csv, ExactTextWithRoundTripNumbers) {
  std::string csv;
  FormatCsv(Table(0, 1e-300), csv, nullptr);
  EXPECT_EQ(csv,
            "tick,true_ns,sclk_ns,integ_ns,wall_ns,q0,imu.rate_x_rad_s\n"
            "0,0,5000000,0,100,1,0.1\n"
            "10,10000000,15000000,10000000,200,0.9999999999999999,1e-300\n");
}

TEST(Csv, DigestLeavesOutTheWallClockColumnOnly) {
  auto digest = [](const spacecraft::Telemetry& t) {
    Sha256 h;
    std::string csv;
    FormatCsv(t, csv, &h);
    return h.HexDigest();
  };
  EXPECT_EQ(digest(Table(0, 0.5)), digest(Table(12345, 0.5)));
  EXPECT_NE(digest(Table(0, 0.5)), digest(Table(0, std::nextafter(0.5, 1.0))));
  EXPECT_EQ(digest(Table(0, 0.5)), Sha256Hex("tick,true_ns,sclk_ns,integ_ns,q0,imu.rate_x_rad_s\n"
                                             "0,0,5000000,0,1,0.1\n"
                                             "10,10000000,15000000,10000000,0.9999999999999999,0.5\n"));
}

TEST(Json, EscapesAndNumbers) {
  EXPECT_EQ(JsonString("a\"b\\c\nd\x01"), "\"a\\\"b\\\\c\\nd\\u0001\"");
  EXPECT_EQ(JsonNumber(0.1), "0.1");
  EXPECT_EQ(JsonNumber(std::numeric_limits<double>::quiet_NaN()), "null");
}

TEST(EventLog, OrderedByTimeThenSpacecraftThenInsertion) {
  EventLog log;
  log.Add({2000000, "robot2", "fault_start", "{\"device\": \"thr3\"}"});
  log.Add({1000000, "robot1", "dropout", "{}"});
  log.Add({2000000, "robot1", "fault_end", "{}"});
  log.Add({2000000, "robot1", "overrun", "{}"});
  EXPECT_EQ(log.Jsonl(),
            "{\"t_s\": 0.001, \"true_ns\": 1000000, \"spacecraft\": \"robot1\", \"kind\": \"dropout\", "
            "\"detail\": {}}\n"
            "{\"t_s\": 0.002, \"true_ns\": 2000000, \"spacecraft\": \"robot1\", \"kind\": \"fault_end\", "
            "\"detail\": {}}\n"
            "{\"t_s\": 0.002, \"true_ns\": 2000000, \"spacecraft\": \"robot1\", \"kind\": \"overrun\", "
            "\"detail\": {}}\n"
            "{\"t_s\": 0.002, \"true_ns\": 2000000, \"spacecraft\": \"robot2\", \"kind\": \"fault_start\", "
            "\"detail\": "
            "{\"device\": \"thr3\"}}\n");
}

TEST(WriteFile, NamesThePathOnFailure) {
  const auto s = WriteFile("/nonexistent-dir/x.csv", "x");
  EXPECT_EQ(s.message(), "/nonexistent-dir/x.csv: cannot open for writing: No such file or directory");
}

}  // namespace
}  // namespace fast::telemetry

#include "fast/telemetry/stream.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace fast::telemetry {
namespace {

namespace fs = std::filesystem;

// n rows of awkward doubles (shortest round trip needs 17 digits for some), a wall column in the middle.
spacecraft::Telemetry Rows(std::size_t n) {
  spacecraft::Telemetry t;
  t.time_columns = {"tick", "true_ns", "wall_ns", "integ_ns"};
  t.columns = {"a", "b", "c"};
  for (std::size_t r = 0; r < n; ++r) {
    const auto i = static_cast<std::int64_t>(r);
    t.times.insert(t.times.end(), {i, i * 1000000, 987654321 + i * 7, i * 1000000 + 3});
    t.values.insert(t.values.end(), {std::sin(static_cast<double>(r)), 1.0 / (1.0 + static_cast<double>(r)),
                                     -1e-300 * static_cast<double>(r)});
  }
  return t;
}

std::string Slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

fs::path Tmp(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("fast_stream_test_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d / name;
}

// Rows handed over in uneven pieces, through a queue far smaller than the rows: the file is
// FormatCsv's text byte for byte, and DigestCsvFile gives FormatCsv's digest.
TEST(CsvStream, WritesFormatCsvsTextInPiecesThroughABoundedQueue) {
  const spacecraft::Telemetry t = Rows(5000);
  const fs::path a = Tmp("a.csv"), b = Tmp("b.csv");
  TelemetryStream::Options o;
  o.max_queued_bytes = 4096;  // a few dozen rows
  auto s = TelemetryStream::OpenCsv({a, b}, {&t, &t}, o);
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_EQ(Slurp(a), "tick,true_ns,wall_ns,integ_ns,a,b,c\n");  // the header before any row
  std::size_t r = 0;
  for (std::size_t step = 1; r < t.rows(); step = step * 3 % 97 + 1) {
    const std::size_t to = std::min(t.rows(), r + step);
    ASSERT_TRUE((*s)->Append(0, t, r, to).ok());
    ASSERT_TRUE((*s)->Append(1, t, r, to).ok());
    r = to;
  }
  ASSERT_TRUE((*s)->Finish().ok());
  EXPECT_EQ((*s)->rows_written(0), 5000u);
  std::string want;
  Sha256 h;
  FormatCsv(t, want, &h);
  FormatCsv(t, want, nullptr);
  {
    std::string again;
    FormatCsv(t, again, &h);  // the digest of the two files in order
  }
  const std::string wanted_digest = h.HexDigest();
  EXPECT_EQ(Slurp(a) + Slurp(b), want);
  Sha256 d;
  ASSERT_TRUE(DigestCsvFile(a, d).ok());
  ASSERT_TRUE(DigestCsvFile(b, d).ok());
  EXPECT_EQ(d.HexDigest(), wanted_digest);
}

// The digest of a file whose first or last column is the wall clock's, and the refusals.
TEST(CsvStream, DigestOfAFileLeavesOutTheWallColumnWhereverItIs) {
  const fs::path f = Tmp("w.csv");
  std::ofstream(f) << "wall_ns,x,y\n5,1,2\n6,3,4\n";
  Sha256 d;
  ASSERT_TRUE(DigestCsvFile(f, d).ok());
  EXPECT_EQ(d.HexDigest(), Sha256Hex("x,y\n1,2\n3,4\n"));
  std::ofstream(f) << "x,wall_ns\n1,5\n";
  Sha256 e;
  ASSERT_TRUE(DigestCsvFile(f, e).ok());
  EXPECT_EQ(e.HexDigest(), Sha256Hex("x\n1\n"));
  std::ofstream(f) << "x,y\n1,2\n3";
  Sha256 g;
  EXPECT_EQ(DigestCsvFile(f, g).message(), f.string() + ":3: the last line is not whole");
  std::ofstream(f) << "x,y\n1,2,3\n";
  Sha256 k;
  EXPECT_EQ(DigestCsvFile(f, k).message(), f.string() + ":2: 3 cells, the header has 2");
}

// A write that fails (a full device) is the stream's error from then on; Append says so.
TEST(CsvStream, AWriteErrorIsReported) {
  const spacecraft::Telemetry t = Rows(10);
  auto s = TelemetryStream::OpenCsv({"/dev/full"}, {&t});
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.error().message, "/dev/full: write failed: No space left on device");
  auto n = TelemetryStream::OpenCsv({"/nonexistent-dir/x.csv"}, {&t});
  ASSERT_FALSE(n.ok());
  EXPECT_EQ(n.error().message, "/nonexistent-dir/x.csv: cannot open for writing: No such file or directory");
}

}  // namespace
}  // namespace fast::telemetry

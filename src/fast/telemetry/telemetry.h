// Run outputs: telemetry CSV files, the telemetry digest, the event log and JSON text.
// Numbers are written in their shortest round-trip form, so a CSV holds every bit of the doubles
// and two runs with one scenario and seed give byte-identical files (wall-clock column aside).
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "fast/core/error.h"
#include "fast/spacecraft/spacecraft.h"

namespace fast::telemetry {

// SHA-256 (OpenSSL's implementation), incremental.
class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;
  void Update(std::string_view bytes);
  // The digest as 64 lowercase hex digits; the object is spent afterwards.
  std::string HexDigest();

 private:
  void* ctx_;
};
std::string Sha256Hex(std::string_view bytes);

// The name of the wall-clock column, left out of the digest.
inline constexpr std::string_view kWallColumn = "wall_ns";

// One CSV row per telemetry record: the time columns, then the value columns. Appends the text to
// `csv`, and the same text without the wall-clock column to `digest` (if given).
void FormatCsv(const spacecraft::Telemetry& t, std::string& csv, Sha256* digest);
// Writes `t` to `path` (the directory must exist) and feeds the digest.
core::Status WriteCsv(const std::filesystem::path& path, const spacecraft::Telemetry& t, Sha256* digest);

// A JSON string literal (quotes and escapes included).
std::string JsonString(std::string_view s);
// A JSON number: shortest round-trip form; NaN and infinities (not JSON) become null.
std::string JsonNumber(double v);

// events.jsonl: one JSON object per line, in order of true time then spacecraft then insertion.
struct Event {
  std::int64_t true_ns = 0;
  std::string spacecraft;  // empty: the formation
  std::string kind;        // fault_start, fault_end, dropout, overrun, missed_interrupt, peer_lost, ...
  std::string detail_json = "{}";  // a JSON object with the kind's fields
};
class EventLog {
 public:
  void Add(Event e);
  const std::vector<Event>& events() const { return events_; }
  // Sorted as documented above.
  std::string Jsonl() const;
  core::Status Write(const std::filesystem::path& path) const;

 private:
  std::vector<Event> events_;
};

// Writes text to a file, replacing it through a temporary file beside it (PATH.tmpPID) and a
// rename, so the file is the old one or the new one, whole; the error names the path and the reason.
core::Status WriteFile(const std::filesystem::path& path, std::string_view text);

}  // namespace fast::telemetry

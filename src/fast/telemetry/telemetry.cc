#include "fast/telemetry/telemetry.h"

#include <fmt/format.h>
#include <openssl/evp.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>

namespace fast::telemetry {

Sha256::Sha256() : ctx_(EVP_MD_CTX_new()) {
  FAST_CHECK(ctx_ && EVP_DigestInit_ex(static_cast<EVP_MD_CTX*>(ctx_), EVP_sha256(), nullptr) == 1,
             "OpenSSL SHA-256 init");
}
Sha256::~Sha256() {
  EVP_MD_CTX_free(static_cast<EVP_MD_CTX*>(ctx_));
}

void Sha256::Update(std::string_view bytes) {
  FAST_CHECK(EVP_DigestUpdate(static_cast<EVP_MD_CTX*>(ctx_), bytes.data(), bytes.size()) == 1,
             "SHA-256 update");
}

std::string Sha256::HexDigest() {
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  FAST_CHECK(EVP_DigestFinal_ex(static_cast<EVP_MD_CTX*>(ctx_), md, &n) == 1, "SHA-256 final");
  std::string hex;
  for (unsigned int i = 0; i < n; ++i) hex += fmt::format("{:02x}", md[i]);
  return hex;
}

std::string Sha256Hex(std::string_view bytes) {
  Sha256 h;
  h.Update(bytes);
  return h.HexDigest();
}

void FormatCsv(const spacecraft::Telemetry& t, std::string& csv, Sha256* digest) {
  const std::size_t nt = t.time_columns.size(), nv = t.columns.size();
  std::size_t wall = nt;
  for (std::size_t c = 0; c < nt; ++c)
    if (t.time_columns[c] == kWallColumn) wall = c;
  std::string line, dline;
  auto emit = [&](bool header, std::size_t r) {
    line.clear();
    dline.clear();
    for (std::size_t c = 0; c < nt + nv; ++c) {
      std::string cell;
      if (header) {
        cell = c < nt ? t.time_columns[c] : t.columns[c - nt];
      } else if (c < nt) {
        cell = fmt::format("{}", t.times[r * nt + c]);
      } else {
        cell = fmt::format("{}", t.values[r * nv + (c - nt)]);
      }
      if (c) line += ',';
      line += cell;
      if (c == wall) continue;
      if (!dline.empty()) dline += ',';
      dline += cell;
    }
    line += '\n';
    dline += '\n';
    csv += line;
    if (digest) digest->Update(dline);
  };
  emit(true, 0);
  for (std::size_t r = 0; r < t.rows(); ++r) emit(false, r);
}

core::Status WriteFile(const std::filesystem::path& path, std::string_view text) {
  // Through a temporary file beside it and a rename: a failed write (a full disk) leaves the old
  // file or none, never half of one.
  const std::filesystem::path tmp = path.string() + fmt::format(".tmp{}", ::getpid());
  std::error_code ec;
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f)
      return core::Error{fmt::format("{}: cannot open for writing: {}", path.string(), std::strerror(errno))};
    f.write(text.data(), static_cast<std::streamsize>(text.size()));
    f.close();
    if (!f) {
      const int err = errno;
      std::filesystem::remove(tmp, ec);
      return core::Error{fmt::format("{}: write failed: {}", path.string(), std::strerror(err))};
    }
  }
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::error_code rm;
    std::filesystem::remove(tmp, rm);
    return core::Error{
        fmt::format("{}: cannot rename {} to it: {}", path.string(), tmp.string(), ec.message())};
  }
  return {};
}

core::Status WriteCsv(const std::filesystem::path& path, const spacecraft::Telemetry& t, Sha256* digest) {
  std::string csv;
  FormatCsv(t, csv, digest);
  return WriteFile(path, csv);
}

std::string JsonString(std::string_view s) {
  std::string out = "\"";
  for (char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    switch (ch) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      case '\r':
        out += "\\r";
        break;
      default:
        if (c < 0x20) {
          out += fmt::format("\\u{:04x}", c);
        } else {
          out += ch;
        }
    }
  }
  return out + "\"";
}

std::string JsonNumber(double v) {
  if (!std::isfinite(v)) return "null";
  return fmt::format("{}", v);
}

void EventLog::Add(Event e) {
  events_.push_back(std::move(e));
}

std::string EventLog::Jsonl() const {
  std::vector<std::size_t> order(events_.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const Event &x = events_[a], &y = events_[b];
    if (x.true_ns != y.true_ns) return x.true_ns < y.true_ns;
    return x.spacecraft < y.spacecraft;
  });
  std::string out;
  for (std::size_t i : order) {
    const Event& e = events_[i];
    out += fmt::format("{{\"t_s\": {}, \"true_ns\": {}, \"spacecraft\": {}, \"kind\": {}, \"detail\": {}}}\n",
                       JsonNumber(static_cast<double>(e.true_ns) / 1e9), e.true_ns, JsonString(e.spacecraft),
                       JsonString(e.kind), e.detail_json);
  }
  return out;
}

core::Status EventLog::Write(const std::filesystem::path& path) const {
  return WriteFile(path, Jsonl());
}

}  // namespace fast::telemetry

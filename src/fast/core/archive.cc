#include "fast/core/archive.h"

#include <fmt/format.h>

#include <algorithm>

namespace fast::core {

void StateWriter::Tag(std::string_view code4, std::string_view name) {
  char code[4] = {' ', ' ', ' ', ' '};
  std::memcpy(code, code4.data(), std::min<std::size_t>(4, code4.size()));
  PutBytes(code, 4);
  PutString(name);
}

void StateReader::GetBytes(void* p, std::size_t n) {
  // memset and memcpy want a valid pointer even for 0 bytes: an empty vector's data() may be null.
  if (n == 0) return;
  if (!ok_) {
    std::memset(p, 0, n);
    return;
  }
  if (n > remaining()) {
    std::memset(p, 0, n);
    Fail(fmt::format("truncated: {} bytes needed at byte {}, {} left", n, at_, remaining()));
    return;
  }
  std::memcpy(p, bytes_.data() + at_, n);
  at_ += n;
}

std::size_t StateReader::Length(std::size_t element_size) {
  const std::size_t start = at_;
  const auto n = Get<std::uint64_t>();
  if (!ok_) return 0;
  if (element_size > 0 && n > remaining() / element_size) {
    Fail(fmt::format("a length of {} at byte {} runs past the end ({} bytes left)", n, start, remaining()));
    return 0;
  }
  return static_cast<std::size_t>(n);
}

std::string StateReader::GetString() {
  const auto n = Length(1);
  std::string s(n, '\0');
  GetBytes(s.data(), n);
  return s;
}

bool StateReader::Expect(std::string_view code4, std::string_view name) {
  if (!ok_) return false;
  const std::size_t start = at_;
  char code[4];
  GetBytes(code, 4);
  const std::string got_name = GetString();
  if (!ok_) return false;
  char want[4] = {' ', ' ', ' ', ' '};
  std::memcpy(want, code4.data(), std::min<std::size_t>(4, code4.size()));
  if (std::memcmp(code, want, 4) != 0 || got_name != name) {
    Fail(fmt::format("at byte {}: found part '{}' {}, expected '{}' {}", start, std::string_view(code, 4),
                     got_name, std::string_view(want, 4), name));
    return false;
  }
  return true;
}

void StateReader::Fail(std::string why) {
  if (!ok_) return;
  ok_ = false;
  error_ = std::move(why);
}

}  // namespace fast::core

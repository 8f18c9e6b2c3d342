// Error values for user input, files and I/O, and an always-on check for broken invariants.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

namespace fast::core {

// An error that names what is wrong (the body, joint, key or file:line it concerns). `message` is
// the text for a person; the other fields carry what it names as data, for a caller to read. A
// caller never searches the message for them (messages are reworded freely; the fields are not).
// Aggregate: Error{"text"} and Error{"text", "key"} build one.
struct Error {
  std::string message;
  // The key path of the rejected parameter, relative to the parameters the failing function was
  // given: member or mapping key names joined by '.', sequence items as [i] (0-based, in the order
  // given), e.g. "drift_ppm", "gyro.noise.arw_deg_per_rth", "bodies[3].joint.parent_node". Empty
  // when the error is not about one parameter. A caller that passed those parameters under a key of
  // its own prefixes that key (JoinKey), so at each layer the path is relative to that layer's input.
  std::string key = {};
  // Where in a file the error is: 1-based line and column, 0 when unknown; file empty when unknown
  // or not about a file.
  std::string file = {};
  int line = 0;
  int column = 0;
  // An error that is a list of errors (a load with many diagnostics): one Error per item, in
  // order, each with its own fields (all of them, even where `message` shortens the list); the
  // outer `message` is then the whole list as text, one item per line.
  std::vector<Error> details = {};
};

// "parent.child", "parent[2]" for a child "[2]", or either one when the other is empty.
inline std::string JoinKey(std::string_view parent, std::string_view child) {
  if (parent.empty()) return std::string(child);
  if (child.empty()) return std::string(parent);
  std::string s(parent);
  if (child.front() != '[') s += '.';
  s += child;
  return s;
}

// A value or an Error. Minimal stand-in for std::expected (C++23), which C++20 lacks.
template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::move(value)) {}      // NOLINT(google-explicit-constructor)
  Result(Error error) : v_(std::move(error)) {}  // NOLINT(google-explicit-constructor)

  bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }
  T& value() & { return std::get<0>(v_); }
  const T& value() const& { return std::get<0>(v_); }
  T&& value() && { return std::get<0>(std::move(v_)); }
  T* operator->() { return &std::get<0>(v_); }
  const T* operator->() const { return &std::get<0>(v_); }
  T& operator*() & { return std::get<0>(v_); }
  T&& operator*() && { return std::get<0>(std::move(v_)); }
  const Error& error() const { return std::get<1>(v_); }

 private:
  std::variant<T, Error> v_;
};

// Success or an Error.
class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(Error error) : error_(std::move(error)), ok_(false) {}  // NOLINT(google-explicit-constructor)
  bool ok() const { return ok_; }
  explicit operator bool() const { return ok_; }
  const Error& error() const { return error_; }
  const std::string& message() const { return error_.message; }

 private:
  Error error_;
  bool ok_ = true;
};

[[noreturn]] void CheckFailed(const char* expr, const char* file, int line, const char* msg);

}  // namespace fast::core

// Always-on invariant check (not for user input: that gets an Error).
#define FAST_CHECK(cond, msg)                                               \
  do {                                                                      \
    if (!(cond)) ::fast::core::CheckFailed(#cond, __FILE__, __LINE__, msg); \
  } while (0)

// Error values for user input, files and I/O, and an always-on check for broken invariants.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string>
#include <utility>
#include <variant>

namespace fast::core {

// An error that names what is wrong (the body, joint, key or file:line it concerns).
struct Error {
  std::string message;
};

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

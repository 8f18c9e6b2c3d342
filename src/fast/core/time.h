// Simulated time as an integer count of nanoseconds (DESIGN.md section 2): the scheduler never
// accumulates double seconds.
#pragma once

#include <compare>
#include <cstdint>

namespace fast::core {

// A duration or an instant on a simulated timeline, in nanoseconds.
struct SimTime {
  std::int64_t ns = 0;

  static constexpr SimTime Nanoseconds(std::int64_t n) { return SimTime{n}; }
  static constexpr SimTime Microseconds(std::int64_t n) { return SimTime{n * 1000}; }
  static constexpr SimTime Milliseconds(std::int64_t n) { return SimTime{n * 1000000}; }
  static constexpr SimTime Seconds(std::int64_t n) { return SimTime{n * 1000000000}; }
  // Rounded to the nearest nanosecond; for user input and tests, not for accumulation.
  static constexpr SimTime FromSeconds(double s) {
    return SimTime{static_cast<std::int64_t>(s * 1e9 + (s >= 0 ? 0.5 : -0.5))};
  }
  constexpr double seconds() const { return static_cast<double>(ns) * 1e-9; }

  friend constexpr SimTime operator+(SimTime a, SimTime b) { return {a.ns + b.ns}; }
  friend constexpr SimTime operator-(SimTime a, SimTime b) { return {a.ns - b.ns}; }
  friend constexpr SimTime operator*(SimTime a, std::int64_t k) { return {a.ns * k}; }
  constexpr SimTime& operator+=(SimTime b) {
    ns += b.ns;
    return *this;
  }
  friend constexpr auto operator<=>(SimTime, SimTime) = default;
};

// The base tick of every spacecraft's clock and scheduler.
inline constexpr SimTime kTick = SimTime::Milliseconds(1);

}  // namespace fast::core

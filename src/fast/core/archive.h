// The byte form of a simulation's mutable state, for checkpoints and Monte Carlo clones.
//
// Every stateful part writes what changes while it runs (never its parameters: those come from the
// compiled model again when a run is resumed) with Save(StateWriter&) and reads it back, into an
// object built from the same model, with Load(StateReader&). Values are the host's own bytes (the
// checkpoint header records the byte order and refuses another). Parts open with a Tag, so a
// checkpoint read by a build whose parts differ fails where they first differ, naming the part,
// rather than loading shifted bytes.
//
// The reader never throws and never reads past its end: the first failure (truncation, a tag that
// differs, a length out of bounds) is kept, every later Get returns a zero value, and ok()/error()
// say what went wrong and at which byte.
#pragma once

#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace fast::core {

class StateWriter {
 public:
  template <typename T>
  requires std::is_trivially_copyable_v<T>
  void Put(const T& v) { PutBytes(&v, sizeof v); }
  void PutBytes(const void* p, std::size_t n) {
    const auto* b = static_cast<const std::uint8_t*>(p);
    bytes_.insert(bytes_.end(), b, b + n);
  }
  // A length (u64) then the elements.
  template <typename T>
  requires std::is_trivially_copyable_v<T>
  void PutVector(const std::vector<T>& v) { PutSpan(std::span<const T>(v)); }
  template <typename T>
  requires std::is_trivially_copyable_v<T>
  void PutSpan(std::span<const T> v) {
    Put<std::uint64_t>(v.size());
    PutBytes(v.data(), v.size_bytes());
  }
  // Doubles of a fixed-size matrix or vector (Eigen's data()), without a length.
  void PutDoubles(const double* p, std::size_t n) { PutBytes(p, n * sizeof(double)); }
  void PutString(std::string_view s) {
    Put<std::uint64_t>(s.size());
    PutBytes(s.data(), s.size());
  }
  // Opens a part: a four-character code and the part's name (checked by StateReader::Expect).
  void Tag(std::string_view code4, std::string_view name);

  const std::vector<std::uint8_t>& bytes() const { return bytes_; }
  std::vector<std::uint8_t>& bytes() { return bytes_; }
  std::size_t size() const { return bytes_.size(); }
  void Clear() { bytes_.clear(); }

 private:
  std::vector<std::uint8_t> bytes_;
};

class StateReader {
 public:
  explicit StateReader(std::span<const std::uint8_t> bytes) : bytes_(bytes) {}

  template <typename T>
  requires std::is_trivially_copyable_v<T> T Get() {
    T v{};
    GetBytes(&v, sizeof v);
    return v;
  }
  template <typename T>
  requires std::is_trivially_copyable_v<T>
  void Get(T& v) { v = Get<T>(); }
  void GetBytes(void* p, std::size_t n);
  template <typename T>
  requires std::is_trivially_copyable_v<T>
  void GetVector(std::vector<T>& v) {
    const auto n = Length(sizeof(T));
    v.resize(n);
    GetBytes(v.data(), n * sizeof(T));
  }
  // Reads a vector that must have exactly `n` elements (a size fixed by the model).
  template <typename T>
  requires std::is_trivially_copyable_v<T>
  void GetSpan(std::span<T> out, std::string_view what) {
    const auto n = Length(sizeof(T));
    if (ok_ && n != out.size()) {
      Fail(std::string(what) + ": " + std::to_string(n) + " elements where the model has " +
           std::to_string(out.size()));
      return;
    }
    GetBytes(out.data(), out.size_bytes());
  }
  void GetDoubles(double* p, std::size_t n) { GetBytes(p, n * sizeof(double)); }
  std::string GetString();
  // Reads a Tag and fails unless it is (code4, name).
  bool Expect(std::string_view code4, std::string_view name);

  // Marks the reader failed (a part found its state inconsistent with the model).
  void Fail(std::string why);
  bool ok() const { return ok_; }
  const std::string& error() const { return error_; }
  std::size_t offset() const { return at_; }
  std::size_t remaining() const { return bytes_.size() - at_; }

 private:
  // A u64 element count, refused when its elements could not fit in what is left.
  std::size_t Length(std::size_t element_size);

  std::span<const std::uint8_t> bytes_;
  std::size_t at_ = 0;
  bool ok_ = true;
  std::string error_;
};

}  // namespace fast::core

// Field-by-field little-endian marshaling of plain data, independent of host byte order and padding.
//
// A plain-data type opts in with a member `template <class V> void Fields(V& v) { v(a, b, c); }`
// listing its fields in wire order. Supported field types: integers, bool, float, double, enums,
// std::array, std::string and std::vector of supported types, and nested types with Fields().
// Decoding never trusts a length on the wire: counts are bounded by the bytes that remain.
#pragma once

#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace fast::hydra {

namespace detail {
template <typename T>
struct IsStdArray : std::false_type {};
template <typename T, std::size_t N>
struct IsStdArray<std::array<T, N>> : std::true_type {};
template <typename T>
struct IsStdVector : std::false_type {};
template <typename T, typename A>
struct IsStdVector<std::vector<T, A>> : std::true_type {};
}  // namespace detail

// Appends fields to a byte vector.
class Encoder {
 public:
  explicit Encoder(std::vector<std::byte>& out) : out_(out) {}

  template <typename... Ts>
  void operator()(const Ts&... fields) {
    (Put(fields), ...);
  }

  template <typename T>
  void Put(const T& v) {
    if constexpr (std::is_same_v<T, bool>) {
      PutUnsigned<std::uint8_t>(v ? 1 : 0);
    } else if constexpr (std::is_enum_v<T>) {
      Put(static_cast<std::underlying_type_t<T>>(v));
    } else if constexpr (std::is_floating_point_v<T>) {
      static_assert(sizeof(T) == 4 || sizeof(T) == 8, "float and double only");
      if constexpr (sizeof(T) == 4) {
        PutUnsigned(std::bit_cast<std::uint32_t>(v));
      } else {
        PutUnsigned(std::bit_cast<std::uint64_t>(v));
      }
    } else if constexpr (std::is_integral_v<T>) {
      PutUnsigned(static_cast<std::make_unsigned_t<T>>(v));
    } else if constexpr (detail::IsStdArray<T>::value) {
      for (const auto& e : v) {
        Put(e);
      }
    } else if constexpr (std::is_same_v<T, std::string>) {
      PutUnsigned(static_cast<std::uint32_t>(v.size()));
      const auto* p = reinterpret_cast<const std::byte*>(v.data());
      out_.insert(out_.end(), p, p + v.size());
    } else if constexpr (detail::IsStdVector<T>::value) {
      PutUnsigned(static_cast<std::uint32_t>(v.size()));
      for (const auto& e : v) {
        Put(e);
      }
    } else {
      // Fields() only reads through this visitor, so the const_cast never writes.
      const_cast<T&>(v).Fields(*this);
    }
  }

  void PutBytes(std::span<const std::byte> bytes) { out_.insert(out_.end(), bytes.begin(), bytes.end()); }

  template <typename U>
  void PutUnsigned(U v) {
    static_assert(std::is_unsigned_v<U>);
    for (std::size_t i = 0; i < sizeof(U); ++i) {
      out_.push_back(static_cast<std::byte>((static_cast<std::uint64_t>(v) >> (8 * i)) & 0xFFu));
    }
  }

 private:
  std::vector<std::byte>& out_;
};

// Reads fields from a byte span. Any read past the end marks the decoder failed and yields zeros.
class Decoder {
 public:
  explicit Decoder(std::span<const std::byte> in) : in_(in) {}

  bool ok() const { return ok_; }
  std::size_t remaining() const { return in_.size() - pos_; }
  // True when every byte was consumed without an over-read.
  bool Done() const { return ok_ && pos_ == in_.size(); }

  template <typename... Ts>
  void operator()(Ts&... fields) {
    (Get(fields), ...);
  }

  template <typename T>
  void Get(T& v) {
    if constexpr (std::is_same_v<T, bool>) {
      std::uint8_t b = GetUnsigned<std::uint8_t>();
      if (b > 1) {
        ok_ = false;
      }
      v = b == 1;
    } else if constexpr (std::is_enum_v<T>) {
      std::underlying_type_t<T> u{};
      Get(u);
      v = static_cast<T>(u);
    } else if constexpr (std::is_floating_point_v<T>) {
      if constexpr (sizeof(T) == 4) {
        v = std::bit_cast<float>(GetUnsigned<std::uint32_t>());
      } else {
        v = std::bit_cast<double>(GetUnsigned<std::uint64_t>());
      }
    } else if constexpr (std::is_integral_v<T>) {
      v = static_cast<T>(GetUnsigned<std::make_unsigned_t<T>>());
    } else if constexpr (detail::IsStdArray<T>::value) {
      for (auto& e : v) {
        Get(e);
      }
    } else if constexpr (std::is_same_v<T, std::string>) {
      const std::uint32_t n = GetUnsigned<std::uint32_t>();
      if (!ok_ || n > remaining()) {
        ok_ = false;
        v.clear();
        return;
      }
      v.assign(reinterpret_cast<const char*>(in_.data() + pos_), n);
      pos_ += n;
    } else if constexpr (detail::IsStdVector<T>::value) {
      const std::uint32_t n = GetUnsigned<std::uint32_t>();
      // Every element takes at least one byte, so a count above the remaining bytes is a lie.
      if (!ok_ || n > remaining()) {
        ok_ = false;
        v.clear();
        return;
      }
      v.resize(n);
      for (auto& e : v) {
        Get(e);
      }
    } else {
      v.Fields(*this);
    }
  }

  template <typename U>
  U GetUnsigned() {
    static_assert(std::is_unsigned_v<U>);
    if (!ok_ || remaining() < sizeof(U)) {
      ok_ = false;
      pos_ = in_.size();
      return 0;
    }
    std::uint64_t v = 0;
    for (std::size_t i = 0; i < sizeof(U); ++i) {
      v |= static_cast<std::uint64_t>(static_cast<std::uint8_t>(in_[pos_ + i])) << (8 * i);
    }
    pos_ += sizeof(U);
    return static_cast<U>(v);
  }

 private:
  std::span<const std::byte> in_;
  std::size_t pos_ = 0;
  bool ok_ = true;
};

}  // namespace fast::hydra

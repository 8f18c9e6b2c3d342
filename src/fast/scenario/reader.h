// The strict YAML reader of scenario and vehicle files.
//
// Every value is read through a View: a read-only handle on one node of a loaded file that knows
// the file, the line and column, and the key path ("bodies[2].joint.type") of that node. Typed
// getters report a mismatch as
//   FILE:LINE:COL: key 'a.b.c': expected a number, got 'ten'
// and return nothing; the caller carries on, so one load reports every error of a file (sorted by
// file position, at most kMaxDiagnostics). Mappings are strict: every key a reader asks for,
// present or not, is an allowed key of that mapping, and when the load finishes any other key is an
// error naming it, with a suggestion when an allowed key is within edit distance 2:
//   FILE:LINE:COL: key 'bodies[0].mas': unknown key (did you mean 'mass_kg'?)
// Nothing here throws out of the layer: yaml-cpp's exceptions become diagnostics.
//
// Units are SI unless the key says otherwise: a key ending in _deg, _ms, _us, _ppm, _hz, ... holds
// that unit, and the reader of that key converts it.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "fast/core/error.h"
#include "fast/core/time.h"
#include "fast/devices/device.h"
#include "fast/math/rotation.h"

namespace fast::scenario {

using math::Mat3;
using math::Vec3;
using math::Vec4;

// One error of a load.
struct Diagnostic {
  std::string file;
  int line = 0, column = 0;  // 1-based; 0 when unknown
  std::string key;           // key path, may be empty
  std::string message;
  // "FILE:LINE:COL: key 'a.b': message" (parts that are unknown are left out).
  std::string ToString() const;
  // The same as data: an Error with this message, key, file, line and column.
  core::Error ToError() const;
};

inline constexpr int kMaxDiagnostics = 20;

namespace detail {
struct Context;
struct ViewData;
struct Access;
}  // namespace detail

// Levenshtein distance (for "did you mean").
int EditDistance(std::string_view a, std::string_view b);
// The closest candidate within distance 2 (ties: the first); else one that is the word plus a
// unit suffix ("mass" -> "mass_kg"); else "".
std::string Suggest(std::string_view word, std::span<const std::string> candidates);

// A read-only view of one YAML node. Cheap to copy. A view of an absent key is !present(); every
// getter on it returns nothing without an error (so `v.Require("k").Number()` reports once).
class View {
 public:
  View() = default;

  bool present() const;
  bool is_null() const;
  bool is_map() const;
  bool is_sequence() const;
  bool is_scalar() const;
  // Key path of this node ("devices[3].noise"), and "FILE:LINE:COL" of it.
  std::string path() const;
  std::string location() const;
  // The raw text of a scalar ("" otherwise).
  std::string text() const;

  // ---- Mappings. Asking for a key (Has, Get, Require) makes it an allowed key of this mapping.
  bool Has(std::string_view key) const;
  View Get(std::string_view key) const;
  // As Get, and reports "missing required key" (at the mapping) when absent.
  View Require(std::string_view key) const;
  // Every key of the mapping, in file order; all of them become allowed (for free-form maps).
  std::vector<std::string> Keys() const;
  // Reports an error unless exactly one of the keys is present; returns its index (or -1).
  int OneOf(std::initializer_list<std::string_view> keys, bool required) const;
  // True for a mapping; reports "expected a mapping, got ..." when present and not one.
  bool CheckMap() const;
  // A mapping whose keys are not checked (free-form trees).
  void AllowAnyKeys() const;
  // Sequences: the items (reports an error if present and not a sequence).
  std::vector<View> Items() const;
  // The node at a key path relative to this one, in core::Error's key convention ("gyro.noise.x",
  // "steps[1].at_s"), walked key by key (Get) and item by item; where the path leaves the file
  // (an absent key or item, a step into a scalar), the nearest present node on the way, this one
  // at worst. Where a lower layer's Error::key (mapped onto this file's keys) belongs.
  View Find(std::string_view path) const;

  // ---- Scalars and small arrays. Each reports "expected ..., got ..." on a mismatch.
  std::optional<double> Number() const;  // finite
  std::optional<std::int64_t> Integer(std::int64_t lo, std::int64_t hi) const;
  std::optional<std::uint64_t> Unsigned64() const;
  std::optional<bool> Bool() const;  // true or false only
  std::optional<std::string> String() const;
  std::optional<Vec3> Vector3() const;
  std::optional<Eigen::VectorXd> Vector(int n) const;  // n < 0: any length
  // [w, x, y, z], normalised (refused when |q| is not within 1e-3 of 1).
  std::optional<Vec4> Quaternion() const;
  // 3x3 as [[..],[..],[..]] or a diagonal [a, b, c].
  std::optional<Mat3> Matrix3() const;
  // rows x cols as a list of rows (-1: any), or for a square matrix a diagonal list when allowed.
  std::optional<Eigen::MatrixXd> Matrix(int rows, int cols, bool allow_diagonal = false) const;
  // One of the names; reports "expected one of a, b or c, got 'x' (did you mean 'y'?)".
  std::optional<int> Enum(std::span<const std::string> names) const;
  // A number of `unit_ns` nanoseconds (1e9 for seconds), as integer nanoseconds.
  std::optional<core::SimTime> Duration(double unit_ns) const;

  // ---- Keyed reads into a value: an absent key leaves `out` as it is; a bad value is reported
  // and leaves it too. Return true when the key was present and good.
  bool Read(std::string_view key, double& out) const;
  bool Read(std::string_view key, int& out, int lo, int hi) const;
  bool Read(std::string_view key, std::uint32_t& out, std::uint32_t lo, std::uint32_t hi) const;
  bool Read(std::string_view key, std::uint64_t& out) const;
  bool Read(std::string_view key, bool& out) const;
  bool Read(std::string_view key, std::string& out) const;
  bool Read(std::string_view key, Vec3& out) const;
  bool Read(std::string_view key, Mat3& out) const;
  bool ReadQuaternion(std::string_view key, Vec4& out) const;
  // A duration whose unit is the key's suffix: _s, _ms, _us or _ns.
  bool ReadDuration(std::string_view key, core::SimTime& out) const;
  // A rate of the 1 ms tick: `<prefix>_hz` (1000 / hz must be a whole number of ticks) or
  // `<prefix>_divider` (ticks), not both; and `<prefix>_phase` (ticks, in [0, divider)) when
  // with_phase.
  bool ReadRate(std::string_view prefix, devices::Rate& out, bool with_phase = true) const;

  // Reports an error at this node (or, when absent, at the mapping that lacks it).
  void Error(const std::string& message) const;
  // Reports an error about a key of this mapping (at the key when present).
  void ErrorAt(std::string_view key, const std::string& message) const;

 private:
  friend struct detail::Access;
  explicit View(std::shared_ptr<const detail::ViewData> d) : d_(std::move(d)) {}
  std::shared_ptr<const detail::ViewData> d_;
};

// A loaded file: its root view and the diagnostics of reading it.
class Document {
 public:
  // Loads and parses a file; a missing file or a YAML syntax error is the returned Error
  // ("FILE:LINE:COL: syntax error: ..."), with its file, line and column as data and as its only
  // detail (the shape of Finish's Error).
  static core::Result<Document> Load(const std::string& path);
  // The same for text (tests); `name` stands for the file in messages.
  static core::Result<Document> Parse(const std::string& text, const std::string& name);

  const std::string& file() const;
  View root() const;
  // Adds an error not tied to a node of this file (e.g. from another file).
  void AddDiagnostic(Diagnostic d) const;
  // Errors so far (unknown keys are checked only by Finish).
  bool ok() const;
  int error_count() const;
  // Checks every mapping read for unknown keys and returns all diagnostics as one Error, or OK:
  // its message is their ToString(), one per line, sorted by position (at most kMaxDiagnostics,
  // then "... and N more errors"); its details are every one of them as an Error (ToError), in the
  // same order. Call once, when reading is done.
  core::Status Finish() const;
  std::vector<Diagnostic> diagnostics() const;

 private:
  friend struct detail::Access;
  std::shared_ptr<detail::Context> ctx_;
  std::shared_ptr<const detail::ViewData> root_;
};

// A free-form YAML tree (flight-software parameters): kept as written, with its position.
struct Tree {
  enum class Kind { kNull, kScalar, kSequence, kMap };
  Kind kind = Kind::kNull;
  std::string scalar;                             // kScalar: the text as written
  bool quoted = false;                            // kScalar: was quoted (a string, not a number)
  std::vector<Tree> items;                        // kSequence
  std::vector<std::pair<std::string, Tree>> map;  // kMap, in file order
  std::string file;                               // where it was written (not compared)
  int line = 0, column = 0;
  bool operator==(const Tree& o) const;
  const Tree* Find(std::string_view key) const;  // kMap: the value of a key, or nullptr
};
// Reads any node into a Tree (its mapping keys are not checked).
Tree ToTree(const View& v);

}  // namespace fast::scenario

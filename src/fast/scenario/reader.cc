#include "fast/scenario/reader.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "fast/scenario/internal.h"

namespace fast::scenario {

using detail::Access;
using detail::Context;
using detail::Layer;
using detail::MapKeys;
using detail::ViewData;

std::string Diagnostic::ToString() const {
  std::string s;
  if (!file.empty()) {
    s += file;
    if (line > 0) s += fmt::format(":{}:{}", line, column);
    s += ": ";
  }
  if (!key.empty()) s += fmt::format("key '{}': ", key);
  return s + message;
}

core::Error Diagnostic::ToError() const {
  return core::Error{message, key, file, line, column};
}

int EditDistance(std::string_view a, std::string_view b) {
  std::vector<int> prev(b.size() + 1), cur(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) prev[j] = static_cast<int>(j);
  for (size_t i = 1; i <= a.size(); ++i) {
    cur[0] = static_cast<int>(i);
    for (size_t j = 1; j <= b.size(); ++j) {
      const int sub = prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1);
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, sub});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

std::string Suggest(std::string_view word, std::span<const std::string> candidates) {
  std::string best;
  int best_d = 3;
  for (const auto& c : candidates) {
    const int d = EditDistance(word, c);
    if (d < best_d) {
      best_d = d;
      best = c;
    }
  }
  if (best.empty() && !word.empty()) {
    // A key written without its unit suffix ("mass" for "mass_kg").
    const std::string prefix = std::string(word) + "_";
    for (const auto& c : candidates) {
      if (c.rfind(prefix, 0) == 0) return c;
    }
  }
  return best;
}

namespace detail {

std::vector<KeyStep> SplitKey(std::string_view path) {
  std::vector<KeyStep> steps;
  size_t i = 0;
  while (i < path.size()) {
    if (path[i] == '[') {
      const size_t close = path.find(']', i);
      if (close == std::string_view::npos || close == i + 1) break;
      int index = 0;
      for (size_t k = i + 1; k < close; ++k) {
        const char c = path[k];
        if (c < '0' || c > '9' || index > 100000000) return steps;
        index = index * 10 + (c - '0');
      }
      steps.push_back(KeyStep{"", index});
      i = close + 1;
      if (i < path.size() && path[i] == '.') ++i;
    } else {
      const size_t end = std::min(path.find_first_of(".[", i), path.size());
      steps.push_back(KeyStep{std::string(path.substr(i, end - i)), -1});
      i = end < path.size() && path[end] == '.' ? end + 1 : end;
    }
  }
  return steps;
}

namespace {
// Position of a node: its own mark, 1-based.
void SetMark(Layer& l, const YAML::Node& n) {
  const YAML::Mark m = n.Mark();
  if (m.line >= 0) {
    l.line = m.line + 1;
    l.column = m.column + 1;
  }
}

std::string Join(const std::vector<std::string>& v) {
  std::string s;
  for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + v[i];
  return s;
}
}  // namespace

void Context::Add(Diagnostic d) {
  if (std::find(file_order.begin(), file_order.end(), d.file) == file_order.end()) {
    file_order.push_back(d.file);
  }
  diags.push_back(std::move(d));
}

void Context::Report(const Layer& at, const std::string& key, const std::string& message) {
  Add(Diagnostic{at.file ? *at.file : std::string(), at.line, at.column, key, message});
}

std::shared_ptr<MapKeys> Context::Intern(const std::vector<Layer>& layers) {
  std::string id;
  for (const Layer& l : layers) id += (l.file ? *l.file : "") + '\x1f' + l.path + '\x1e';
  auto& slot = maps[id];
  if (!slot) {
    slot = std::make_shared<MapKeys>();
    slot->layers = layers;
  }
  return slot;
}

void Context::CheckUnknownKeys() {
  for (auto& [id, mk] : maps) {
    for (const Layer& l : mk->layers) {
      if (!l.node.IsMap()) continue;
      std::vector<std::string> seen;
      for (auto it = l.node.begin(); it != l.node.end(); ++it) {
        Layer at = l;
        SetMark(at, it->first);
        const std::string key = it->first.IsScalar() ? it->first.Scalar() : std::string("?");
        const std::string path = l.path.empty() ? key : l.path + "." + key;
        if (std::find(seen.begin(), seen.end(), key) != seen.end()) {
          Report(at, path, "duplicate key");
          continue;
        }
        seen.push_back(key);
        if (mk->any) continue;  // free-form: any key, but still once
        if (std::find(mk->asked.begin(), mk->asked.end(), key) != mk->asked.end()) continue;
        const std::string s = Suggest(key, mk->asked);
        if (!s.empty()) {
          Report(at, path, fmt::format("unknown key (did you mean '{}'?)", s));
        } else if (!mk->asked.empty()) {
          Report(at, path, fmt::format("unknown key (expected one of: {})", Join(mk->asked)));
        } else {
          Report(at, path, "unknown key (this mapping takes no keys)");
        }
      }
    }
  }
}

std::vector<Diagnostic> Context::Sorted() const {
  std::vector<Diagnostic> d = diags;
  auto order = [&](const std::string& f) {
    return std::find(file_order.begin(), file_order.end(), f) - file_order.begin();
  };
  std::stable_sort(d.begin(), d.end(), [&](const Diagnostic& a, const Diagnostic& b) {
    const auto fa = order(a.file), fb = order(b.file);
    if (fa != fb) return fa < fb;
    if (a.line != b.line) return a.line < b.line;
    return a.column < b.column;
  });
  // Drop exact repeats (a value read twice).
  d.erase(std::unique(d.begin(), d.end(),
                      [](const Diagnostic& a, const Diagnostic& b) {
                        return a.file == b.file && a.line == b.line && a.column == b.column &&
                               a.key == b.key && a.message == b.message;
                      }),
          d.end());
  return d;
}

namespace {
std::shared_ptr<const ViewData> MakeData(std::shared_ptr<Context> ctx, std::vector<Layer> layers, Layer at) {
  auto d = std::make_shared<ViewData>();
  d->ctx = std::move(ctx);
  d->layers = std::move(layers);
  d->at = std::move(at);
  if (!d->layers.empty() && d->layers.back().node.IsMap()) d->keys = d->ctx->Intern(d->layers);
  return d;
}
}  // namespace

View Access::Overlay(const View& base, const View& top, const Document& doc) {
  const ViewData* b = base.d_.get();
  const ViewData* t = top.d_.get();
  std::vector<Layer> layers;
  if (b) layers = b->layers;
  if (t && !t->layers.empty()) {
    if (!t->layers.back().node.IsMap() || layers.empty() || !layers.back().node.IsMap()) layers.clear();
    layers.insert(layers.end(), t->layers.begin(), t->layers.end());
  }
  Layer at = t && !t->layers.empty() ? t->layers.back() : (b ? b->at : Layer{});
  return View(MakeData(doc.ctx_, std::move(layers), at));
}

View Access::Rebind(const View& v, const Document& doc) {
  if (!v.d_) return View(MakeData(doc.ctx_, {}, Layer{}));
  return View(MakeData(doc.ctx_, v.d_->layers, v.d_->at));
}

void EmitNode(YAML::Emitter& out, const YAML::Node& n) {
  out << n;
}

YAML::Node Merged(const View& v) {
  const ViewData* d = Access::Data(v);
  if (!d || d->layers.empty()) return YAML::Node();
  if (!d->layers.back().node.IsMap()) return YAML::Clone(d->layers.back().node);
  YAML::Node out(YAML::NodeType::Map);
  std::vector<std::string> order;
  for (const Layer& l : d->layers) {
    for (auto it = l.node.begin(); it != l.node.end(); ++it) {
      const std::string k = it->first.Scalar();
      if (std::find(order.begin(), order.end(), k) == order.end()) order.push_back(k);
    }
  }
  for (const std::string& k : order) out[k] = Merged(v.Get(k));
  return out;
}

void EmitTree(YAML::Emitter& out, const Tree& t) {
  switch (t.kind) {
    case Tree::Kind::kNull:
      out << YAML::Null;
      break;
    case Tree::Kind::kScalar:
      if (t.quoted) {
        out << YAML::DoubleQuoted << t.scalar;
      } else {
        out << t.scalar;
      }
      break;
    case Tree::Kind::kSequence:
      out << YAML::BeginSeq;
      for (const Tree& i : t.items) EmitTree(out, i);
      out << YAML::EndSeq;
      break;
    case Tree::Kind::kMap:
      out << YAML::BeginMap;
      for (const auto& [k, v] : t.map) {
        out << YAML::Key << k << YAML::Value;
        EmitTree(out, v);
      }
      out << YAML::EndMap;
      break;
  }
}

}  // namespace detail

// ---- View ----

namespace {

const Layer kNoLayer{};

constexpr std::size_t kQuoteMax = 40;

std::string Describe(const YAML::Node& n) {
  switch (n.Type()) {
    case YAML::NodeType::Null:
      return "nothing (null)";
    case YAML::NodeType::Sequence:
      return "a sequence";
    case YAML::NodeType::Map:
      return "a mapping";
    case YAML::NodeType::Scalar: {
      // Quoted as far as a message line bears: a file that is not YAML of ours (vehicle:
      // /etc/passwd) is one long scalar, and its contents are not the message's to repeat.
      std::string v = n.Scalar();
      std::replace(v.begin(), v.end(), '\n', ' ');
      std::string more;
      if (v.size() > kQuoteMax) {
        more = fmt::format("... ({} characters)", v.size());
        v.resize(kQuoteMax);
      }
      return (n.Tag() == "!" ? fmt::format("the string '{}'", v) : fmt::format("'{}'", v)) + more;
    }
    default:
      return "nothing";
  }
}

bool Plain(const YAML::Node& n) {
  return n.IsScalar() && n.Tag() != "!";
}

// A finite double from a plain scalar (YAML 1.2 core schema forms, no inf/nan).
std::optional<double> ParseDouble(const std::string& s) {
  if (s.empty()) return std::nullopt;
  const char* b = s.c_str();
  char* e = nullptr;
  errno = 0;
  const double v = std::strtod(b, &e);
  if (e != b + s.size() || errno == ERANGE || !std::isfinite(v)) return std::nullopt;
  // strtod also takes hex floats, "inf" and "nan"; refuse anything that is not decimal.
  for (char c : s) {
    if (!(std::isdigit(static_cast<unsigned char>(c)) || c == '.' || c == '-' || c == '+' || c == 'e' ||
          c == 'E')) {
      return std::nullopt;
    }
  }
  return v;
}

std::optional<std::int64_t> ParseInt(const std::string& s) {
  if (s.empty()) return std::nullopt;
  const char* b = s.c_str();
  char* e = nullptr;
  errno = 0;
  const long long v = std::strtoll(b, &e, 10);
  if (e != b + s.size() || errno == ERANGE) return std::nullopt;
  return static_cast<std::int64_t>(v);
}

std::string KeySuffixError(std::string_view key) {
  return fmt::format("key '{}' has no unit suffix (_s, _ms, _us or _ns)", key);
}

}  // namespace

bool View::present() const {
  return d_ && !d_->layers.empty();
}
bool View::is_null() const {
  return present() && d_->top().node.IsNull();
}
bool View::is_map() const {
  return present() && d_->top().node.IsMap();
}
bool View::is_sequence() const {
  return present() && d_->top().node.IsSequence();
}
bool View::is_scalar() const {
  return present() && d_->top().node.IsScalar();
}
std::string View::path() const {
  return d_ ? d_->top().path : std::string();
}
std::string View::location() const {
  if (!d_) return "";
  const Layer& l = d_->top();
  return fmt::format("{}:{}:{}", l.file ? *l.file : "", l.line, l.column);
}
std::string View::text() const {
  return is_scalar() ? d_->top().node.Scalar() : std::string();
}

void View::Error(const std::string& message) const {
  if (!d_) return;
  d_->ctx->Report(d_->top(), d_->top().path, message);
}

void View::ErrorAt(std::string_view key, const std::string& message) const {
  Get(key).Error(message);
}

bool View::Has(std::string_view key) const {
  return Get(key).present();
}

View View::Get(std::string_view key) const {
  if (!d_) return View();
  const std::string k(key);
  const Layer& top = d_->top();
  const std::string child_path = top.path.empty() ? k : top.path + "." + k;
  if (d_->keys && std::find(d_->keys->asked.begin(), d_->keys->asked.end(), k) == d_->keys->asked.end()) {
    d_->keys->asked.push_back(k);
  }
  std::vector<Layer> found;
  for (const Layer& l : d_->layers) {
    if (!l.node.IsMap()) continue;
    for (auto it = l.node.begin(); it != l.node.end(); ++it) {
      if (!it->first.IsScalar() || it->first.Scalar() != k) continue;
      Layer c;
      c.node.reset(it->second);
      c.file = l.file;
      c.path = l.path.empty() ? k : l.path + "." + k;
      detail::SetMark(c, it->first);
      if (!it->second.IsNull()) detail::SetMark(c, it->second);
      found.push_back(std::move(c));
      break;
    }
  }
  // Mappings merge across layers; any other value of the topmost layer replaces those below.
  if (!found.empty() && !found.back().node.IsMap()) found.erase(found.begin(), found.end() - 1);
  if (!found.empty()) {
    size_t first = found.size() - 1;
    while (first > 0 && found[first - 1].node.IsMap()) --first;
    found.erase(found.begin(), found.begin() + static_cast<std::ptrdiff_t>(first));
  }
  Layer at = top;
  at.node.reset();
  at.path = child_path;
  return View(detail::MakeData(d_->ctx, std::move(found), std::move(at)));
}

View View::Require(std::string_view key) const {
  View v = Get(key);
  if (d_ && !v.present() && !d_->layers.empty()) {
    // Reported at the base layer: overrides need not repeat required keys.
    const Layer& base = d_->layers.front();
    d_->ctx->Report(base, v.path(), "missing required key");
  }
  return v;
}

std::vector<std::string> View::Keys() const {
  std::vector<std::string> keys;
  if (!present()) return keys;
  if (!is_map()) {
    Error(fmt::format("expected a mapping, got {}", Describe(d_->top().node)));
    return keys;
  }
  for (const Layer& l : d_->layers) {
    for (auto it = l.node.begin(); it != l.node.end(); ++it) {
      const std::string k = it->first.IsScalar() ? it->first.Scalar() : "?";
      if (std::find(keys.begin(), keys.end(), k) == keys.end()) keys.push_back(k);
    }
  }
  for (const auto& k : keys) {
    if (std::find(d_->keys->asked.begin(), d_->keys->asked.end(), k) == d_->keys->asked.end()) {
      d_->keys->asked.push_back(k);
    }
  }
  return keys;
}

int View::OneOf(std::initializer_list<std::string_view> keys, bool required) const {
  std::vector<std::string> names;
  for (auto k : keys) {
    names.emplace_back(k);
    Get(k);  // each is an allowed key
  }
  if (!present()) return -1;
  auto list = [&] {
    std::string s;
    for (size_t j = 0; j < names.size(); ++j) {
      s += (j == 0 ? "" : (j + 1 == names.size() ? " or " : ", ")) + ("'" + names[j] + "'");
    }
    return s;
  };
  // The topmost layer that gives any of them decides (an override may switch alternatives).
  for (auto l = d_->layers.rbegin(); l != d_->layers.rend(); ++l) {
    if (!l->node.IsMap()) continue;
    int found = -1, n = 0;
    for (size_t i = 0; i < names.size(); ++i) {
      for (auto it = l->node.begin(); it != l->node.end(); ++it) {
        if (it->first.IsScalar() && it->first.Scalar() == names[i]) {
          if (found < 0) found = static_cast<int>(i);
          ++n;
          break;
        }
      }
    }
    if (n > 1) {
      d_->ctx->Report(*l, l->path, fmt::format("give one of {}, not several", list()));
      return -1;
    }
    if (n == 1) return found;
  }
  if (required) Error(fmt::format("missing required key: one of {}", list()));
  return -1;
}

View View::Find(std::string_view path) const {
  View at = *this;
  for (const detail::KeyStep& s : detail::SplitKey(path)) {
    View next;
    if (s.index < 0) {
      if (!at.is_map()) break;
      next = at.Get(s.key);
    } else {
      if (!at.is_sequence()) break;
      const size_t n = at.d_->top().node.size();
      if (static_cast<size_t>(s.index) >= n) break;
      next = at.Items()[static_cast<size_t>(s.index)];
    }
    if (!next.present()) break;
    at = next;
  }
  return at;
}

bool View::CheckMap() const {
  if (!present()) return false;
  if (is_map()) return true;
  Error(fmt::format("expected a mapping, got {}", Describe(d_->top().node)));
  return false;
}

void View::AllowAnyKeys() const {
  if (d_ && d_->keys) d_->keys->any = true;
}

std::vector<View> View::Items() const {
  std::vector<View> items;
  if (!present()) return items;
  const Layer& l = d_->top();
  if (!l.node.IsSequence()) {
    Error(fmt::format("expected a sequence, got {}", Describe(l.node)));
    return items;
  }
  for (std::size_t i = 0; i < l.node.size(); ++i) {
    Layer c;
    c.node.reset(l.node[i]);
    c.file = l.file;
    c.path = fmt::format("{}[{}]", l.path, i);
    c.line = l.line;
    c.column = l.column;
    detail::SetMark(c, c.node);
    Layer at = c;
    items.push_back(View(detail::MakeData(d_->ctx, {c}, at)));
  }
  return items;
}

std::optional<double> View::Number() const {
  if (!present()) return std::nullopt;
  const YAML::Node& n = d_->top().node;
  if (Plain(n)) {
    if (auto v = ParseDouble(n.Scalar())) return v;
  }
  Error(fmt::format("expected a number, got {}", Describe(n)));
  return std::nullopt;
}

std::optional<std::int64_t> View::Integer(std::int64_t lo, std::int64_t hi) const {
  if (!present()) return std::nullopt;
  const YAML::Node& n = d_->top().node;
  std::optional<std::int64_t> v;
  if (Plain(n)) v = ParseInt(n.Scalar());
  if (!v) {
    Error(fmt::format("expected an integer, got {}", Describe(n)));
    return std::nullopt;
  }
  if (*v < lo || *v > hi) {
    Error(fmt::format("expected an integer in [{}, {}], got {}", lo, hi, *v));
    return std::nullopt;
  }
  return v;
}

std::optional<std::uint64_t> View::Unsigned64() const {
  if (!present()) return std::nullopt;
  const YAML::Node& n = d_->top().node;
  if (Plain(n)) {
    const std::string& s = n.Scalar();
    char* e = nullptr;
    errno = 0;
    const unsigned long long v = std::strtoull(s.c_str(), &e, 10);
    if (!s.empty() && s[0] != '-' && s[0] != '+' && e == s.c_str() + s.size() && errno != ERANGE) {
      return static_cast<std::uint64_t>(v);
    }
  }
  Error(fmt::format("expected an unsigned 64-bit integer, got {}", Describe(n)));
  return std::nullopt;
}

std::optional<bool> View::Bool() const {
  if (!present()) return std::nullopt;
  const YAML::Node& n = d_->top().node;
  if (Plain(n) && n.Scalar() == "true") return true;
  if (Plain(n) && n.Scalar() == "false") return false;
  Error(fmt::format("expected true or false, got {}", Describe(n)));
  return std::nullopt;
}

std::optional<std::string> View::String() const {
  if (!present()) return std::nullopt;
  const YAML::Node& n = d_->top().node;
  if (n.IsScalar()) return n.Scalar();
  Error(fmt::format("expected a string, got {}", Describe(n)));
  return std::nullopt;
}

std::optional<Eigen::VectorXd> View::Vector(int len) const {
  if (!present()) return std::nullopt;
  const YAML::Node& n = d_->top().node;
  const std::string what =
      len >= 0 ? fmt::format("a list of {} numbers", len) : std::string("a list of numbers");
  if (!n.IsSequence()) {
    Error(fmt::format("expected {}, got {}", what, Describe(n)));
    return std::nullopt;
  }
  if (len >= 0 && static_cast<int>(n.size()) != len) {
    Error(fmt::format("expected {}, got {}", what, n.size()));
    return std::nullopt;
  }
  Eigen::VectorXd v(static_cast<Eigen::Index>(n.size()));
  bool ok = true;
  const auto items = Items();
  for (size_t i = 0; i < items.size(); ++i) {
    auto x = items[i].Number();
    if (x) {
      v[static_cast<Eigen::Index>(i)] = *x;
    } else {
      ok = false;
    }
  }
  if (!ok) return std::nullopt;
  return v;
}

std::optional<Vec3> View::Vector3() const {
  auto v = Vector(3);
  if (!v) return std::nullopt;
  return Vec3(*v);
}

std::optional<Vec4> View::Quaternion() const {
  auto v = Vector(4);
  if (!v) return std::nullopt;
  const double norm = v->norm();
  if (std::abs(norm - 1.0) > 1e-3) {
    Error(fmt::format("expected a unit quaternion [w, x, y, z], got norm {}", detail::Num(norm)));
    return std::nullopt;
  }
  return Vec4(*v / norm);
}

std::optional<Eigen::MatrixXd> View::Matrix(int rows, int cols, bool allow_diagonal) const {
  if (!present()) return std::nullopt;
  const YAML::Node& n = d_->top().node;
  const std::string shape = rows >= 0 && cols >= 0 ? fmt::format("{}x{} ", rows, cols) : std::string();
  const std::string what =
      fmt::format("a {}matrix as a list of rows{}", shape, allow_diagonal ? " (or a diagonal list)" : "");
  if (!n.IsSequence()) {
    Error(fmt::format("expected {}, got {}", what, Describe(n)));
    return std::nullopt;
  }
  const auto items = Items();
  if (allow_diagonal && !items.empty() && items[0].is_scalar()) {
    auto d = Vector(rows);
    if (!d) return std::nullopt;
    return Eigen::MatrixXd(d->asDiagonal());
  }
  if (rows >= 0 && static_cast<int>(items.size()) != rows) {
    Error(fmt::format("expected {}, got {} rows", what, items.size()));
    return std::nullopt;
  }
  int nc = cols;
  if (nc < 0 && !items.empty())
    nc = items[0].is_sequence() ? static_cast<int>(Access::Data(items[0])->top().node.size()) : -1;
  Eigen::MatrixXd m(static_cast<Eigen::Index>(items.size()), std::max(nc, 0));
  bool ok = true;
  for (size_t i = 0; i < items.size(); ++i) {
    auto r = items[i].Vector(nc);
    if (r) {
      m.row(static_cast<Eigen::Index>(i)) = r->transpose();
    } else {
      ok = false;
    }
  }
  if (!ok) return std::nullopt;
  return m;
}

std::optional<Mat3> View::Matrix3() const {
  auto m = Matrix(3, 3, true);
  if (!m) return std::nullopt;
  return Mat3(*m);
}

std::optional<int> View::Enum(std::span<const std::string> names) const {
  if (!present()) return std::nullopt;
  const YAML::Node& n = d_->top().node;
  if (n.IsScalar()) {
    for (size_t i = 0; i < names.size(); ++i) {
      if (n.Scalar() == names[i]) return static_cast<int>(i);
    }
  }
  std::string list;
  for (size_t i = 0; i < names.size(); ++i) {
    list += (i == 0 ? "" : (i + 1 == names.size() ? " or " : ", ")) + names[i];
  }
  std::string msg =
      fmt::format("expected {}{}, got {}", names.size() > 1 ? "one of " : "", list, Describe(n));
  if (n.IsScalar()) {
    const std::string s = Suggest(n.Scalar(), names);
    if (!s.empty()) msg += fmt::format(" (did you mean '{}'?)", s);
  }
  Error(msg);
  return std::nullopt;
}

std::optional<core::SimTime> View::Duration(double unit_ns) const {
  auto v = Number();
  if (!v) return std::nullopt;
  const double ns = *v * unit_ns;
  if (std::abs(ns) > 9.2e18) {
    Error(fmt::format("expected a duration that fits in 64-bit nanoseconds, got {}", text()));
    return std::nullopt;
  }
  return core::SimTime{static_cast<std::int64_t>(std::llround(ns))};
}

bool View::Read(std::string_view key, double& out) const {
  auto v = Get(key).Number();
  if (v) out = *v;
  return v.has_value();
}
bool View::Read(std::string_view key, int& out, int lo, int hi) const {
  auto v = Get(key).Integer(lo, hi);
  if (v) out = static_cast<int>(*v);
  return v.has_value();
}
bool View::Read(std::string_view key, std::uint32_t& out, std::uint32_t lo, std::uint32_t hi) const {
  auto v = Get(key).Integer(lo, hi);
  if (v) out = static_cast<std::uint32_t>(*v);
  return v.has_value();
}
bool View::Read(std::string_view key, std::uint64_t& out) const {
  auto v = Get(key).Unsigned64();
  if (v) out = *v;
  return v.has_value();
}
bool View::Read(std::string_view key, bool& out) const {
  auto v = Get(key).Bool();
  if (v) out = *v;
  return v.has_value();
}
bool View::Read(std::string_view key, std::string& out) const {
  auto v = Get(key).String();
  if (v) out = *v;
  return v.has_value();
}
bool View::Read(std::string_view key, Vec3& out) const {
  auto v = Get(key).Vector3();
  if (v) out = *v;
  return v.has_value();
}
bool View::Read(std::string_view key, Mat3& out) const {
  auto v = Get(key).Matrix3();
  if (v) out = *v;
  return v.has_value();
}
bool View::ReadQuaternion(std::string_view key, Vec4& out) const {
  auto v = Get(key).Quaternion();
  if (v) out = *v;
  return v.has_value();
}

bool View::ReadDuration(std::string_view key, core::SimTime& out) const {
  double unit = 0;
  auto ends = [&](std::string_view s) {
    return key.size() > s.size() && key.substr(key.size() - s.size()) == s;
  };
  if (ends("_ns")) {
    unit = 1;
  } else if (ends("_us")) {
    unit = 1e3;
  } else if (ends("_ms")) {
    unit = 1e6;
  } else if (ends("_s")) {
    unit = 1e9;
  } else {
    FAST_CHECK(false, KeySuffixError(key).c_str());
  }
  auto v = Get(key).Duration(unit);
  if (v) out = *v;
  return v.has_value();
}

bool View::ReadRate(std::string_view prefix, devices::Rate& out, bool with_phase) const {
  const std::string p(prefix);
  const std::string hz_key = p + "_hz", div_key = p + "_divider", phase_key = p + "_phase";
  const int which = OneOf({hz_key, div_key}, false);
  bool ok = true;
  if (which == 0) {
    View v = Get(hz_key);
    auto hz = v.Number();
    if (!hz) return false;
    const double ticks = 1000.0 / *hz;
    const double whole = std::round(ticks);
    if (!(*hz > 0) || *hz > 1000 || std::abs(ticks - whole) > 1e-9 * whole) {
      v.Error(fmt::format(
          "expected a rate whose period is a whole number of 1 ms ticks (1000 / hz an integer: 1000, 500, "
          "250, 200, 100, 50, ... Hz), got {}",
          v.text()));
      return false;
    }
    out.divider = static_cast<int>(whole);
  } else if (which == 1) {
    int d = out.divider;
    if (!Read(div_key, d, 1, 1 << 30)) return false;
    out.divider = d;
  }
  if (with_phase) {
    View v = Get(phase_key);
    if (v.present()) {
      auto ph = v.Integer(0, 1 << 30);
      if (!ph) return false;
      if (*ph >= out.divider) {
        v.Error(fmt::format("expected a phase in [0, {}) ticks (the divider), got {}", out.divider, *ph));
        ok = false;
      } else {
        out.phase = static_cast<int>(*ph);
      }
    } else if (out.phase >= out.divider) {
      out.phase = 0;
    }
  }
  return ok;
}

// ---- Document ----

namespace {
// A file that cannot be read or parsed: one diagnostic, as the text and as the only detail.
core::Error FileError(const Diagnostic& d) {
  core::Error e = d.ToError();
  e.message = d.ToString();
  e.details.push_back(d.ToError());
  return e;
}
}  // namespace

core::Result<Document> Document::Load(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    return FileError(Diagnostic{path, 0, 0, "", "is a directory (expected a YAML file)"});
  }
  std::ifstream f(path);
  if (!f) return FileError(Diagnostic{path, 0, 0, "", "cannot open the file"});
  std::stringstream ss;
  ss << f.rdbuf();
  return Parse(ss.str(), path);
}

core::Result<Document> Document::Parse(const std::string& text, const std::string& name) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    const bool at = e.mark.line >= 0;
    return FileError(
        Diagnostic{name, at ? e.mark.line + 1 : 0, at ? e.mark.column + 1 : 0, "", "syntax error: " + e.msg});
  }
  Document d;
  d.ctx_ = std::make_shared<Context>();
  Layer l;
  l.node.reset(root);
  l.file = std::make_shared<const std::string>(name);
  l.line = 1;
  l.column = 1;
  if (root.IsMap()) detail::SetMark(l, root);  // its first key, after any leading comments
  Layer at = l;
  at.node.reset();
  std::vector<Layer> layers;
  if (root.IsDefined() && !root.IsNull()) layers.push_back(l);
  d.root_ = detail::MakeData(d.ctx_, std::move(layers), at);
  if (!root.IsMap()) {
    d.ctx_->Report(l, "",
                   root.IsNull() ? std::string("the file is empty (expected a mapping)")
                                 : fmt::format("expected a mapping at the top, got {}", Describe(root)));
  }
  return d;
}

const std::string& Document::file() const {
  return *root_->at.file;
}
View Document::root() const {
  return Access::Make(root_);
}
void Document::AddDiagnostic(Diagnostic d) const {
  ctx_->Add(std::move(d));
}
bool Document::ok() const {
  return ctx_->diags.empty();
}
int Document::error_count() const {
  return static_cast<int>(ctx_->diags.size());
}
std::vector<Diagnostic> Document::diagnostics() const {
  return ctx_->Sorted();
}

core::Status Document::Finish() const {
  ctx_->CheckUnknownKeys();
  const auto d = ctx_->Sorted();
  if (d.empty()) return {};
  core::Error e;
  const int shown = std::min<int>(static_cast<int>(d.size()), kMaxDiagnostics);
  for (int i = 0; i < shown; ++i) {
    if (i > 0) e.message += '\n';
    e.message += d[i].ToString();
  }
  if (static_cast<int>(d.size()) > shown) {
    e.message += fmt::format("\n... and {} more errors", static_cast<int>(d.size()) - shown);
  }
  e.details.reserve(d.size());
  for (const Diagnostic& x : d) e.details.push_back(x.ToError());
  return e;
}

// ---- Tree ----

bool Tree::operator==(const Tree& o) const {
  return kind == o.kind && scalar == o.scalar && quoted == o.quoted && items == o.items && map == o.map;
}

const Tree* Tree::Find(std::string_view key) const {
  for (const auto& [k, v] : map) {
    if (k == key) return &v;
  }
  return nullptr;
}

Tree ToTree(const View& v) {
  Tree t;
  const ViewData* d = Access::Data(v);
  if (!v.present() || v.is_null()) return t;
  const Layer& l = d->top();
  t.file = l.file ? *l.file : "";
  t.line = l.line;
  t.column = l.column;
  if (v.is_scalar()) {
    t.kind = Tree::Kind::kScalar;
    t.scalar = l.node.Scalar();
    t.quoted = l.node.Tag() == "!";
  } else if (v.is_sequence()) {
    t.kind = Tree::Kind::kSequence;
    for (const View& i : v.Items()) t.items.push_back(ToTree(i));
  } else {
    t.kind = Tree::Kind::kMap;
    v.AllowAnyKeys();
    for (const std::string& k : v.Keys()) t.map.emplace_back(k, ToTree(v.Get(k)));
  }
  return t;
}

}  // namespace fast::scenario

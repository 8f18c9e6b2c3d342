#include "fast/rmem/interface_file.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <cerrno>
#include <cstdlib>
#include <fstream>
#include <initializer_list>
#include <sstream>

namespace fast::rmem {
namespace {

struct Failure {
  std::string message;
};

class Reader {
 public:
  explicit Reader(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void Fail(const YAML::Node& n, const std::string& key, const std::string& why) const {
    const YAML::Mark m = n.Mark();
    if (m.line >= 0)
      throw Failure{fmt::format("{}:{}:{}: key '{}': {}", file_, m.line + 1, m.column + 1, key, why)};
    throw Failure{fmt::format("{}: key '{}': {}", file_, key, why)};
  }

  void Keys(const YAML::Node& n, const std::string& path, std::initializer_list<const char*> allowed) const {
    if (!n.IsMap()) Fail(n, path, "expected a mapping");
    for (const auto& kv : n) {
      const std::string k = kv.first.as<std::string>();
      bool ok = false;
      for (const char* a : allowed) ok = ok || k == a;
      if (!ok) {
        std::string list;
        for (const char* a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
        Fail(kv.first, Join(path, k), fmt::format("unknown key (expected one of {})", list));
      }
    }
  }

  static std::string Join(const std::string& path, const std::string& k) {
    return path.empty() ? k : path + "." + k;
  }

  YAML::Node Require(const YAML::Node& n, const std::string& path, const char* k) const {
    YAML::Node v = n[k];
    if (!v) Fail(n, Join(path, k), "missing");
    return v;
  }

  std::string Text(const YAML::Node& v, const std::string& key) const {
    if (!v.IsScalar()) Fail(v, key, "expected a scalar");
    return v.Scalar();
  }

  std::uint64_t Unsigned(const YAML::Node& v, const std::string& key, std::uint64_t max) const {
    const std::string s = Text(v, key);
    const bool hex = s.size() > 2 && s[0] == '0' && (s[1] == 'x' || s[1] == 'X');
    const char* begin = s.c_str() + (hex ? 2 : 0);
    char* end = nullptr;
    errno = 0;
    const unsigned long long x = std::strtoull(begin, &end, hex ? 16 : 10);
    if (s.empty() || s[0] == '-' || s[0] == '+' || *begin == '\0' || *end != '\0' || errno != 0)
      Fail(v, key, fmt::format("expected an unsigned integer (decimal or 0x hex), got '{}'", s));
    if (x > max) Fail(v, key, fmt::format("{} is out of range (at most {})", s, max));
    return x;
  }

  double Number(const YAML::Node& v, const std::string& key) const {
    const std::string s = Text(v, key);
    char* end = nullptr;
    const double x = std::strtod(s.c_str(), &end);
    if (s.empty() || *end != '\0') Fail(v, key, fmt::format("expected a number, got '{}'", s));
    return x;
  }

  bool Bool(const YAML::Node& v, const std::string& key) const {
    const std::string s = Text(v, key);
    if (s == "true") return true;
    if (s == "false") return false;
    Fail(v, key, fmt::format("expected true or false, got '{}'", s));
  }

  // The CDS region against the blocks and mailboxes, at the cds key (Layout::Validate checks the
  // same without a line).
  void CheckCdsOverlap(const Layout& l, const YAML::Node& d) const {
    const std::uint64_t b0 = l.cds.offset, b1 = b0 + l.cds.size;
    for (const Block& b : l.blocks)
      if (b0 < std::uint64_t{b.offset} + b.size && b.offset < b1)
        Fail(d, "cds",
             fmt::format("[{:#x}, {:#x}) overlaps block '{}' [{:#x}, {:#x})", b0, b1, b.name, b.offset,
                         std::uint64_t{b.offset} + b.size));
    if (l.mailboxes.slots != 0) {
      for (auto [o, what] : {std::pair{l.mailboxes.to_fsw_offset, "to_fsw"},
                             std::pair{l.mailboxes.from_fsw_offset, "from_fsw"}}) {
        const std::uint64_t e = std::uint64_t{o} + l.mailboxes.ring_bytes();
        if (b0 < e && o < b1)
          Fail(d, "cds",
               fmt::format("[{:#x}, {:#x}) overlaps mailbox {} [{:#x}, {:#x})", b0, b1, what, o, e));
      }
    }
  }

  Layout Read(const YAML::Node& root) const {
    Layout l;
    Keys(root, "",
         {"interface", "description", "version", "byte_order", "size", "mailboxes", "cds", "blocks"});
    l.name = Text(Require(root, "", "interface"), "interface");
    l.version = static_cast<std::uint32_t>(Unsigned(Require(root, "", "version"), "version", 1u << 31));
    if (l.version != kVersion)
      Fail(root["version"], "version",
           fmt::format("block format version {} is not known (this build knows {})", l.version, kVersion));
    const std::string order = Text(Require(root, "", "byte_order"), "byte_order");
    if (order != "big")
      Fail(root["byte_order"], "byte_order",
           fmt::format("'{}': version 1 registers are big-endian (big)", order));
    l.size = static_cast<std::uint32_t>(Unsigned(Require(root, "", "size"), "size", kMaxBlockBytes));
    if (YAML::Node m = root["mailboxes"]) {
      Keys(m, "mailboxes", {"to_fsw", "from_fsw", "slots", "slot_bytes"});
      l.mailboxes.to_fsw_offset = static_cast<std::uint32_t>(
          Unsigned(Require(m, "mailboxes", "to_fsw"), "mailboxes.to_fsw", kMaxBlockBytes));
      l.mailboxes.from_fsw_offset = static_cast<std::uint32_t>(
          Unsigned(Require(m, "mailboxes", "from_fsw"), "mailboxes.from_fsw", kMaxBlockBytes));
      l.mailboxes.slots =
          static_cast<std::uint32_t>(Unsigned(Require(m, "mailboxes", "slots"), "mailboxes.slots", 4096));
      l.mailboxes.slot_bytes = static_cast<std::uint32_t>(
          Unsigned(Require(m, "mailboxes", "slot_bytes"), "mailboxes.slot_bytes", 65536));
      if (l.mailboxes.slots == 0) Fail(m["slots"], "mailboxes.slots", "must be at least 1");
    }
    if (YAML::Node d = root["cds"]) {
      Keys(d, "cds", {"offset", "size"});
      const YAML::Node o = Require(d, "cds", "offset"), n = Require(d, "cds", "size");
      l.cds.offset = static_cast<std::uint32_t>(Unsigned(o, "cds.offset", kMaxBlockBytes));
      l.cds.size = static_cast<std::uint32_t>(Unsigned(n, "cds.size", kMaxBlockBytes));
      // The checks of Layout::Validate, here too, so the message points at the key.
      if (l.cds.offset % 64 != 0)
        Fail(o, "cds.offset", fmt::format("{:#x} is not 64-byte aligned", l.cds.offset));
      if (l.cds.size < 64 || l.cds.size % 64 != 0)
        Fail(n, "cds.size", fmt::format("{} must be a multiple of 64, at least 64", l.cds.size));
      if (l.cds.offset < off::kVehicle)
        Fail(o, "cds.offset",
             fmt::format("{:#x} is inside the system region [0, {:#x})", l.cds.offset, off::kVehicle));
      if (std::uint64_t{l.cds.offset} + l.cds.size > l.size)
        Fail(d, "cds",
             fmt::format("[{:#x}, {:#x}) runs past the block's {} bytes", l.cds.offset,
                         std::uint64_t{l.cds.offset} + l.cds.size, l.size));
    }
    const YAML::Node blocks = Require(root, "", "blocks");
    if (!blocks.IsSequence()) Fail(blocks, "blocks", "expected a list");
    for (std::size_t i = 0; i < blocks.size(); ++i) {
      const YAML::Node b = blocks[i];
      const std::string bp = fmt::format("blocks[{}]", i);
      Keys(b, bp, {"name", "kind", "device", "optional", "offset", "size", "fields"});
      Block blk;
      blk.name = Text(Require(b, bp, "name"), bp + ".name");
      const std::string kind = Text(Require(b, bp, "kind"), bp + ".kind");
      if (kind == "sensor") {
        blk.kind = BlockKind::kSensor;
      } else if (kind == "command") {
        blk.kind = BlockKind::kCommand;
      } else if (kind == "telemetry") {
        blk.kind = BlockKind::kTelemetry;
      } else {
        Fail(b["kind"], bp + ".kind",
             fmt::format("unknown kind '{}' (expected sensor, command or telemetry)", kind));
      }
      if (b["device"]) blk.device = Text(b["device"], bp + ".device");
      if (b["optional"]) blk.optional = Bool(b["optional"], bp + ".optional");
      blk.offset =
          static_cast<std::uint32_t>(Unsigned(Require(b, bp, "offset"), bp + ".offset", kMaxBlockBytes));
      blk.size = static_cast<std::uint32_t>(Unsigned(Require(b, bp, "size"), bp + ".size", kMaxBlockBytes));
      const YAML::Node fields = Require(b, bp, "fields");
      if (!fields.IsSequence()) Fail(fields, bp + ".fields", "expected a list");
      for (std::size_t j = 0; j < fields.size(); ++j) {
        const YAML::Node f = fields[j];
        const std::string fp = fmt::format("{}.fields[{}]", bp, j);
        Keys(f, fp, {"name", "offset", "type", "lsb", "device", "map"});
        Field fd;
        fd.name = Text(Require(f, fp, "name"), fp + ".name");
        fd.offset =
            static_cast<std::uint32_t>(Unsigned(Require(f, fp, "offset"), fp + ".offset", kMaxBlockBytes));
        const std::string t = Text(Require(f, fp, "type"), fp + ".type");
        bool known = false;
        for (FieldType ft : {FieldType::kU32, FieldType::kI32, FieldType::kU64, FieldType::kI64,
                             FieldType::kF32, FieldType::kF64}) {
          if (t == FieldTypeName(ft)) {
            fd.type = ft;
            known = true;
          }
        }
        if (!known)
          Fail(f["type"], fp + ".type",
               fmt::format("unknown type '{}' (expected u32, i32, u64, i64, f32 or f64)", t));
        if (f["lsb"]) {
          fd.lsb = Number(f["lsb"], fp + ".lsb");
          if (!(fd.lsb > 0)) Fail(f["lsb"], fp + ".lsb", "must be > 0");
          if (!IsInteger(fd.type)) Fail(f["lsb"], fp + ".lsb", "applies to integer fields only");
        }
        fd.device = f["device"] ? Text(f["device"], fp + ".device") : blk.device;
        fd.map = Text(Require(f, fp, "map"), fp + ".map");
        if (fd.device.empty() && blk.kind != BlockKind::kTelemetry)
          Fail(f, fp + ".device", "no device: give one here or on the block");
        blk.fields.push_back(std::move(fd));
      }
      l.blocks.push_back(std::move(blk));
    }
    if (const YAML::Node d = root["cds"]) CheckCdsOverlap(l, d);
    return l;
  }

 private:
  std::string file_;
};

}  // namespace

core::Result<Layout> ParseInterface(const std::string& text, const std::string& file) {
  Layout l;
  try {
    l = Reader(file).Read(YAML::Load(text));
  } catch (const Failure& f) {
    return core::Error{f.message};
  } catch (const YAML::Exception& e) {
    return core::Error{fmt::format("{}:{}:{}: {}", file, e.mark.line + 1, e.mark.column + 1, e.msg)};
  }
  if (auto s = l.Validate(); !s.ok()) return core::Error{fmt::format("{}: {}", file, s.message())};
  return l;
}

core::Result<Layout> LoadInterface(const std::string& path) {
  std::ifstream in(path);
  if (!in) return core::Error{fmt::format("{}: cannot open the interface file", path)};
  std::stringstream ss;
  ss << in.rdbuf();
  return ParseInterface(ss.str(), path);
}

}  // namespace fast::rmem

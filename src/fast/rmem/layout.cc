#include "fast/rmem/layout.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <set>

namespace fast::rmem {
namespace {

bool IsIdentifier(std::string_view s) {
  if (s.empty() || s.size() > 64) return false;
  if (!(std::isalpha(static_cast<unsigned char>(s[0])) || s[0] == '_')) return false;
  return std::all_of(s.begin(), s.end(),
                     [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; });
}

struct Region {
  std::string what;
  std::uint64_t begin, end;
};

}  // namespace

const char* FieldTypeName(FieldType t) {
  switch (t) {
    case FieldType::kU32:
      return "u32";
    case FieldType::kI32:
      return "i32";
    case FieldType::kU64:
      return "u64";
    case FieldType::kI64:
      return "i64";
    case FieldType::kF32:
      return "f32";
    case FieldType::kF64:
      return "f64";
  }
  return "?";
}

std::uint32_t FieldTypeBytes(FieldType t) {
  return t == FieldType::kU32 || t == FieldType::kI32 || t == FieldType::kF32 ? 4 : 8;
}

bool IsInteger(FieldType t) {
  return t != FieldType::kF32 && t != FieldType::kF64;
}

const Field* Block::Find(std::string_view field) const {
  for (const auto& f : fields)
    if (f.name == field) return &f;
  return nullptr;
}

const Block* Layout::Find(std::string_view block) const {
  for (const auto& b : blocks)
    if (b.name == block) return &b;
  return nullptr;
}

core::Status Layout::Validate() const {
  const std::string who = fmt::format("interface '{}'", name);
  if (!IsIdentifier(name)) return core::Error{fmt::format("{}: name must be a C identifier", who)};
  if (version != kVersion)
    return core::Error{fmt::format("{}: version {} (this build knows version {})", who, version, kVersion)};
  if (size < off::kVehicle || size > kMaxBlockBytes || size % 64 != 0)
    return core::Error{fmt::format("{}: size {} must be a multiple of 64 in [{}, {}]", who, size,
                                   off::kVehicle, kMaxBlockBytes)};
  std::vector<Region> regions;
  std::set<std::string> names;
  for (const Block& b : blocks) {
    const std::string bw = fmt::format("{}: block '{}'", who, b.name);
    if (!IsIdentifier(b.name)) return core::Error{fmt::format("{}: name must be a C identifier", bw)};
    if (!names.insert(b.name).second) return core::Error{fmt::format("{}: name used twice", bw)};
    if (b.offset % 64 != 0)
      return core::Error{fmt::format("{}: offset {:#x} is not 64-byte aligned", bw, b.offset)};
    if (b.size < 16 || b.size % 8 != 0)
      return core::Error{fmt::format("{}: size {} must be a multiple of 8, at least 16", bw, b.size)};
    regions.push_back({fmt::format("block '{}'", b.name), b.offset, std::uint64_t{b.offset} + b.size});
    std::vector<Region> fr;
    std::set<std::string> fnames;
    for (const Field& f : b.fields) {
      const std::string fw = fmt::format("{} field '{}'", bw, f.name);
      if (!IsIdentifier(f.name)) return core::Error{fmt::format("{}: name must be a C identifier", fw)};
      if (!fnames.insert(f.name).second) return core::Error{fmt::format("{}: name used twice", fw)};
      const std::uint32_t w = FieldTypeBytes(f.type);
      if (f.offset % w != 0)
        return core::Error{fmt::format("{}: offset {} is not a multiple of its width {}", fw, f.offset, w)};
      if (f.offset < kBlockHeaderBytes)
        return core::Error{fmt::format("{}: offset {} overlaps the sequence word (fields start at {})", fw,
                                       f.offset, kBlockHeaderBytes)};
      if (std::uint64_t{f.offset} + w > b.size)
        return core::Error{fmt::format("{}: bytes [{}, {}) run past the block's {} bytes", fw, f.offset,
                                       f.offset + w, b.size)};
      if (f.lsb < 0 || (f.lsb > 0 && !IsInteger(f.type)))
        return core::Error{fmt::format("{}: lsb applies to integer fields only and must be > 0", fw)};
      if (f.map.empty()) return core::Error{fmt::format("{}: says nothing about what it holds (map)", fw)};
      for (const Region& r : fr)
        if (f.offset < r.end && r.begin < f.offset + w)
          return core::Error{fmt::format("{}: overlaps field '{}'", fw, r.what)};
      fr.push_back({f.name, f.offset, std::uint64_t{f.offset} + w});
    }
  }
  if (mailboxes.slots != 0) {
    const Mailboxes& m = mailboxes;
    if (m.slots > 4096 || m.slot_bytes == 0 || m.slot_bytes > 65536)
      return core::Error{fmt::format("{}: mailboxes need 1..4096 slots of 1..65536 bytes", who)};
    for (auto [o, what] :
         {std::pair{m.to_fsw_offset, "mailbox to_fsw"}, std::pair{m.from_fsw_offset, "mailbox from_fsw"}}) {
      if (o % 64 != 0)
        return core::Error{fmt::format("{}: {} offset {:#x} is not 64-byte aligned", who, what, o)};
      regions.push_back({what, o, std::uint64_t{o} + m.ring_bytes()});
    }
  }
  if (cds.present()) {
    if (cds.offset % 64 != 0)
      return core::Error{fmt::format("{}: cds offset {:#x} is not 64-byte aligned", who, cds.offset)};
    if (cds.size % 64 != 0 || cds.size < 64)
      return core::Error{fmt::format("{}: cds size {} must be a multiple of 64, at least 64", who, cds.size)};
    regions.push_back({"cds", cds.offset, std::uint64_t{cds.offset} + cds.size});
  }
  for (std::size_t i = 0; i < regions.size(); ++i) {
    const Region& r = regions[i];
    if (r.begin < off::kVehicle)
      return core::Error{fmt::format("{}: {} at {:#x} is inside the system region [0, {:#x})", who, r.what,
                                     r.begin, off::kVehicle)};
    if (r.end > size)
      return core::Error{fmt::format("{}: {} [{:#x}, {:#x}) runs past the block's {} bytes", who, r.what,
                                     r.begin, r.end, size)};
    for (std::size_t j = 0; j < i; ++j)
      if (r.begin < regions[j].end && regions[j].begin < r.end)
        return core::Error{fmt::format("{}: {} overlaps {}", who, r.what, regions[j].what)};
  }
  return {};
}

const char* BlockKindName(BlockKind k) {
  switch (k) {
    case BlockKind::kSensor:
      return "sensor";
    case BlockKind::kCommand:
      return "command";
    case BlockKind::kTelemetry:
      return "telemetry";
  }
  return "?";
}

std::string Layout::Canonical() const {
  std::string s = fmt::format("rmem {} version {} size {} byte_order big\n", name, version, size);
  for (const Block& b : blocks) {
    s += fmt::format("block {} {} device {} offset {} size {} optional {}\n", b.name, BlockKindName(b.kind),
                     b.device, b.offset, b.size, b.optional ? 1 : 0);
    for (const Field& f : b.fields)
      s += fmt::format(" field {} offset {} {} lsb {:.17g} device {} map {}\n", f.name, f.offset,
                       FieldTypeName(f.type), f.lsb, f.device, f.map);
  }
  const Mailboxes& m = mailboxes;
  // The slot header's size stands for its format (the receive time stamp came with 32 bytes), so
  // a HAL built for another slot format fails the layout-hash check.
  s += fmt::format("mailboxes to_fsw {} from_fsw {} slots {} slot_bytes {} slot_header {}\n", m.to_fsw_offset,
                   m.from_fsw_offset, m.slots, m.slot_bytes, kSlotHeaderBytes);
  // Only when present, so a layout without one keeps its hash; the header's size stands for its
  // format, as the slot header's does.
  if (cds.present())
    s += fmt::format("cds offset {} size {} header {}\n", cds.offset, cds.size, cds::kHeaderBytes);
  return s;
}

std::uint64_t Fnv1a64(std::string_view s) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (char c : s) {
    h ^= static_cast<unsigned char>(c);
    h *= 0x100000001b3ull;
  }
  return h;
}

std::uint64_t Layout::Hash() const {
  return Fnv1a64(Canonical());
}

}  // namespace fast::rmem

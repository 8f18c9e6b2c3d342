#include "fast/hydra/service.h"

#include <fmt/format.h>

namespace fast::hydra {

std::string_view ToString(Role r) {
  return r == Role::kProvider ? "provider" : "consumer";
}

std::string Service::key() const {
  return fmt::format("{}@{}", name, spacecraft);
}

core::Status Validate(const Service& s) {
  auto bad = [&](std::string_view what) {
    return core::Error{fmt::format("service '{}': {}", s.name, what)};
  };
  if (s.name.empty() || s.name.size() > 64) {
    return bad("name must have 1 to 64 characters");
  }
  for (char c : s.name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
                    c == '-' || c == '.';
    if (!ok) {
      return bad(fmt::format("name has the character '{}' (allowed: A-Z a-z 0-9 _ - .)", c));
    }
  }
  if (s.type.name.empty() || s.type.name.size() > 128) {
    return bad("data type name must have 1 to 128 characters");
  }
  if (s.role != Role::kProvider && s.role != Role::kConsumer) {
    return bad("role must be provider or consumer");
  }
  if (s.delivery != Delivery::kReliable && s.delivery != Delivery::kLatestValue) {
    return bad("unknown delivery");
  }
  if (static_cast<int>(s.transport) > static_cast<int>(Transport::kDds)) {
    return bad("unknown transport");
  }
  if (s.period_ns < 0) {
    return bad("period_ns must be >= 0");
  }
  if (s.max_payload == 0 || s.max_payload > kHardMaxPayload) {
    return bad(fmt::format("max_payload {} outside 1..{}", s.max_payload, kHardMaxPayload));
  }
  if (s.depth == 0 || s.depth > 65536) {
    return bad(fmt::format("depth {} outside 1..65536", s.depth));
  }
  if (s.lease_ns < 10'000'000 || s.lease_ns > 3'600'000'000'000) {
    return bad("lease_ns outside 10 ms..1 h");
  }
  return {};
}

}  // namespace fast::hydra

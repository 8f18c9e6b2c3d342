// Services (paper Section II.C): what a client provides or consumes, and how it wants it delivered.
#pragma once

#include <cstdint>
#include <string>

#include "fast/core/error.h"
#include "fast/hydra/connector.h"
#include "fast/hydra/packet.h"

namespace fast::hydra {

enum class Role : std::uint8_t { kProvider = 0, kConsumer };
std::string_view ToString(Role r);

// The data type a Service carries. Provider and consumer must agree on name and version.
struct DataType {
  std::string name;           // e.g. "ImuSample"
  std::uint32_t version = 1;  // bumped on any change of the field layout
  std::uint32_t type_id = 0;  // the packet type id its packets carry

  template <typename V>
  void Fields(V& v) {
    v(name, version, type_id);
  }
  friend bool operator==(const DataType&, const DataType&) = default;
};

struct Service {
  std::string name;             // e.g. "imu"; [A-Za-z0-9_.-], 1..64 characters
  std::int32_t spacecraft = 0;  // keeps providers of the same name apart
  DataType type;
  Role role = Role::kProvider;
  std::int64_t period_ns = 0;  // nominal publication period; 0 = on change
  Delivery delivery = Delivery::kReliable;
  Transport transport = Transport::kAuto;   // preference; kAuto lets the server pick
  std::uint32_t max_payload = 1024;         // largest payload in bytes
  std::uint32_t depth = 256;                // queue depth for reliable delivery
  std::int64_t lease_ns = kDefaultLeaseNs;  // DDS liveliness lease

  template <typename V>
  void Fields(V& v) {
    v(name, spacecraft, type, role, period_ns, delivery, transport, max_payload, depth, lease_ns);
  }

  // "imu@2": the name providers are matched by.
  std::string key() const;
};

// Checks every field; the error names the field and the Service.
core::Status Validate(const Service& s);

// Convenience for a plain-data type T with kTypeId, kTypeName and kTypeVersion.
template <typename T>
DataType TypeOf() {
  return DataType{std::string(T::kTypeName), T::kTypeVersion, T::kTypeId};
}

}  // namespace fast::hydra

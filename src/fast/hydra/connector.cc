#include "fast/hydra/connector.h"

#include <fmt/format.h>

#include "fast/hydra/dds_connector.h"
#include "fast/hydra/local_connectors.h"

namespace fast::hydra {

std::string_view ToString(Transport t) {
  switch (t) {
    case Transport::kAuto:
      return "auto";
    case Transport::kInproc:
      return "inproc";
    case Transport::kShm:
      return "shm";
    case Transport::kDds:
      return "dds";
  }
  return "unknown";
}

core::Result<Transport> ParseTransport(std::string_view s) {
  for (Transport t : {Transport::kAuto, Transport::kInproc, Transport::kShm, Transport::kDds}) {
    if (ToString(t) == s) {
      return t;
    }
  }
  return core::Error{fmt::format("unknown transport '{}' (auto, inproc, shm or dds)", s)};
}

std::string_view ToString(Delivery d) {
  return d == Delivery::kReliable ? "reliable" : "latest-value";
}

core::Result<Connector*> GetConnector(Transport t) {
  switch (t) {
    case Transport::kInproc:
      return &InprocConnector();
    case Transport::kShm:
      return &ShmConnector();
    case Transport::kDds:
      return &DdsConnector();
    case Transport::kAuto:
      break;
  }
  return core::Error{"'auto' is decided by the server and is not a connector"};
}

}  // namespace fast::hydra

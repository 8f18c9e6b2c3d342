// The `dds` connector: one DDS topic per link carrying opaque encoded packets (hydra_frame.idl),
// QoS from the link (dds_wrapper.h), writer death noticed through the liveliness lease.
#pragma once

#include "fast/hydra/connector.h"

namespace fast::hydra {

Connector& DdsConnector();

// The DDS topic name for a link (characters outside [A-Za-z0-9_] become '_').
std::string DdsTopicName(std::string_view link_name);

}  // namespace fast::hydra

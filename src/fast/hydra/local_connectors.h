// The two same-host connectors. Both run the SPSC ring of ring.h: `inproc` over heap memory shared
// by the two ends, `shm` over a POSIX shared-memory object created owner-only (0600) by the writer
// and checked for owner, mode, size, magic, version and geometry by the reader before mapping.
#pragma once

#include "fast/hydra/connector.h"

namespace fast::hydra {

Connector& InprocConnector();
Connector& ShmConnector();

// The POSIX shared-memory object name for a link ("/fast-hydra-<link name>").
std::string ShmObjectName(std::string_view link_name);

}  // namespace fast::hydra

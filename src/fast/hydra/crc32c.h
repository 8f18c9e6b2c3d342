// CRC-32C (Castagnoli, reflected polynomial 0x82F63B78), as used by iSCSI and ext4.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

namespace fast::hydra {

// Continues a CRC-32C over `data`; start with crc = 0. Uses SSE4.2 when the CPU has it.
std::uint32_t Crc32c(std::span<const std::byte> data, std::uint32_t crc = 0);

// The portable table-driven version (the reference the hardware path is tested against).
std::uint32_t Crc32cPortable(std::span<const std::byte> data, std::uint32_t crc = 0);

}  // namespace fast::hydra

// CRC-32C (Castagnoli, polynomial 0x1EDC6F41, reflected; the checksum of
// iSCSI, ext4 and RFC 3720) of byte strings: the checksum every checkpoint
// file carries in state.json (docs/design.md §9), so that a flipped bit or
// a cut file is refused instead of resumed.
//
//   uint32_t c = Crc32c(bytes);                 // whole buffer
//   uint32_t c = Crc32cExtend(Crc32c(a), b);    // == Crc32c(a + b)
//   std::string hex = Crc32cHex(bytes);         // "e3069283"
#ifndef DSF_CORE_CRC32C_H_
#define DSF_CORE_CRC32C_H_

#include <cstdint>
#include <string>
#include <string_view>

namespace dsf {

// The CRC-32C of `bytes` continued from the CRC of earlier bytes (`crc`;
// 0 for none). Crc32c("123456789") == 0xE3069283 (RFC 3720, B.4).
uint32_t Crc32cExtend(uint32_t crc, std::string_view bytes);

inline uint32_t Crc32c(std::string_view bytes) {
  return Crc32cExtend(0, bytes);
}

// Eight lower-case hex digits, as state.json stores it.
std::string Crc32cHex(std::string_view bytes);

}  // namespace dsf

#endif  // DSF_CORE_CRC32C_H_

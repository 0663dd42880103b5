#include "dsf/core/crc32c.h"

#include <gtest/gtest.h>

#include <string>

namespace dsf {
namespace {

// Check values of CRC-32C: RFC 3720 appendix B.4 and the "123456789" check
// of the CRC catalogue (Williams, "CRC RevEng": CRC-32/ISCSI check
// 0xE3069283).
TEST(Crc32c, MatchesTheCatalogueCheckValue) {
  EXPECT_EQ(Crc32c("123456789"), 0xE3069283u);
  EXPECT_EQ(Crc32c(""), 0u);
  EXPECT_EQ(Crc32cHex("123456789"), "e3069283");
}

TEST(Crc32c, MatchesRfc3720TestVectors) {
  EXPECT_EQ(Crc32c(std::string(32, '\0')), 0x8A9136AAu);
  EXPECT_EQ(Crc32c(std::string(32, '\xFF')), 0x62A8AB43u);
  std::string ascending, descending;
  for (int i = 0; i < 32; ++i) {
    ascending += static_cast<char>(i);
    descending += static_cast<char>(31 - i);
  }
  EXPECT_EQ(Crc32c(ascending), 0x46DD794Eu);
  EXPECT_EQ(Crc32c(descending), 0x113FDB5Cu);
}

// The 8-byte fast path and the byte tail agree: any split of a buffer,
// extended piece by piece, gives the CRC of the whole.
TEST(Crc32c, ExtendingPieceByPieceEqualsTheWhole) {
  std::string bytes;
  for (int i = 0; i < 1000; ++i) bytes += static_cast<char>((i * 131) % 251);
  const uint32_t whole = Crc32c(bytes);
  for (size_t cut : {0, 1, 7, 8, 9, 500, 999, 1000}) {
    EXPECT_EQ(Crc32cExtend(Crc32c(bytes.substr(0, cut)), bytes.substr(cut)),
              whole)
        << "cut at " << cut;
  }
}

// One flipped bit anywhere changes the checksum.
TEST(Crc32c, EveryFlippedBitChangesTheChecksum) {
  std::string bytes(64, 'a');
  const uint32_t clean = Crc32c(bytes);
  for (size_t i = 0; i < bytes.size(); ++i) {
    for (int bit = 0; bit < 8; ++bit) {
      std::string flipped = bytes;
      flipped[i] = static_cast<char>(flipped[i] ^ (1 << bit));
      EXPECT_NE(Crc32c(flipped), clean) << "byte " << i << " bit " << bit;
    }
  }
}

}  // namespace
}  // namespace dsf

#include "spikeservo/snn/snn_weights_packet.hpp"

#include "snn_test_support.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace spikeservo::snn {
namespace {

using ::testing::HasSubstr;

SnnWeightsUpdate good_packet(const SnnModelConfig& m, std::uint32_t version = 3) {
  return make_weights_packet(encode_weights(m, SnnParams<float>::pytorch_default(m, 5)), version, 40, "test");
}

std::string rejection(const SnnWeightsUpdate& p, const SnnModelConfig* expected = nullptr) {
  try {
    (void)unpack_weights_packet(p, expected);
  } catch (const CheckpointError& e) {
    return e.what();
  }
  return "";
}

TEST(SnnWeightsPacket, Crc32MatchesTheStandardCheckValue) {
  // CRC-32/ISO-HDLC check value of "123456789".
  const std::string s = "123456789";
  EXPECT_EQ(crc32_of({reinterpret_cast<const std::uint8_t*>(s.data()), s.size()}), 0xCBF43926U);
  EXPECT_EQ(crc32_of({}), 0U);
}

TEST(SnnWeightsPacket, AGoodPacketDecodesToTheWeightsItWasMadeFrom) {
  const SnnModelConfig m = testing::small_model();
  const SnnWeightsUpdate p = good_packet(m);
  EXPECT_EQ(p.crc32, crc32_of(p.blob));
  const SnnWeights w = unpack_weights_packet(p, &m);
  EXPECT_TRUE(w.params == SnnParams<float>::pytorch_default(m, 5));
}

TEST(SnnWeightsPacket, EveryCorruptionIsRejectedNamingTheVersionAndTheProblem) {
  const SnnModelConfig m = testing::small_model();
  SnnWeightsUpdate p = good_packet(m, 9);

  SnnWeightsUpdate flipped = p;
  flipped.blob[flipped.blob.size() / 2] ^= 0x10;
  EXPECT_THAT(rejection(flipped), HasSubstr("version 9: CRC-32 mismatch"));

  SnnWeightsUpdate format = p;
  format.format = 7;
  EXPECT_THAT(rejection(format), HasSubstr("unknown format 7"));

  SnnWeightsUpdate zero = p;
  zero.version = 0;
  EXPECT_THAT(rejection(zero), HasSubstr("version 0 is reserved"));

  SnnWeightsUpdate empty = p;
  empty.blob.clear();
  empty.crc32 = 0;
  EXPECT_THAT(rejection(empty), HasSubstr("empty blob"));

  // A consistent checksum over garbage still fails in the decoder.
  SnnWeightsUpdate garbage = make_weights_packet({1, 2, 3, 4, 5, 6, 7, 8, 9}, 4, 0, "");
  EXPECT_THAT(rejection(garbage), HasSubstr("version 4"));

  // Weights for another model are refused when the receiver says which model it runs.
  const SnnModelConfig other = testing::small_model(6, 9);
  EXPECT_THAT(rejection(p, &other), HasSubstr("version 9"));
}

}  // namespace
}  // namespace spikeservo::snn

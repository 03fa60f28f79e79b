#include "spikeservo/common/rng.hpp"

#include <gtest/gtest.h>

#include <set>

namespace spikeservo {
namespace {

TEST(RngTest, SameSeedGivesSameSequence) {
  Rng a(42), b(42), c(43);
  bool differs = false;
  for (int i = 0; i < 1000; ++i) {
    const auto x = a();
    EXPECT_EQ(x, b());
    differs |= (x != c());
  }
  EXPECT_TRUE(differs);
}

TEST(RngTest, MatchesTheXoshiro256StarStarReferenceVector) {
  // Reference outputs for state {1, 2, 3, 4}, as published with the reference implementation's
  // test vectors (also used by rand_xoshiro). Every seeded result in the project rests on this.
  Rng rng(0);
  rng.set_state({1, 2, 3, 4});
  const std::uint64_t expected[] = {11520ULL, 0ULL, 1509978240ULL, 1215971899390074240ULL,
                                    1216172134540287360ULL, 607988272756665600ULL};
  for (auto e : expected) EXPECT_EQ(rng(), e);
}

TEST(RngTest, Uniform01StaysInHalfOpenUnitInterval) {
  Rng rng(7);
  double lo = 1.0, hi = 0.0, sum = 0.0;
  constexpr int kN = 100000;
  for (int i = 0; i < kN; ++i) {
    const double u = rng.uniform01();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    lo = std::min(lo, u);
    hi = std::max(hi, u);
    sum += u;
  }
  EXPECT_LT(lo, 1e-3);
  EXPECT_GT(hi, 1.0 - 1e-3);
  EXPECT_NEAR(sum / kN, 0.5, 0.01);
}

TEST(RngTest, StateRoundTripResumesTheSequence) {
  Rng a(5);
  for (int i = 0; i < 10; ++i) a();
  Rng b(999);
  b.set_state(a.state());
  for (int i = 0; i < 100; ++i) EXPECT_EQ(a(), b());
}

TEST(RngTest, DerivedSeedsSeparateStreams) {
  std::set<std::uint64_t> seen;
  for (std::uint64_t stream = 0; stream < 100; ++stream) seen.insert(derive_seed(1, stream));
  EXPECT_EQ(seen.size(), 100U);
}

}  // namespace
}  // namespace spikeservo

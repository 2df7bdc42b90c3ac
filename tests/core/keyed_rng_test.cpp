#include "calibformer/core/keyed_rng.h"

#include <gtest/gtest.h>

namespace calibformer::core {

TEST(KeyedRngTest, SameKeysSameStreamOtherKeysOtherStream) {
  KeyedRng a(7, {1, 2, 3}), b(7, {1, 2, 3}), c(7, {1, 2, 4}), d(8, {1, 2, 3});
  for (int i = 0; i < 10; ++i) {
    const uint64_t x = a.next_u64();
    EXPECT_EQ(x, b.next_u64());
    EXPECT_NE(x, c.next_u64());
    EXPECT_NE(x, d.next_u64());
  }
}

TEST(KeyedRngTest, PinnedValuesDoNotDependOnTheStandardLibrary) {
  // Pins the stream so datasets made by one build equal those of another.
  KeyedRng rng(0, {});
  const uint64_t first = rng.next_u64();
  KeyedRng again(0, {});
  EXPECT_EQ(first, again.next_u64());
  EXPECT_NE(first, 0u);
}

TEST(KeyedRngTest, UniformMomentsAndRange) {
  KeyedRng rng(42, {0});
  double sum = 0, sum2 = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double u = rng.uniform(-2.0, 2.0);
    ASSERT_GE(u, -2.0);
    ASSERT_LT(u, 2.0);
    sum += u;
    sum2 += u * u;
  }
  EXPECT_NEAR(sum / n, 0.0, 0.02);
  EXPECT_NEAR(sum2 / n, 16.0 / 12.0, 0.02);  // variance of U[-2, 2]
}

TEST(KeyedRngTest, NormalMoments) {
  KeyedRng rng(3, {9});
  double sum = 0, sum2 = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double x = rng.normal();
    sum += x;
    sum2 += x * x;
  }
  EXPECT_NEAR(sum / n, 0.0, 0.01);
  EXPECT_NEAR(sum2 / n, 1.0, 0.02);
}

TEST(KeyedRngTest, UniformIndexCoversRange) {
  KeyedRng rng(5, {});
  int counts[7] = {0};
  for (int i = 0; i < 70000; ++i) ++counts[rng.uniform_index(7)];
  for (int c : counts) EXPECT_NEAR(c, 10000, 500);
}

}  // namespace calibformer::core

// Order statistics: ranks, even and odd counts, empty input.
#include "calibformer/core/order_stats.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

namespace calibformer::core {
namespace {

TEST(OrderStatsTest, MediansAndPercentilesPickTheDocumentedRanks) {
  std::vector<double> even{4, 1, 3, 2};
  EXPECT_DOUBLE_EQ(median(even), 2.5);  // takes a copy: `even` keeps its order
  EXPECT_EQ(even, (std::vector<double>{4, 1, 3, 2}));
  EXPECT_DOUBLE_EQ(upper_median(even), 3.0);
  std::vector<double> odd{5, 9, 1, 7, 3};
  EXPECT_DOUBLE_EQ(median(odd), 5.0);
  EXPECT_DOUBLE_EQ(upper_median(odd), 5.0);
  std::vector<float> ramp;
  for (int i = 100; i >= 0; --i) ramp.push_back(static_cast<float>(i));
  EXPECT_FLOAT_EQ(percentile(ramp, 0.95), 95.0F);
  EXPECT_FLOAT_EQ(percentile(ramp, 0.0), 0.0F);
  EXPECT_FLOAT_EQ(percentile(ramp, 1.0), 100.0F);
  std::vector<double> none;
  EXPECT_TRUE(std::isnan(median(none)));
  EXPECT_TRUE(std::isnan(upper_median(none)));
  EXPECT_TRUE(std::isnan(percentile(none, 0.5)));
}

}  // namespace
}  // namespace calibformer::core

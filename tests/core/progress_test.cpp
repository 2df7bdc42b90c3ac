#include "calibformer/core/progress.h"

#include <gtest/gtest.h>

namespace calibformer::core {

TEST(ProgressRateTest, FreshBarCountsEveryItem) {
  const auto r = progress_rate(50, 0, 200, 10.0);
  EXPECT_DOUBLE_EQ(r.per_s, 5.0);
  EXPECT_DOUBLE_EQ(r.eta_s, 30.0);
}

// A run resumed at step 6000 of 27000 that has done 50 steps in 10 s runs at 5 steps/s, not
// 605, and has 20950 / 5 s left.
TEST(ProgressRateTest, ResumedBarLeavesEarlierItemsOutOfTheRate) {
  const auto r = progress_rate(6050, 6000, 27000, 10.0);
  EXPECT_DOUBLE_EQ(r.per_s, 5.0);
  EXPECT_DOUBLE_EQ(r.eta_s, 4190.0);
}

TEST(ProgressRateTest, UnknownBeforeTheFirstItemOrTime) {
  EXPECT_DOUBLE_EQ(progress_rate(6000, 6000, 27000, 10.0).per_s, 0.0);
  EXPECT_DOUBLE_EQ(progress_rate(6000, 6000, 27000, 10.0).eta_s, -1.0);
  EXPECT_DOUBLE_EQ(progress_rate(10, 0, 100, 0.0).eta_s, -1.0);
}

}  // namespace calibformer::core

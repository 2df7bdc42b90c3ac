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

TEST(ProgressTest, TheEtaRespectsATimeLimit) {
  // train --max-minutes 8 with two hours of steps left at the rate: the run ends in 8 minutes.
  EXPECT_DOUBLE_EQ(bounded_eta(7200.0, 480.0), 480.0);
  EXPECT_DOUBLE_EQ(bounded_eta(60.0, 480.0), 60.0);
  EXPECT_DOUBLE_EQ(bounded_eta(-1.0, 480.0), 480.0);    // rate unknown yet
  EXPECT_DOUBLE_EQ(bounded_eta(7200.0, -1.0), 7200.0);  // no limit
}

}  // namespace calibformer::core

// The trainers' --time-limit-min rule (inference/training/epoch_budget.h), on given times:
// an epoch starts only if, at the slowest pace so far, it and the time kept back after the
// epochs (--recalibrate-bn: one epoch) end within the budget; the first epoch always runs.
#include "inference/training/epoch_budget.h"

#include <gtest/gtest.h>

namespace echosight::training {

TEST(EpochBudget, AnEpochStartsOnlyIfItEndsWithinTheBudget) {
  EXPECT_TRUE(EpochBudget::fits(2, 3500, 35, 3600, 0));   // ends at 3535
  EXPECT_TRUE(EpochBudget::fits(2, 3565, 35, 3600, 0));   // ends at 3600 exactly
  EXPECT_FALSE(EpochBudget::fits(2, 3566, 35, 3600, 0));  // would end at 3601
  EXPECT_TRUE(EpochBudget::fits(1, 1e9, 1e9, 3600, 0));   // the first measures the pace
  EXPECT_TRUE(EpochBudget::fits(7, 1e9, 1e9, 0, 0));      // no budget
}

TEST(EpochBudget, TheCalibrationsEpochIsKeptBack) {
  // The 2026-12-18 run: 35 s epochs, then 36 s of recalibration; with one epoch kept back the
  // last epoch starts no later than 3530 s, so the whole run ends near 3600 s, not 3631.
  EXPECT_TRUE(EpochBudget::fits(2, 3530, 35, 3600, 1));
  EXPECT_FALSE(EpochBudget::fits(2, 3531, 35, 3600, 1));
  EXPECT_TRUE(EpochBudget::fits(2, 3531, 35, 3600, 0));
}

}  // namespace echosight::training

// The scores `eval` reports: Pearson r and gain (FapAccuracy) and the winks' (WinkScore).
#include <gtest/gtest.h>

#include "pipeline/accuracy.hpp"

using namespace eriface;

TEST(FapAccuracy, RAndGainOfAScaledEstimate) {
  FapAccuracy a;
  for (int i = 0; i < 10; ++i) a.add(i * 10.0, i * 5.0 + 3);
  EXPECT_NEAR(a.r(), 1.0, 1e-12);
  EXPECT_NEAR(a.gain(), 0.5, 1e-12);
  FapAccuracy flat;
  for (int i = 0; i < 10; ++i) flat.add(i, 7);
  EXPECT_FALSE(flat.rDefined());
  EXPECT_EQ(flat.r(), 0.0);
}

// Only one-sided closures count, on either side; both lids closed (a blink) or both open do
// not. An avatar that closes both lids halfway on a wink scores a difference ratio of 0.
TEST(WinkScore, CountsOneSidedClosuresOnly) {
  WinkScore w;
  w.add(0, 0, 10, 5);           // both open
  w.add(1000, 1000, 900, 850);  // a blink
  w.add(700, 150, 350, 350);    // a left wink shown as half a blink on both sides
  EXPECT_EQ(w.n, 1);
  EXPECT_EQ(w.above, 0);
  EXPECT_EQ(w.ratio(), 0.0);
  w.add(100, 1000, 50, 800);  // a right wink shown as one
  w.add(900, 0, 400, 300);    // a left wink, the closed side a little above
  EXPECT_EQ(w.n, 3);
  EXPECT_EQ(w.above, 2);
  EXPECT_EQ(w.aboveThird, 1);  // 750 of 900; 100 of 900 is under a third
  EXPECT_NEAR(w.aboveShare(), 2.0 / 3, 1e-12);
  EXPECT_NEAR(w.ratio(), (0 + 750 + 100) / (550.0 + 900 + 900), 1e-12);
}

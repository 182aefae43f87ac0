// The six expressions and FAP 2 expansion.
#include <gtest/gtest.h>

#include "fap/expressions.hpp"

using namespace eriface;

TEST(Expressions, ScaleWithIntensity) {
  for (int e = 1; e <= 6; ++e) {
    FapFrame full = expressionFaps(static_cast<Expression>(e), 63);
    FapFrame half = expressionFaps(static_cast<Expression>(e), 21);
    EXPECT_GT(full.mask.count(), 5u) << expressionName(static_cast<Expression>(e));
    for (int n = 3; n <= 68; ++n) EXPECT_NEAR(half.get(n), full.get(n) / 3.0f, 1e-3f);
    EXPECT_EQ(expressionFaps(static_cast<Expression>(e), 0).get(3), 0.0f);
    // Clamped above 63.
    EXPECT_EQ(expressionFaps(static_cast<Expression>(e), 200).get(31), full.get(31));
  }
}

TEST(Expressions, AnatomicalSigns) {
  EXPECT_GT(expressionFaps(Expression::Joy, 63).get(12), 0);        // corners up
  EXPECT_LT(expressionFaps(Expression::Sadness, 63).get(12), 0);    // corners down
  EXPECT_GT(expressionFaps(Expression::Sadness, 63).get(31), 0);    // inner brows up
  EXPECT_LT(expressionFaps(Expression::Anger, 63).get(31), 0);      // brows down
  EXPECT_GT(expressionFaps(Expression::Anger, 63).get(37), 0);      // brows squeezed
  EXPECT_GT(expressionFaps(Expression::Surprise, 63).get(3), 400);  // jaw drop
  EXPECT_GT(expressionFaps(Expression::Disgust, 63).get(63), 0);    // nose wrinkled
  EXPECT_LT(expressionFaps(Expression::Fear, 63).get(19), 0);       // lids wide
}

TEST(Expressions, Fap2ExpandsIntoLowLevelFaps) {
  FapFrame f;
  f.set(3, 100);
  f.mask.set(2);
  f.expression = {1, 63, 6, 63, 0, 0};
  FapFrame x = expandHighLevel(f);
  EXPECT_FLOAT_EQ(x.get(3),
                  100 + expressionFaps(Expression::Joy, 63).get(3) + expressionFaps(Expression::Surprise, 63).get(3));
  EXPECT_FLOAT_EQ(x.get(12), expressionFaps(Expression::Joy, 63).get(12));
  FapFrame plain;
  plain.set(5, 7);
  EXPECT_EQ(expandHighLevel(plain).get(5), 7);
}

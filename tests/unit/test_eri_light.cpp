// The ERI's light normalisation (EriLightNormaliser): the fixed-point kernel against its
// float twin, a light change since the neutral taken out while an expression's ratios stay,
// and no allocation per frame.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "alloc_counter.hpp"
#include "eri/eri.hpp"
#include "util/rng.hpp"

using namespace eriface;

namespace {

// An expression's ratio image: 1 with camera noise, a darker mouth and a brighter cheek on
// the image's left (about 12 % of the mask), then the light: `left` and `right` on each half.
std::vector<float> expressionEri(const CanonicalGeometry& g, const std::vector<uint16_t>& mask, Rng& r, float left,
                                 float right) {
  std::vector<float> e(mask.size());
  for (size_t k = 0; k < mask.size(); ++k) {
    const int x = mask[k] % g.width, y = mask[k] / g.width;
    double v = 1.0 + 0.02 * r.normal();
    if (y >= 54 && y < 62 && x >= 22 && x < 42) v = 0.45;  // the open mouth
    if (y >= 44 && y < 52 && x >= 12 && x < 22) v = 1.25;  // a raised cheek
    v *= 2 * x >= g.width ? right : left;
    e[k] = static_cast<float>(std::clamp(v, 0.0, 4.0));
  }
  return e;
}

std::vector<int16_t> toQ12(const std::vector<float>& e) {
  std::vector<int16_t> q(e.size());
  for (size_t k = 0; k < e.size(); ++k) q[k] = static_cast<int16_t>(std::lround(e[k] * kEriOne));
  return q;
}

}  // namespace

TEST(EriLight, FixedPointFollowsTheFloatTwin) {
  CanonicalGeometry g;
  const auto mask = makeMask(g);
  EriLightNormaliser n(g, mask);
  Rng r(5);
  double worst = 0;
  for (int t = 0; t < 50; ++t) {
    const float left = static_cast<float>(r.uniform(0.4, 2.5)), right = static_cast<float>(r.uniform(0.4, 2.5));
    std::vector<float> f = expressionEri(g, mask, r, left, right);
    std::vector<int16_t> q = toQ12(f);
    n.apply(q);
    EriLightNormaliser::applyFloat(g, mask, f);
    for (size_t k = 0; k < f.size(); ++k) worst = std::max(worst, std::fabs(q[k] / 4096.0 - f[k]));
  }
  std::printf("largest fixed-float difference %.2e\n", worst);
  // Bound: the median within half a bin (1/1024) of the exact one, so a ratio v moves by at
  // most v / m^2 / 1024 (v <= 4 / m here, m >= 0.4 ... 2.5), plus the input's and output's
  // Q12 rounding; measured 2.5e-3.
  EXPECT_LT(worst, 4e-3);
}

TEST(EriLight, TakesOutALightChangeAndKeepsTheExpression) {
  CanonicalGeometry g;
  const auto mask = makeMask(g);
  EriLightNormaliser n(g, mask);
  Rng a(9), b(9);
  std::vector<int16_t> same = toQ12(expressionEri(g, mask, a, 1.0f, 1.0f));
  std::vector<int16_t> lit = toQ12(expressionEri(g, mask, b, 0.7f, 0.85f));  // darker, more so on one side
  double before = 0;
  for (size_t k = 0; k < same.size(); ++k) before += std::abs(same[k] - lit[k]) / 4096.0;
  n.apply(same);
  n.apply(lit);
  EXPECT_NEAR(n.lastMedians()[0] / 4096.0, 0.7, 0.01);
  EXPECT_NEAR(n.lastMedians()[1] / 4096.0, 0.85, 0.01);
  double after = 0, mouth = 0;
  int mouthPixels = 0;
  for (size_t k = 0; k < same.size(); ++k) {
    after += std::abs(same[k] - lit[k]) / 4096.0;
    const int x = mask[k] % g.width, y = mask[k] / g.width;
    if (y >= 54 && y < 62 && x >= 22 && x < 42) {
      mouth += lit[k] / 4096.0;
      ++mouthPixels;
    }
  }
  before /= static_cast<double>(same.size());
  after /= static_cast<double>(same.size());
  std::printf("mean |ERI difference| from the light: %.4f before, %.4f after\n", before, after);
  EXPECT_GT(before, 0.15);
  EXPECT_LT(after, 0.01);
  // The open mouth keeps its ratio (0.45 against the face's 1).
  EXPECT_NEAR(mouth / mouthPixels, 0.45, 0.02);
}

TEST(EriLight, ApplyAllocatesNothingAndFloorsADarkHalf) {
  CanonicalGeometry g;
  const auto mask = makeMask(g);
  EriLightNormaliser n(g, mask);
  Rng r(3);
  std::vector<int16_t> q = toQ12(expressionEri(g, mask, r, 0.05f, 1.0f));
  {
    test::AllocationScope scope;
    n.apply(q);
    EXPECT_EQ(scope.count(), 0u);
  }
  EXPECT_EQ(n.lastMedians()[0], EriLightNormaliser::kMinMedianQ12);  // floored: not scaled up 20x
  for (int16_t v : q) {
    EXPECT_GE(v, 0);
    EXPECT_LE(v, kEriMax);
  }
}

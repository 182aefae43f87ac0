// Golden images of the avatar through headless EGL (Mesa llvmpipe), plus structural checks
// that do not depend on the stored pictures.
#include <gtest/gtest.h>

#include <memory>
#include <thread>

#include <cstdlib>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "alloc_counter.hpp"
#include "fap/expressions.hpp"
#include "render/avatar_view.hpp"

using namespace eriface;

namespace {

constexpr int kW = 320, kH = 240;

AvatarView& view() {
  static AvatarView v(AvatarParams{}, kW, kH, 2);
  return v;
}

cv::Mat renderBgr(const FapFrame& f) {
  view().render(f);
  cv::Mat rgba(kH, kW, CV_8UC4, const_cast<uint8_t*>(view().rgba().data()));
  cv::Mat bgr;
  cv::cvtColor(rgba, bgr, cv::COLOR_RGBA2BGR);
  return bgr;
}

// Tolerance: llvmpipe output differs slightly across Mesa versions and CPUs (rounding in
// rasterisation); a changed mesh or shader moves far more than this.
constexpr double kMaxMeanAbsDiff = 1.5;       // per channel, 0..255
constexpr double kMaxFractionOver24 = 0.005;  // pixels with any channel off by more than 24

void compareGolden(const std::string& name, const cv::Mat& img) {
  const std::string path = std::string(ERIFACE_GOLDEN_DIR) + "/" + name + ".png";
  if (std::getenv("ERIFACE_UPDATE_GOLDEN")) {
    cv::imwrite(path, img);
    GTEST_SKIP() << "wrote " << path;
  }
  cv::Mat golden = cv::imread(path, cv::IMREAD_COLOR);
  ASSERT_FALSE(golden.empty()) << path << " is missing; run with ERIFACE_UPDATE_GOLDEN=1 and look at it";
  ASSERT_EQ(golden.size(), img.size());
  cv::Mat diff;
  cv::absdiff(golden, img, diff);
  const cv::Scalar mean = cv::mean(diff);
  const double meanAll = (mean[0] + mean[1] + mean[2]) / 3;
  cv::Mat maxc;
  cv::Mat ch[3];
  cv::split(diff, ch);
  maxc = cv::max(cv::max(ch[0], ch[1]), ch[2]);
  const double over = cv::countNonZero(maxc > 24) / static_cast<double>(maxc.total());
  EXPECT_LE(meanAll, kMaxMeanAbsDiff) << name;
  EXPECT_LE(over, kMaxFractionOver24) << name;
  if (meanAll > kMaxMeanAbsDiff || over > kMaxFractionOver24)
    cv::imwrite(std::filesystem::temp_directory_path() / ("eriface-" + name + "-actual.png"), img);
}

double meanLuma(const cv::Mat& bgr, cv::Rect r) {
  cv::Mat g;
  cv::cvtColor(bgr(r & cv::Rect(0, 0, bgr.cols, bgr.rows)), g, cv::COLOR_BGR2GRAY);
  return cv::mean(g)[0];
}

cv::Rect around(Vec3 p, int halfW, int halfH) {
  float x = 0, y = 0;
  view().project(p, x, y);
  return {static_cast<int>(x) - halfW, static_cast<int>(y) - halfH, 2 * halfW, 2 * halfH};
}

// Pixels of the (blue) iris: clearly bluer than red.
int irisPixels(const cv::Mat& bgr, cv::Rect r) {
  int n = 0;
  r &= cv::Rect(0, 0, bgr.cols, bgr.rows);
  for (int y = r.y; y < r.y + r.height; ++y)
    for (int x = r.x; x < r.x + r.width; ++x) {
      cv::Vec3b c = bgr.at<cv::Vec3b>(y, x);
      n += c[0] > c[2] + 20;
    }
  return n;
}

}  // namespace

TEST(Golden, NeutralAndTheSixExpressions) {
  compareGolden("neutral", renderBgr(FapFrame{}));
  for (int e = 1; e <= 6; ++e) {
    auto ex = static_cast<Expression>(e);
    compareGolden(std::string(expressionName(ex)), renderBgr(expressionFaps(ex, 63)));
  }
}

TEST(Golden, OpenJawDarkensTheMouth) {
  cv::Mat neutral = renderBgr(FapFrame{});
  const Avatar& a = view().avatar();
  const Vec3 mouth = (a.fdpPosition({2, 2}) + a.fdpPosition({2, 3})) * 0.5f;
  FapFrame f;
  f.set(3, 600);
  cv::Mat open = renderBgr(f);
  // The box between the lips, measured on the neutral geometry, a little below the lip line.
  cv::Rect box = around(mouth + Vec3{0, -0.6f, 0}, 8, 4);
  const double before = meanLuma(neutral, box), after = meanLuma(open, box);
  EXPECT_LT(after, 0.6 * before) << "neutral " << before << ", open_jaw 600 " << after;
}

TEST(Golden, ClosedEyelidsHideTheIris) {
  cv::Mat neutral = renderBgr(FapFrame{});
  const Avatar& a = view().avatar();
  cv::Rect left = around(a.fdpPosition({3, 5}), 6, 5), right = around(a.fdpPosition({3, 6}), 6, 5);
  const int open = irisPixels(neutral, left) + irisPixels(neutral, right);
  FapFrame f;
  f.set(19, 1024);
  f.set(20, 1024);
  cv::Mat closed = renderBgr(f);
  const int shut = irisPixels(closed, left) + irisPixels(closed, right);
  EXPECT_GT(open, 40);
  EXPECT_LE(shut, open / 20) << "open " << open << ", closed " << shut;
}

TEST(Golden, RenderingAFrameAllocatesNothing) {
  FapFrame f = expressionFaps(Expression::Joy, 40);
  view().render(f);
  test::AllocationScope scope;
  for (int i = 0; i < 3; ++i) view().render(f);
  EXPECT_EQ(scope.count(), 0u);
}

TEST(Golden, TwoRenderersInOneThreadKeepTheirOwnContexts) {
  // The synthetic camera and the avatar each own an EGL context in the same thread.
  cv::Mat alone = renderBgr(FapFrame{});
  AvatarParams other;
  other.skin = {0.4f, 0.3f, 0.2f};
  AvatarView second(other, 160, 120, 1);
  second.render(expressionFaps(Expression::Surprise, 63));
  cv::Mat again = renderBgr(FapFrame{});
  EXPECT_EQ(cv::norm(alone, again, cv::NORM_INF), 0.0);
}

TEST(Golden, ARendererOutlivesAnotherAndHandsItsContextToAnotherThread) {
  // The synthetic source's renderer goes away while the avatar's lives on (the display is
  // shared: the last one terminates it), and the avatar is drawn by another thread.
  auto first = std::make_unique<AvatarView>(AvatarParams{}, 160, 120, 1);
  first->render(FapFrame{});
  cv::Mat before(120, 160, CV_8UC4, const_cast<uint8_t*>(first->rgba().data()));
  before = before.clone();
  {
    AvatarView passing(AvatarParams{}, 80, 60, 1);
    passing.render(FapFrame{});
  }
  first->release();
  std::vector<uint8_t> fromThread;
  std::thread t([&] {
    first->render(FapFrame{});
    fromThread.assign(first->rgba().begin(), first->rgba().end());
    first->release();
  });
  t.join();
  cv::Mat after(120, 160, CV_8UC4, fromThread.data());
  EXPECT_EQ(cv::norm(before, after, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::mean(after)[0], 20.0);
}

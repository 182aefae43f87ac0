// Comparing a render with its golden image (tests/golden/NAME.png, looked at when made:
// ERIFACE_UPDATE_GOLDEN=1 writes them).
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>

namespace eriface {

// Tolerance: llvmpipe output differs slightly across Mesa versions and CPUs (rounding in
// rasterisation); a changed mesh or shader moves far more than this.
inline constexpr double kMaxMeanAbsDiff = 1.5;       // per channel, 0..255
inline constexpr double kMaxFractionOver24 = 0.005;  // pixels with any channel off by more than 24

inline void compareGolden(const std::string& dir, const std::string& name, const cv::Mat& img) {
  const std::string path = dir + "/" + name + ".png";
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

}  // namespace eriface

// Golden images of the avatar through headless EGL (Mesa llvmpipe), plus structural checks
// that do not depend on the stored pictures.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <thread>

#include "alloc_counter.hpp"
#include "eri/engine.hpp"
#include "eri/eri.hpp"
#include "eri/frame_input.hpp"
#include "fap/expressions.hpp"
#include "golden.hpp"
#include "render/avatar_view.hpp"
#include "render/debug_overlay.hpp"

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
  compareGolden(ERIFACE_GOLDEN_DIR, "neutral", renderBgr(FapFrame{}));
  for (int e = 1; e <= 6; ++e) {
    auto ex = static_cast<Expression>(e);
    compareGolden(ERIFACE_GOLDEN_DIR, std::string(expressionName(ex)), renderBgr(expressionFaps(ex, 63)));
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

// ---- the installer's debug overlay -----------------------------------------------------

namespace {

struct OverlayScene {
  EriModel model = readModelFile(ERIFACE_DEFAULT_MODEL);
  cv::Mat camera;
  Box box;
  EyePair eyes;
  std::vector<int16_t> eri;
  FapFrame faps;
  std::vector<int> list;
};

// A synthetic person (tests/data/overlay: `eriface synth --seed 5`, a neutral frame and one
// of disgust) through the real canonical warp, ERI and engine.
OverlayScene& overlayScene() {
  static OverlayScene s = [] {
    OverlayScene o;
    const std::string dir = std::string(ERIFACE_TEST_DATA) + "/overlay/";
    std::ifstream in(dir + "meta.json");
    const nlohmann::json meta = nlohmann::json::parse(in);
    auto eyesOf = [](const nlohmann::json& f) {
      return EyePair{f["eye_left"][0], f["eye_left"][1], f["eye_right"][0], f["eye_right"][1]};
    };
    const CanonicalGeometry& g = o.model.geometry;
    const cv::Mat neutral = cv::imread(dir + "neutral.png", cv::IMREAD_GRAYSCALE);
    o.camera = cv::imread(dir + "expression.png", cv::IMREAD_GRAYSCALE);
    FrameInput input(o.model);
    NeutralAccumulator acc(g, input.patchPixels());
    const EyePair ne = eyesOf(meta["frames"]["neutral"]);
    input.warp({neutral.data, neutral.cols, neutral.rows, neutral.cols}, similarityFor(g, ne));
    for (int i = 0; i < 4; ++i) acc.add(input.canonical(), input.patch());
    const NeutralRecord rec = acc.finish(4, o.model.mask);
    input.setNeutral(rec);
    const nlohmann::json& ex = meta["frames"]["expression"];
    o.eyes = eyesOf(ex);
    o.box = {static_cast<int>(ex["face_box"][0]), static_cast<int>(ex["face_box"][1]),
             static_cast<int>(ex["face_box"][2]), static_cast<int>(ex["face_box"][3])};
    std::vector<int16_t> input0(o.model.inputSize());
    input.compute({o.camera.data, o.camera.cols, o.camera.rows, o.camera.cols}, similarityFor(g, o.eyes), input0);
    o.eri.assign(input0.begin(),
                 input0.begin() + static_cast<std::ptrdiff_t>(o.model.mask.size()));  // the overlay shows the ERI
    EriEngine engine(o.model);
    o.list = o.model.faps();
    std::vector<float> est(o.list.size());
    engine.estimate(input0, est);
    for (size_t k = 0; k < o.list.size(); ++k) o.faps.set(o.list[k], std::round(est[k]));
    return o;
  }();
  return s;
}

OverlayFrame overlayFrame(const OverlayScene& s) {
  OverlayFrame f;
  f.camera = s.camera.data;
  f.cameraW = s.camera.cols;
  f.cameraH = s.camera.rows;
  f.face = true;
  f.box = s.box;
  f.eyes = s.eyes;
  f.eri = s.eri.data();
  f.faps = &s.faps;
  f.fapList = s.list;
  f.estimated = true;
  f.fps = 24.0;
  f.latencyP50Ms = 25;
  f.latencyP99Ms = 36;
  f.faceState = "tracking";
  f.calibration = "calibrated";
  return f;
}

AvatarView& bigView() {
  static AvatarView v(AvatarParams{}, 640, 480, 2);
  return v;
}

cv::Mat toBgr(const uint8_t* rgba, int w, int h) {
  cv::Mat bgr;
  cv::cvtColor(cv::Mat(h, w, CV_8UC4, const_cast<uint8_t*>(rgba)), bgr, cv::COLOR_RGBA2BGR);
  return bgr;
}

}  // namespace

TEST(Overlay, GoldenOverTheAvatar) {
  OverlayScene& s = overlayScene();
  DebugOverlay overlay(640, 480, s.model.geometry, s.model.mask);
  overlay.paint(overlayFrame(s));
  bigView().render(s.faps, {}, overlay.rgba());
  compareGolden(ERIFACE_GOLDEN_DIR, "overlay", toBgr(bigView().rgba().data(), 640, 480));
}

TEST(Overlay, ShowsWhatItIsGiven) {
  OverlayScene& s = overlayScene();
  DebugOverlay overlay(640, 480, s.model.geometry, s.model.mask);
  OverlayFrame f = overlayFrame(s);
  overlay.paint(f);
  const cv::Mat layer(480, 640, CV_8UC4, const_cast<uint8_t*>(overlay.rgba()));
  // The camera picture at the top left, scaled by 1 (320 x 240 into half of 640 x 480).
  EXPECT_EQ(layer.at<cv::Vec4b>(100, 30)[0], s.camera.at<uint8_t>(100 - 6, 30 - 6));
  // The face box's top edge in green.
  const cv::Vec4b edge = layer.at<cv::Vec4b>(6 + s.box.y, 6 + s.box.x + s.box.width / 2);
  EXPECT_GT(edge[1], 200);
  EXPECT_LT(edge[0], 100);
  // An eye centre in red.
  const cv::Vec4b eye = layer.at<cv::Vec4b>(6 + static_cast<int>(std::lround(s.eyes.leftY)),
                                            6 + static_cast<int>(std::lround(s.eyes.leftX)));
  EXPECT_GT(eye[0], 200);
  EXPECT_LT(eye[1], 100);
  // Transparent where nothing is drawn (between the panels).
  EXPECT_EQ(layer.at<cv::Vec4b>(440, 330)[3], 0);
  // No camera: a red band, and no face box.
  f.cameraLost = true;
  overlay.paint(f);
  const cv::Vec4b band = layer.at<cv::Vec4b>(6 + 120 - 8, 20);
  EXPECT_GT(band[0], 100);
  EXPECT_EQ(band[1], 0);
  const cv::Vec4b noBox = layer.at<cv::Vec4b>(6 + s.box.y, 6 + s.box.x + s.box.width / 2);
  EXPECT_LT(noBox[1] - noBox[0], 30) << "no face box while the camera is lost";
}

TEST(Overlay, PaintingAndDrawingAllocateNothing) {
  OverlayScene& s = overlayScene();
  DebugOverlay overlay(640, 480, s.model.geometry, s.model.mask);
  const OverlayFrame f = overlayFrame(s);
  // Warm-up: llvmpipe compiles a shader variant for each new combination of GL state.
  for (int i = 0; i < 3; ++i) {
    overlay.paint(f);
    bigView().render(s.faps, {}, overlay.rgba());
    bigView().render(s.faps, {}, nullptr);
  }
  test::AllocationScope scope;
  for (int i = 0; i < 3; ++i) overlay.paint(f);
  EXPECT_EQ(scope.count(), 0u) << "painting";
  test::AllocationScope drawing;
  for (int i = 0; i < 3; ++i) bigView().render(s.faps, {}, overlay.rgba());
  EXPECT_EQ(drawing.count(), 0u) << "drawing the avatar and the layer";
  test::AllocationScope plain;
  for (int i = 0; i < 3; ++i) bigView().render(s.faps, {}, nullptr);
  EXPECT_EQ(plain.count(), 0u) << "drawing the avatar alone";
}

TEST(Overlay, AnUnchangedLayerIsNotUploadedAgain) {
  OverlayScene& s = overlayScene();
  DebugOverlay layer(640, 480, s.model.geometry, s.model.mask);
  layer.paintCaption("calibrated");
  bigView().render(FapFrame{}, {}, layer.rgba(), true);
  const cv::Mat first = toBgr(bigView().rgba().data(), 640, 480).clone();
  layer.paintCaption("look at the camera and keep still");
  bigView().render(FapFrame{}, {}, layer.rgba(), false);  // the texture keeps "calibrated"
  EXPECT_EQ(cv::norm(first, toBgr(bigView().rgba().data(), 640, 480), cv::NORM_INF), 0.0);
  bigView().render(FapFrame{}, {}, layer.rgba(), true);
  EXPECT_GT(cv::norm(first, toBgr(bigView().rgba().data(), 640, 480), cv::NORM_INF), 100.0);
}

// Synthetic camera: environment from the seed, rendering, compositing, blur and noise.
#include "synth/synth_camera.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "util/rng.hpp"

namespace eriface {
namespace {

cv::Mat makeBackground(Rng& r) {
  cv::Mat bg(SynthCamera::kHeight, SynthCamera::kWidth, CV_32FC3);
  cv::Vec3f a(static_cast<float>(r.uniform(0.1, 0.9)), static_cast<float>(r.uniform(0.1, 0.9)),
              static_cast<float>(r.uniform(0.1, 0.9)));
  cv::Vec3f b(static_cast<float>(r.uniform(0.1, 0.9)), static_cast<float>(r.uniform(0.1, 0.9)),
              static_cast<float>(r.uniform(0.1, 0.9)));
  const double angle = r.uniform(0, 6.283185307);
  const float cx = static_cast<float>(std::cos(angle)), cy = static_cast<float>(std::sin(angle));
  for (int y = 0; y < bg.rows; ++y)
    for (int x = 0; x < bg.cols; ++x) {
      float t = 0.5f + 0.5f * ((x / 320.0f - 0.5f) * cx + (y / 240.0f - 0.5f) * cy);
      bg.at<cv::Vec3f>(y, x) = a * (1 - t) + b * t;
    }
  // Furniture-like shapes: rectangles and ellipses, softened.
  const int shapes = r.uniformInt(2, 7);
  for (int s = 0; s < shapes; ++s) {
    cv::Scalar c(r.uniform(0.05, 0.95), r.uniform(0.05, 0.95), r.uniform(0.05, 0.95));
    cv::Point p0(r.uniformInt(-40, 320), r.uniformInt(-40, 240));
    cv::Size sz(r.uniformInt(20, 160), r.uniformInt(20, 160));
    if (r.uniform() < 0.6)
      cv::rectangle(bg, cv::Rect(p0, sz), c, cv::FILLED, cv::LINE_AA);
    else
      cv::ellipse(bg, p0, sz / 2, r.uniform(0, 180), 0, 360, c, cv::FILLED, cv::LINE_AA);
  }
  cv::GaussianBlur(bg, bg, cv::Size(0, 0), r.uniform(1.0, 4.0));
  return bg;
}

}  // namespace

SynthCamera::SynthCamera(uint32_t seed, int frames) : SynthCamera(seed, synthPerformance(seed, frames, kFps)) {}

SynthCamera::SynthCamera(uint32_t seed, std::vector<SynthFrame> script)
    : seed_(seed), identity_(randomIdentity(seed)), script_(std::move(script)), view_(identity_, kWidth, kHeight, 2) {
  Rng r(seed, 3);
  // Light: a key light from the front hemisphere, its colour from warm to cool.
  const double az = r.uniform(-55, 55) * 3.14159265 / 180, el = r.uniform(5, 55) * 3.14159265 / 180;
  view_.lighting.keyDir = {static_cast<float>(std::sin(az) * std::cos(el)), static_cast<float>(std::sin(el)),
                           static_cast<float>(std::cos(az) * std::cos(el))};
  const float warm = static_cast<float>(r.uniform(-1, 1)), k = static_cast<float>(r.uniform(0.75, 1.1));
  view_.lighting.key = {k * (0.95f + 0.05f * warm), k * 0.92f, k * (0.88f - 0.1f * warm)};
  const float fill = static_cast<float>(r.uniform(0.15, 0.4));
  view_.lighting.fillDir = {static_cast<float>(-std::sin(az)), 0.1f, 0.7f};
  view_.lighting.fill = {fill * 0.95f, fill, fill * 1.05f};
  const float amb = static_cast<float>(r.uniform(0.12, 0.28));
  view_.lighting.ambient = {amb, amb, amb * 1.03f};
  // Camera: the face fills about 35-55 % of the frame height.
  const float dist = static_cast<float>(r.uniform(60, 86));
  view_.camera.fovYDeg = 27.0f;
  const float ox = static_cast<float>(r.uniform(-3, 3)), oy = static_cast<float>(r.uniform(-4, 1));
  view_.camera.eye = {ox, oy - 1.0f, dist};
  view_.camera.target = {ox, oy - 1.0f, 0};
  background_ = makeBackground(r);
  noiseSigma_ = r.uniform(1.0, 4.0);
  exposureTarget_ = r.uniform(0.38, 0.58);
  blurSigma_ = r.uniform(0.0, 0.8);
  composite_.create(kHeight, kWidth, CV_32FC3);
}

const SynthCamera::Frame& SynthCamera::render(int i, cv::Mat& bgr) {
  const SynthFrame& sf = script_[static_cast<size_t>(i) % script_.size()];
  view_.render(sf.fap, sf.translation);
  cv::Mat rgba(kHeight, kWidth, CV_8UC4, const_cast<uint8_t*>(view_.rgba().data()));
  // Composite over the background using the rendered alpha.
  rgba.convertTo(avatar_, CV_32FC4, 1.0 / 255);
  cv::Mat& out = composite_;  // allocated once, in the constructor
  for (int y = 0; y < kHeight; ++y) {
    const cv::Vec4f* a = avatar_.ptr<cv::Vec4f>(y);
    const cv::Vec3f* b = background_.ptr<cv::Vec3f>(y);
    cv::Vec3f* o = out.ptr<cv::Vec3f>(y);
    for (int x = 0; x < kWidth; ++x) {
      const float al = a[x][3];
      // RGBA from GL to BGR.
      o[x] = cv::Vec3f(a[x][2], a[x][1], a[x][0]) * al + b[x] * (1 - al);
    }
  }
  // Auto exposure, as a camera does it: on the first frame rendered, the gain that brings
  // the face's mean luminance to the target; kept for the whole sequence.
  if (gain_ == 0) {
    double sum = 0, n = 0;
    for (int y = 0; y < kHeight; ++y) {
      const cv::Vec4f* a = avatar_.ptr<cv::Vec4f>(y);
      for (int x = 0; x < kWidth; ++x)
        if (a[x][3] > 0.5f) {
          sum += 0.299 * a[x][0] + 0.587 * a[x][1] + 0.114 * a[x][2];
          n += 1;
        }
    }
    gain_ = n > 0 && sum > 0 ? std::clamp(exposureTarget_ / (sum / n), 0.7, 2.5) : 1.0;
  }
  out *= gain_;
  if (blurSigma_ > 0.05) cv::GaussianBlur(out, out, cv::Size(0, 0), blurSigma_);
  Rng nr(static_cast<uint64_t>(seed_) * 1000003u + static_cast<uint64_t>(i), 4);
  const float s = static_cast<float>(noiseSigma_ / 255.0);
  for (int y = 0; y < kHeight; ++y) {
    cv::Vec3f* o = out.ptr<cv::Vec3f>(y);
    for (int x = 0; x < kWidth; ++x) {
      const float lum = s * static_cast<float>(nr.normal());
      for (int c = 0; c < 3; ++c) o[x][c] += lum + 0.4f * s * static_cast<float>(nr.normal());
    }
  }
  out.convertTo(bgr, CV_8UC3, 255.0);

  // Truth.
  current_.fap = sf.fap;
  current_.label = sf.label;
  const Avatar& av = view_.avatar();
  // Eye centres are the pupils (FDPs 3.5 and 3.6), where an eye locator finds them.
  auto eye = [&](FdpId pupil, std::array<float, 2>& px) { view_.project(av.fdpPosition(pupil), px[0], px[1]); };
  eye({3, 5}, current_.eyeLeft);
  eye({3, 6}, current_.eyeRight);
  const float dx = current_.eyeLeft[0] - current_.eyeRight[0], dy = current_.eyeLeft[1] - current_.eyeRight[1];
  const float ed = std::sqrt(dx * dx + dy * dy);
  const float side = 1.6f * ed;
  const float mx = 0.5f * (current_.eyeLeft[0] + current_.eyeRight[0]);
  const float my = 0.5f * (current_.eyeLeft[1] + current_.eyeRight[1]);
  current_.faceBox = {mx - 0.5f * side, my - 0.57f * ed, side, side};
  return current_;
}

nlohmann::json SynthCamera::describe() const {
  const AvatarParams& p = identity_;
  auto rgb = [](Rgb c) { return nlohmann::json::array({c.r, c.g, c.b}); };
  nlohmann::json j;
  j["seed"] = seed_;
  j["width"] = kWidth;
  j["height"] = kHeight;
  j["fps"] = kFps;
  j["identity"] = {{"head_half_width_cm", p.headHalfWidth},
                   {"head_half_height_cm", p.headHalfHeight},
                   {"head_half_depth_cm", p.headHalfDepth},
                   {"jaw_width", p.jawWidth},
                   {"eye_separation_cm", p.eyeSeparation},
                   {"eye_width_cm", p.eyeWidth},
                   {"iris_diameter_cm", p.irisDiameter},
                   {"eye_nose_cm", p.eyeNose},
                   {"mouth_nose_cm", p.mouthNose},
                   {"mouth_width_cm", p.mouthWidth},
                   {"chin_length_cm", p.chinLength},
                   {"nose_width", p.noseWidth},
                   {"nose_height", p.noseHeight},
                   {"lip_fullness", p.lipFullness},
                   {"brow_thickness_cm", p.browThickness},
                   {"brow_height_cm", p.browHeight},
                   {"hairline_cm", p.hairline},
                   {"hair_volume_cm", p.hairVolume},
                   {"skin", rgb(p.skin)},
                   {"lip", rgb(p.lip)},
                   {"hair", rgb(p.hair)},
                   {"brow", rgb(p.brow)},
                   {"iris", rgb(p.iris)},
                   {"skin_noise", p.skinNoise}};
  const Lighting& l = view_.lighting;
  j["environment"] = {{"key_dir", {l.keyDir.x, l.keyDir.y, l.keyDir.z}},
                      {"key", rgb(l.key)},
                      {"fill", rgb(l.fill)},
                      {"ambient", rgb(l.ambient)},
                      {"camera_distance_cm", view_.camera.eye.z},
                      {"noise_sigma", noiseSigma_},
                      {"blur_sigma", blurSigma_},
                      {"exposure_target", exposureTarget_}};
  return j;
}

}  // namespace eriface

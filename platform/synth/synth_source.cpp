#include "synth/synth_source.hpp"

#include <chrono>
#include <opencv2/imgproc.hpp>
#include <thread>

#include "synth/synth_camera.hpp"

namespace eriface {

SynthSource::SynthSource(uint32_t seed, int frames, const std::function<void(int, int)>& progress)
    : SynthSource(seed, synthPerformance(seed, frames <= 0 ? 1200 : frames, SynthCamera::kFps), progress) {}

SynthSource::SynthSource(uint32_t seed, std::vector<SynthFrame> script, const std::function<void(int, int)>& progress)
    : seed_(seed) {
  const int frames = static_cast<int>(script.size());
  SynthCamera cam(seed, std::move(script));
  cv::Mat bgr, grey;
  frames_.reserve(static_cast<size_t>(frames));
  truth_.reserve(static_cast<size_t>(frames));
  for (int i = 0; i < frames; ++i) {
    const auto& f = cam.render(i, bgr);
    cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
    frames_.emplace_back(grey.data, grey.data + grey.total());
    truth_.push_back(f.fap);
    if (progress && (i % 48 == 0 || i + 1 == frames)) progress(i + 1, frames);
  }
}

int SynthSource::width() const { return SynthCamera::kWidth; }
int SynthSource::height() const { return SynthCamera::kHeight; }
double SynthSource::fps() const { return SynthCamera::kFps; }
std::string SynthSource::describe() const {
  return "synth:seed=" + std::to_string(seed_) + " (320x240, 24 fps, " + std::to_string(frames_.size()) +
         " frames rendered at start-up)";
}

ReadStatus SynthSource::read(GreyFrame& out) {
  if (n_ == 0) start_ = monotonicNs();
  const int64_t due = start_ + static_cast<int64_t>(static_cast<double>(n_) * 1e9 / SynthCamera::kFps);
  const int64_t now = monotonicNs();
  if (due > now) std::this_thread::sleep_for(std::chrono::nanoseconds(due - now));
  const size_t i = static_cast<size_t>(n_ % frames_.size());
  std::copy(frames_[i].begin(), frames_[i].end(), out.pixels.begin());
  out.width = SynthCamera::kWidth;
  out.height = SynthCamera::kHeight;
  out.sequence = n_++;
  out.captureNs = monotonicNs();
  out.timeNs = out.captureNs;  // a live source: its frames' time is when they were taken
  out.truthIndex = static_cast<int>(i);
  return ReadStatus::Frame;
}

}  // namespace eriface

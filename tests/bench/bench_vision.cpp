// Per-call cost of the vision stage's parts on the synthetic camera's frames (a developer's
// tool beside `eriface-tools bench`, which reports the same stages in one run for the
// README): the eye locator, the registration to the neutral, the tracker, the flow and the
// engine's SVR. Google Benchmark repeats each until its time is stable. The model is the
// default one, or the file ERIFACE_BENCH_MODEL names.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <opencv2/imgproc.hpp>

#include "cascade/cascade_file.hpp"
#include "detect/face_aligner.hpp"
#include "eri/engine.hpp"
#include "eri/frame_input.hpp"
#include "synth/synth_camera.hpp"

using namespace eriface;

namespace {

// Frames of synthetic person 1 with their oracle eyes, the default model and its neutral.
struct Fixture {
  static constexpr int kFrames = 48;
  EriModel model =
      readModelFile(std::getenv("ERIFACE_BENCH_MODEL") ? std::getenv("ERIFACE_BENCH_MODEL") : ERIFACE_DEFAULT_MODEL);
  LbpCascade cascade = loadLbpCascade(kDefaultFaceCascade);
  std::vector<cv::Mat> grey = std::vector<cv::Mat>(kFrames);
  std::vector<EyePair> eyes = std::vector<EyePair>(kFrames);
  std::vector<Box> boxes = std::vector<Box>(kFrames);
  NeutralRecord neutral;
  Fixture() {
    SynthCamera cam(1, kFrames);
    cv::Mat bgr;
    for (int i = 0; i < kFrames; ++i) {
      const auto& f = cam.render(i, bgr);
      cv::cvtColor(bgr, grey[static_cast<size_t>(i)], cv::COLOR_BGR2GRAY);
      eyes[static_cast<size_t>(i)] = {f.eyeLeft[0], f.eyeLeft[1], f.eyeRight[0], f.eyeRight[1]};
    }
    FrameInput in(model);
    NeutralAccumulator acc(model.geometry, in.patchPixels());
    for (int i = 0; i < 24; ++i) {
      in.warp(view(i), similarityFor(model.geometry, eyes[static_cast<size_t>(i)]));
      acc.add(in.canonical(), in.patch());
    }
    neutral = acc.finish(24, model.mask);
    FaceTracker t(cascade, SynthCamera::kWidth, SynthCamera::kHeight);
    for (int i = 0; i < kFrames; ++i) boxes[static_cast<size_t>(i)] = t.update(view(i)).box;
  }
  GreyView view(int i) const {
    const cv::Mat& im = grey[static_cast<size_t>(i % kFrames)];
    return GreyView{im.data, im.cols, im.rows, static_cast<int>(im.step)};
  }
};

const Fixture& fixture() {
  static const Fixture f;
  return f;
}

void BM_EyeLocator(benchmark::State& state) {
  const Fixture& f = fixture();
  EyeLocator eyes;
  int i = 0;
  for (auto _ : state) {
    const EyeEstimate e = eyes.locate(f.view(i), f.boxes[static_cast<size_t>(i % Fixture::kFrames)]);
    benchmark::DoNotOptimize(e);
    ++i;
  }
}
BENCHMARK(BM_EyeLocator)->Unit(benchmark::kMicrosecond);

void BM_Registration(benchmark::State& state) {
  const Fixture& f = fixture();
  NeutralRegistration reg(f.model.geometry);
  reg.setReference(f.neutral);
  int i = 0;
  long iterations = 0;
  for (auto _ : state) {
    const Affine start = similarityFor(f.model.geometry, f.eyes[static_cast<size_t>(i % Fixture::kFrames)]);
    const RegistrationResult r = reg.refine(f.view(i), start);
    iterations += r.iterations;
    benchmark::DoNotOptimize(r);
    ++i;
  }
  state.counters["iterations"] =
      benchmark::Counter(static_cast<double>(iterations), benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_Registration)->Unit(benchmark::kMicrosecond);

void BM_Tracker(benchmark::State& state) {
  const Fixture& f = fixture();
  FaceTracker t(f.cascade, SynthCamera::kWidth, SynthCamera::kHeight);
  int i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(t.update(f.view(i++)));
}
BENCHMARK(BM_Tracker)->Unit(benchmark::kMicrosecond);

void BM_Aligner(benchmark::State& state) {
  const Fixture& f = fixture();
  FaceAligner a(f.cascade, f.model.geometry, SynthCamera::kWidth, SynthCamera::kHeight);
  a.setReference(f.neutral);
  int i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(a.align(f.view(i++)));
  state.counters["followed"] = static_cast<double>(a.followed()) / i;
}
BENCHMARK(BM_Aligner)->Unit(benchmark::kMicrosecond);

void BM_FrameInput(benchmark::State& state) {
  const Fixture& f = fixture();
  FrameInput in(f.model);
  in.setNeutral(f.neutral);
  std::vector<int16_t> out(in.inputSize());
  int i = 0;
  for (auto _ : state) {
    in.compute(f.view(i), similarityFor(f.model.geometry, f.eyes[static_cast<size_t>(i % Fixture::kFrames)]), out);
    benchmark::DoNotOptimize(out.data());
    ++i;
  }
}
BENCHMARK(BM_FrameInput)->Unit(benchmark::kMicrosecond);

void BM_Engine(benchmark::State& state) {
  const Fixture& f = fixture();
  FrameInput in(f.model);
  in.setNeutral(f.neutral);
  EriEngine engine(f.model);
  std::vector<std::vector<int16_t>> inputs(Fixture::kFrames, std::vector<int16_t>(in.inputSize()));
  for (int i = 0; i < Fixture::kFrames; ++i)
    in.compute(f.view(i), similarityFor(f.model.geometry, f.eyes[static_cast<size_t>(i)]),
               inputs[static_cast<size_t>(i)]);
  std::vector<float> faps(f.model.faps().size());
  int i = 0;
  for (auto _ : state) {
    engine.estimate(inputs[static_cast<size_t>(i++ % Fixture::kFrames)], faps);
    benchmark::DoNotOptimize(faps.data());
  }
}
BENCHMARK(BM_Engine)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();

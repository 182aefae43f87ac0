// `eriface bench`: per-frame cost of the ERI engine's stages, fixed point against the float
// references measured in the same run (Eigen for the projection, libsvm's svm_predict for
// the SVR), on synthetic 320x240 frames.
#include <libsvm/svm.h>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>
#include <opencv2/video/tracking.hpp>

#include "cli_error.hpp"
#include "commands.hpp"
#include "config.hpp"
#include "eri/eri.hpp"
#include "eri/frame_input.hpp"
#include "eri/engine.hpp"
#include "pipeline/vision_stage.hpp"
#include "cascade/cascade_file.hpp"
#include "detect/face_aligner.hpp"
#include "render/avatar_view.hpp"
#include "synth/synth_camera.hpp"

namespace eriface {
namespace {

using Clock = std::chrono::steady_clock;

// Median over `reps` repetitions of the mean per-call cost of fn over all frames, in us.
template <class F>
double perFrameUs(int frames, int reps, F&& fn) {
  std::vector<double> t;
  for (int r = 0; r < reps; ++r) {
    const auto t0 = Clock::now();
    for (int i = 0; i < frames; ++i) fn(i);
    t.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count() / frames);
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

// libsvm models rebuilt from the .erim (dequantised), one per FAP, sharing the nodes.
struct LibsvmBank {
  std::vector<std::vector<svm_node>> nodes;
  std::vector<svm_node*> sv;
  std::vector<std::vector<double>> coef;
  std::vector<double*> coefPtr;
  std::vector<double> rho;
  std::vector<svm_model> models;
  std::vector<int> counts;
  explicit LibsvmBank(const EriModel& m) {
    size_t nf = 0;
    for (const auto& g : m.groups) nf += g.faps.size();
    models.reserve(nf);
    coef.reserve(nf);
    coefPtr.reserve(nf);
    rho.reserve(nf);
    counts.reserve(nf);
    for (const auto& g : m.groups) {
      const size_t base = sv.size();
      const int F = g.featureCount;
      for (int s = 0; s < g.count; ++s) {
        std::vector<svm_node> n(static_cast<size_t>(F) + 1);
        for (int j = 0; j < F; ++j) n[static_cast<size_t>(j)] = {j + 1, g.svQ10[static_cast<size_t>(s) * F + j] / 1024.0};
        n[static_cast<size_t>(F)] = {-1, 0};
        nodes.push_back(std::move(n));
      }
      for (int s = 0; s < g.count; ++s) sv.push_back(nullptr);
      for (const auto& f : g.faps) {
        coef.emplace_back(static_cast<size_t>(g.count));
        for (int s = 0; s < g.count; ++s) coef.back()[static_cast<size_t>(s)] = f.coefQ[static_cast<size_t>(s)] * static_cast<double>(f.coefScale);
        coefPtr.push_back(coef.back().data());
        rho.push_back(-f.bias);
        counts.push_back(g.count);
        svm_model sm{};
        sm.param.svm_type = EPSILON_SVR;
        sm.param.kernel_type = RBF;
        sm.param.gamma = g.gamma;
        sm.nr_class = 2;
        sm.l = g.count;
        sm.SV = reinterpret_cast<svm_node**>(base);  // fixed up below
        sm.sv_coef = nullptr;
        sm.rho = nullptr;
        models.push_back(sm);
      }
    }
    for (size_t i = 0; i < nodes.size(); ++i) sv[i] = nodes[i].data();
    for (size_t k = 0; k < models.size(); ++k) {
      models[k].SV = sv.data() + reinterpret_cast<size_t>(models[k].SV);
      models[k].sv_coef = &coefPtr[k];
      models[k].rho = &rho[k];
    }
  }
};

}  // namespace

int runBench(const BenchOptions& o) {
  const EriModel m = readModelFile(o.model.empty() ? defaultModelPath() : o.model);
  const CanonicalGeometry& g = m.geometry;
  const int frames = 48;
  // Frames and their oracle eyes from the synthetic camera.
  SynthCamera cam(1, frames);
  std::vector<cv::Mat> grey(frames);
  std::vector<EyePair> eyes(frames);
  cv::Mat bgr;
  for (int i = 0; i < frames; ++i) {
    const auto& f = cam.render(i, bgr);
    cv::cvtColor(bgr, grey[static_cast<size_t>(i)], cv::COLOR_BGR2GRAY);
    eyes[static_cast<size_t>(i)] = {f.eyeLeft[0], f.eyeLeft[1], f.eyeRight[0], f.eyeRight[1]};
  }
  // Neutral from the opening frames, both paths.
  FrameInput input(m);
  NeutralAccumulator acc(g, input.patchPixels());
  std::vector<uint8_t> canon(static_cast<size_t>(g.width * g.height));
  std::vector<float> canonF(canon.size()), neutralF(canon.size(), 0.0f);
  auto view = [&](int i) {
    const cv::Mat& im = grey[static_cast<size_t>(i)];
    return GreyView{im.data, im.cols, im.rows, static_cast<int>(im.step)};
  };
  for (int i = 0; i < 24; ++i) {
    input.warp(view(i), similarityFor(g, eyes[static_cast<size_t>(i)]));
    acc.add(input.canonical(), input.patch());
    warpToCanonicalFloat(view(i), similarityFor(g, eyes[static_cast<size_t>(i)]), g, canonF);
    for (size_t k = 0; k < canonF.size(); ++k) neutralF[k] += canonF[k] / 24.0f;
  }
  const NeutralRecord rec = acc.finish(24, m.mask);
  input.setNeutral(rec);
  // P: the projection's input (mask pixels, then the flow features); E: the ERI's part.
  const size_t P = m.inputSize(), E = m.mask.size(), J = static_cast<size_t>(m.basis.count), F = m.faps().size();
  std::vector<uint16_t> smooth(canon.size());
  std::vector<std::vector<int16_t>> eri(frames, std::vector<int16_t>(P));
  std::vector<std::vector<float>> eriF(frames, std::vector<float>(P));
  std::vector<std::vector<int16_t>> z(frames, std::vector<int16_t>(J));
  std::vector<float> faps(F);
  EriEngine engine(m);
  const int reps = o.reps;

  const double warpEriFixed = perFrameUs(frames, reps, [&](int i) {
    warpToCanonical(view(i), similarityFor(g, eyes[static_cast<size_t>(i)]), g, canon);
    computeEri(canon, rec, m.mask, smooth, std::span<int16_t>(eri[static_cast<size_t>(i)]).first(E));
  });
  const double warpEriFloat = perFrameUs(frames, reps, [&](int i) {
    warpToCanonicalFloat(view(i), similarityFor(g, eyes[static_cast<size_t>(i)]), g, canonF);
    computeEriFloat(canonF, neutralF, g, m.mask, std::span<float>(eriF[static_cast<size_t>(i)]).first(E));
  });
  // The mouth's flow (a float kernel on both paths): the patch warp, our allocation-free
  // polynomial-expansion flow and the pooled features, against OpenCV's
  // calcOpticalFlowFarneback with the same parameters on the same patches.
  double flowUs = 0, flowOpencvUs = 0;
  if (m.hasFlow()) {
    const FlowPatch& fp = m.flow;
    std::vector<int16_t> whole(P);
    flowUs = perFrameUs(frames, reps, [&](int i) {
      input.compute(view(i), similarityFor(g, eyes[static_cast<size_t>(i)]), whole);
      std::copy(whole.begin() + static_cast<std::ptrdiff_t>(E), whole.end(), eri[static_cast<size_t>(i)].begin() + static_cast<std::ptrdiff_t>(E));
    });
    // FrameInput also warps the canonical face and computes its ERI (timed above): the
    // flow's own share is the rest.
    flowUs = std::max(0.0, flowUs - warpEriFixed);
    for (int i = 0; i < frames; ++i)
      for (size_t k = E; k < P; ++k) eriF[static_cast<size_t>(i)][k] = eri[static_cast<size_t>(i)][k] / static_cast<float>(kFlowOne);
    const cv::Mat ref(fp.height, fp.width, CV_8U, const_cast<uint8_t*>(rec.flowReference.data()));
    std::vector<cv::Mat> patches(frames);
    for (int i = 0; i < frames; ++i) {
      input.warp(view(i), similarityFor(g, eyes[static_cast<size_t>(i)]));
      cv::Mat(fp.height, fp.width, CV_8U, const_cast<uint8_t*>(input.patch().data())).copyTo(patches[static_cast<size_t>(i)]);
    }
    cv::Mat ocvFlow;
    const int threadsBefore = cv::getNumThreads();
    cv::setNumThreads(1);
    flowOpencvUs = perFrameUs(frames, reps, [&](int i) {
      cv::calcOpticalFlowFarneback(ref, patches[static_cast<size_t>(i)], ocvFlow, 0.5, fp.params.levels,
                                   fp.params.window, fp.params.iterations, 2 * fp.params.polyRadius + 1,
                                   fp.params.polySigma, 0);
    });
    cv::setNumThreads(threadsBefore);
  }
  const double projFixed = perFrameUs(frames, reps, [&](int i) { engine.project(eri[static_cast<size_t>(i)], z[static_cast<size_t>(i)]); });
  // Eigen: dense float J x P basis times the centred ERI.
  Eigen::MatrixXf B(J, P);
  Eigen::VectorXf psi(P), invSigma(J);
  for (size_t j = 0; j < J; ++j) {
    for (size_t k = 0; k < P; ++k) B(static_cast<Eigen::Index>(j), static_cast<Eigen::Index>(k)) = m.basis.basisQ14[j * P + k] * m.basis.basisScale[j];
    invSigma[static_cast<Eigen::Index>(j)] = 1.0f / m.basis.sigma[j];
  }
  for (size_t k = 0; k < P; ++k) psi[static_cast<Eigen::Index>(k)] = m.basis.psiQ12[k] / (k < E ? 4096.0f : static_cast<float>(kFlowOne));
  Eigen::VectorXf zf(J);
  const double projEigen = perFrameUs(frames, reps, [&](int i) {
    Eigen::Map<const Eigen::VectorXf> e(eriF[static_cast<size_t>(i)].data(), static_cast<Eigen::Index>(P));
    zf.noalias() = B * (e - psi);
    zf.array() *= invSigma.array();
  });
  const double svrFixed = perFrameUs(frames, reps, [&](int i) { engine.predict(z[static_cast<size_t>(i)], faps); });
  LibsvmBank bank(m);
  // Per model, the node list starts at its group's first feature (libsvm indices are
  // renumbered from 1 within the slice).
  std::vector<int> modelGroup;
  for (size_t gi = 0; gi < m.groups.size(); ++gi)
    for (size_t k = 0; k < m.groups[gi].faps.size(); ++k) modelGroup.push_back(static_cast<int>(gi));
  std::vector<std::vector<std::vector<svm_node>>> zg(m.groups.size(), std::vector<std::vector<svm_node>>(frames));
  for (size_t gi = 0; gi < m.groups.size(); ++gi)
    for (int i = 0; i < frames; ++i) {
      const auto& gr = m.groups[gi];
      auto& v = zg[gi][static_cast<size_t>(i)];
      for (int j = 0; j < gr.featureCount; ++j)
        v.push_back({j + 1, z[static_cast<size_t>(i)][static_cast<size_t>(gr.featureBegin + j)] / 4096.0});
      v.push_back({-1, 0});
    }
  double sink = 0;
  const double svrLibsvm = perFrameUs(frames, reps, [&](int i) {
    for (size_t k = 0; k < bank.models.size(); ++k)
      sink += svm_predict(&bank.models[k], zg[static_cast<size_t>(modelGroup[k])][static_cast<size_t>(i)].data());
  });
  // Agreement of the two SVR paths on these frames (sanity of the comparison).
  double worst = 0;
  for (int i = 0; i < frames; ++i) {
    engine.predict(z[static_cast<size_t>(i)], faps);
    for (size_t k = 0; k < bank.models.size(); ++k)
      worst = std::max(worst, std::fabs(svm_predict(&bank.models[k], zg[static_cast<size_t>(modelGroup[k])][static_cast<size_t>(i)].data()) - faps[k]));
  }
  const double fixedTotal = warpEriFixed + projFixed + svrFixed, floatTotal = warpEriFloat + projEigen + svrLibsvm;

  // Face detection on the same frames: core's full search, its tracking search near the
  // last face (the tracker's steady state between full searches), OpenCV's
  // detectMultiScale with its thread pool and on one thread; then the whole aligner
  // (tracker, eyes, registration to the neutral) per frame.
  const LbpCascade cascade = loadLbpCascade(kDefaultFaceCascade);
  LbpDetector det(cascade, SynthCamera::kWidth, SynthCamera::kHeight);
  std::vector<Box> boxes(static_cast<size_t>(frames));
  long windowsFull = 0, windowsTrack = 0;
  const double detectFull = perFrameUs(frames, reps, [&](int i) {
    const auto d = det.detect(view(i));
    boxes[static_cast<size_t>(i)] = d.empty() ? Box{} : d[0].box;
    windowsFull = det.windowsEvaluated();
  });
  TrackerParams tp;
  const double detectTrack = perFrameUs(frames, reps, [&](int i) {
    const Box& b = boxes[static_cast<size_t>(i > 0 ? i - 1 : 0)];
    const int mgn = static_cast<int>(tp.searchMargin * static_cast<float>(b.width));
    det.detectIn(view(i), {b.x - mgn, b.y - mgn, b.width + 2 * mgn, b.height + 2 * mgn}, tp.trackMinNeighbors,
                 static_cast<int>(static_cast<float>(b.width) / tp.scaleRange),
                 static_cast<int>(static_cast<float>(b.width) * tp.scaleRange) + 1);
    windowsTrack = det.windowsEvaluated();
  });
  cv::CascadeClassifier cc(kDefaultFaceCascade);
  std::vector<cv::Rect> ocvFaces;
  const double opencvThreads = perFrameUs(frames, reps, [&](int i) {
    cc.detectMultiScale(grey[static_cast<size_t>(i)], ocvFaces, 1.1, 3);
  });
  const int threads = cv::getNumThreads();
  cv::setNumThreads(1);
  const double opencvOne = perFrameUs(frames, reps, [&](int i) {
    cc.detectMultiScale(grey[static_cast<size_t>(i)], ocvFaces, 1.1, 3);
  });
  cv::setNumThreads(threads);
  FaceAligner aligner(cascade, g, SynthCamera::kWidth, SynthCamera::kHeight);
  aligner.setReference(rec);
  const double alignUs = perFrameUs(frames, reps, [&](int i) { aligner.align(view(i)); });
  // The whole vision stage as `eriface run`'s vision thread calls it, calibrated: alignment,
  // warp, ERI, flow, projection, SVR, smoothing. The sum of the parts above, measured as one.
  VisionStage stage(m, cascade, SynthCamera::kWidth, SynthCamera::kHeight);
  stage.adoptCalibration(rec);
  FapMessage message;
  stage.sizeMessage(message);
  int64_t frameNs = 0;
  const double stageUs = perFrameUs(frames, reps, [&](int i) {
    VisionFrame f;
    f.image = view(i);
    f.timeNs = frameNs += 41666667;
    stage.process(f, false, message);
  });
  // The render stage as `eriface run` configures it (640x480, supersampled 2x, the display's
  // 100x120 head grid), drawing the synthetic truth's FAPs.
  Config defaults;
  AvatarParams look;
  look.headRows = defaults.headRows;
  look.headCols = defaults.headCols;
  AvatarView avatar(look, defaults.width, defaults.height, 2);
  std::vector<FapFrame> shown(static_cast<size_t>(frames));
  {
    SynthCamera again(1, frames);
    cv::Mat scratch;
    for (int i = 0; i < frames; ++i) shown[static_cast<size_t>(i)] = again.render(i, scratch).fap;
  }
  avatar.render(shown[0]);
  const double renderUs = perFrameUs(frames, reps, [&](int i) { avatar.render(shown[static_cast<size_t>(i)]); });
  nlohmann::json j = {
      {"frame", "320x240 grey, canonical " + std::to_string(g.width) + "x" + std::to_string(g.height)},
      {"frames", frames},
      {"repetitions", reps},
      {"masked_pixels", E},
      {"flow_features", P - E},
      {"flow_us", flowUs},
      {"flow_opencv_us", flowOpencvUs},
      {"flow_opencv_over_ours", flowUs > 0 ? flowOpencvUs / flowUs : 0.0},
      {"eigen_eris", J},
      {"faps", F},
      {"support_vectors", m.totalSupportVectors()},
      {"warp_eri_fixed_us", warpEriFixed},
      {"warp_eri_float_us", warpEriFloat},
      {"projection_fixed_us", projFixed},
      {"projection_eigen_us", projEigen},
      {"svr_fixed_us", svrFixed},
      {"svr_libsvm_us", svrLibsvm},
      {"engine_fixed_us", fixedTotal},
      {"engine_float_us", floatTotal},
      {"float_over_fixed", floatTotal / fixedTotal},
      {"svr_max_abs_diff_fapu", worst},
      {"detect_full_us", detectFull},
      {"detect_tracking_us", detectTrack},
      {"detect_opencv_us", opencvThreads},
      {"detect_opencv_threads", threads},
      {"detect_opencv_one_thread_us", opencvOne},
      {"opencv_over_tracking", opencvThreads / detectTrack},
      {"opencv_one_thread_over_full", opencvOne / detectFull},
      {"detect_windows_full", windowsFull},
      {"detect_windows_tracking", windowsTrack},
      {"align_us", alignUs},
      {"vision_us", alignUs + fixedTotal + flowUs},
      {"vision_stage_us", stageUs},
      {"render_us", renderUs},
      {"end_to_end_us", alignUs + fixedTotal + flowUs + renderUs}};
  if (o.json) {
    std::printf("%s\n", j.dump(1).c_str());
  } else {
    std::printf("per frame (us)        fixed      float   float/fixed\n");
    std::printf("warp + ERI        %9.1f  %9.1f   %6.2f\n", warpEriFixed, warpEriFloat, warpEriFloat / warpEriFixed);
    std::printf("projection        %9.1f  %9.1f   %6.2f  (Eigen)\n", projFixed, projEigen, projEigen / projFixed);
    std::printf("SVR               %9.1f  %9.1f   %6.2f  (libsvm svm_predict)\n", svrFixed, svrLibsvm, svrLibsvm / svrFixed);
    std::printf("engine            %9.1f  %9.1f   %6.2f\n", fixedTotal, floatTotal, floatTotal / fixedTotal);
    if (m.hasFlow())
      std::printf("mouth flow        %9.1f us (patch warp, flow, features); OpenCV Farneback (1 thread) %.1f us, %.2fx\n",
                  flowUs, flowOpencvUs, flowOpencvUs / flowUs);
    std::printf("%zu masked pixels, %zu flow features, J = %zu, %zu FAPs, %zu support vectors; SVR paths agree within %.3f FAPU\n",
                E, P - E, J, F, m.totalSupportVectors(), worst);
    std::printf("face detection    %9.1f us full search (%ld windows), %.1f us tracking (%ld windows)\n", detectFull,
                windowsFull, detectTrack, windowsTrack);
    std::printf("OpenCV            %9.1f us detectMultiScale (%d threads), %.1f us on one thread\n", opencvThreads,
                threads, opencvOne);
    std::printf("                  OpenCV / tracking %.1fx; OpenCV (1 thread) / full search %.2fx\n",
                opencvThreads / detectTrack, opencvOne / detectFull);
    std::printf("aligner           %9.1f us per frame (tracker, eyes, registration); vision total %.1f us\n", alignUs,
                alignUs + fixedTotal + flowUs);
    std::printf("vision stage      %9.1f us per frame (VisionStage::process, as the vision thread runs it)\n", stageUs);
    std::printf("render            %9.1f us per frame (640x480, llvmpipe); end to end %.1f us (vision + render, one core "
                "each in the pipeline)\n",
                renderUs, alignUs + fixedTotal + flowUs + renderUs);
  }
  return sink == 12345.678 ? 1 : 0;
}

}  // namespace eriface

// `eriface bench`: per-frame cost of the ERI engine's stages, fixed point against the float
// references measured in the same run (Eigen for the projection, libsvm's svm_predict for
// the SVR), on synthetic 320x240 frames.
#include <libsvm/svm.h>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>
#include <opencv2/video/tracking.hpp>

#include "cascade/cascade_file.hpp"
#include "cli_error.hpp"
#include "commands.hpp"
#include "config.hpp"
#include "detect/face_aligner.hpp"
#include "eri/engine.hpp"
#include "eri/eri.hpp"
#include "eri/frame_input.hpp"
#include "pipeline/vision_stage.hpp"
#include "render/avatar_view.hpp"
#include "synth/synth_camera.hpp"
#include "teacher/face_mesh.hpp"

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
        for (int j = 0; j < F; ++j)
          n[static_cast<size_t>(j)] = {j + 1, g.svQ10[static_cast<size_t>(s) * F + j] / 1024.0};
        n[static_cast<size_t>(F)] = {-1, 0};
        nodes.push_back(std::move(n));
      }
      for (int s = 0; s < g.count; ++s) sv.push_back(nullptr);
      for (const auto& f : g.faps) {
        coef.emplace_back(static_cast<size_t>(g.count));
        for (int s = 0; s < g.count; ++s)
          coef.back()[static_cast<size_t>(s)] = f.coefQ[static_cast<size_t>(s)] * static_cast<double>(f.coefScale);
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

// The frames every measurement uses (the synthetic camera's, with their oracle eyes) and
// the neutral face of their opening, on the fixed-point and the float path.
struct BenchFrames {
  static constexpr int kFrames = 48;
  std::vector<cv::Mat> grey = std::vector<cv::Mat>(kFrames);
  std::vector<EyePair> eyes = std::vector<EyePair>(kFrames);
  GreyView view(int i) const {
    const cv::Mat& im = grey[static_cast<size_t>(i)];
    return GreyView{im.data, im.cols, im.rows, static_cast<int>(im.step)};
  }
};

// `eriface-tools bench`'s measurements, each one method; results() is the JSON.
class Bench {
 public:
  Bench(const EriModel& m, int reps, std::string teachers)
      : teachers_(std::move(teachers)),
        m_(m),
        g_(m.geometry),
        reps_(reps),
        input_(m),
        engine_(m),
        P(m.inputSize()),
        E(m.mask.size()),
        J(static_cast<size_t>(m.basis.count)),
        F(m.faps().size()) {
    renderFrames();
    neutral();
    canon_.resize(static_cast<size_t>(g_.width * g_.height));
    smooth_.resize(canon_.size());
    eri_.assign(kFrames, std::vector<int16_t>(P));
    eriF_.assign(kFrames, std::vector<float>(P));
    z_.assign(kFrames, std::vector<int16_t>(J));
    faps_.resize(F);
  }

  void measure() {
    warpAndEri();
    flow();
    projection();
    svr();
    detection();
    alignment();
    render();
    teachers();
  }
  nlohmann::json results() const;
  void print() const;
  double sink() const { return sink_; }

 private:
  static constexpr int kFrames = BenchFrames::kFrames;
  template <class Fn>
  double time(Fn&& fn) const {
    return perFrameUs(kFrames, reps_, std::forward<Fn>(fn));
  }
  Similarity oracle(int i) const { return similarityFor(g_, f_.eyes[static_cast<size_t>(i)]); }

  void renderFrames() {
    SynthCamera cam(1, kFrames);
    cv::Mat bgr;
    for (int i = 0; i < kFrames; ++i) {
      const auto& f = cam.render(i, bgr);
      cv::cvtColor(bgr, f_.grey[static_cast<size_t>(i)], cv::COLOR_BGR2GRAY);
      f_.eyes[static_cast<size_t>(i)] = {f.eyeLeft[0], f.eyeLeft[1], f.eyeRight[0], f.eyeRight[1]};
    }
  }
  // Neutral from the opening frames, both paths.
  void neutral() {
    NeutralAccumulator acc(g_, input_.patchPixels());
    std::vector<float> canonF(static_cast<size_t>(g_.width * g_.height));
    neutralF_.assign(canonF.size(), 0.0f);
    for (int i = 0; i < 24; ++i) {
      input_.warp(f_.view(i), oracle(i));
      acc.add(input_.canonical(), input_.patch());
      warpToCanonicalFloat(f_.view(i), oracle(i), g_, canonF);
      for (size_t k = 0; k < canonF.size(); ++k) neutralF_[k] += canonF[k] / 24.0f;
    }
    rec_ = acc.finish(24, m_.mask);
    input_.setNeutral(rec_);
  }

  void warpAndEri() {
    std::vector<float> canonF(canon_.size());
    warpEriFixed_ = time([&](int i) {
      warpToCanonical(f_.view(i), oracle(i), g_, canon_);
      computeEri(canon_, rec_, m_.mask, smooth_, std::span<int16_t>(eri_[static_cast<size_t>(i)]).first(E));
      if (m_.light != EriLight::None) light_.apply(std::span<int16_t>(eri_[static_cast<size_t>(i)]).first(E));
    });
    warpEriFloat_ = time([&](int i) {
      warpToCanonicalFloat(f_.view(i), oracle(i), g_, canonF);
      computeEriFloat(canonF, neutralF_, g_, m_.mask, std::span<float>(eriF_[static_cast<size_t>(i)]).first(E));
      if (m_.light != EriLight::None)
        EriLightNormaliser::applyFloat(g_, m_.mask, std::span<float>(eriF_[static_cast<size_t>(i)]).first(E));
    });
  }

  // The flow patches (a float kernel on both paths): the patch warps, our allocation-free
  // polynomial-expansion flow and the pooled features, against OpenCV's
  // calcOpticalFlowFarneback with the same parameters on the same patches.
  void flow() {
    if (!m_.hasFlow()) return;
    std::vector<int16_t> whole(P);
    flowUs_ = time([&](int i) {
      input_.compute(f_.view(i), oracle(i), whole);
      std::copy(whole.begin() + static_cast<std::ptrdiff_t>(E), whole.end(),
                eri_[static_cast<size_t>(i)].begin() + static_cast<std::ptrdiff_t>(E));
    });
    // FrameInput also warps the canonical face and computes its ERI (timed above): the
    // flow's own share is the rest.
    flowUs_ = std::max(0.0, flowUs_ - warpEriFixed_);
    for (int i = 0; i < kFrames; ++i)
      for (size_t k = E; k < P; ++k)
        eriF_[static_cast<size_t>(i)][k] = eri_[static_cast<size_t>(i)][k] / static_cast<float>(kFlowOne);
    const size_t K = m_.flows.size();
    std::vector<cv::Mat> refs(K);
    std::vector<std::vector<cv::Mat>> patches(K, std::vector<cv::Mat>(kFrames));
    for (size_t k = 0, at = 0; k < K; ++k) {
      const FlowPatch& fp = m_.flows[k];
      refs[k] = cv::Mat(fp.height, fp.width, CV_8U, const_cast<uint8_t*>(rec_.flowReference.data() + at));
      at += static_cast<size_t>(fp.width * fp.height);
    }
    for (int i = 0; i < kFrames; ++i) {
      input_.warp(f_.view(i), oracle(i));
      for (size_t k = 0; k < K; ++k)
        cv::Mat(m_.flows[k].height, m_.flows[k].width, CV_8U, const_cast<uint8_t*>(input_.patch(k).data()))
            .copyTo(patches[k][static_cast<size_t>(i)]);
    }
    cv::Mat ocvFlow;
    const int threadsBefore = cv::getNumThreads();
    cv::setNumThreads(1);
    flowOpencvUs_ = time([&](int i) {
      for (size_t k = 0; k < K; ++k) {
        const FlowParams& fp = m_.flows[k].params;
        cv::calcOpticalFlowFarneback(refs[k], patches[k][static_cast<size_t>(i)], ocvFlow, 0.5, fp.levels, fp.window,
                                     fp.iterations, 2 * fp.polyRadius + 1, fp.polySigma, 0);
      }
    });
    cv::setNumThreads(threadsBefore);
  }

  // The fixed-point projection, and Eigen's dense float J x P basis times the centred ERI.
  void projection() {
    projFixed_ = time([&](int i) { engine_.project(eri_[static_cast<size_t>(i)], z_[static_cast<size_t>(i)]); });
    Eigen::MatrixXf B(J, P);
    Eigen::VectorXf psi(P), invSigma(J);
    for (size_t j = 0; j < J; ++j) {
      for (size_t k = 0; k < P; ++k)
        B(static_cast<Eigen::Index>(j), static_cast<Eigen::Index>(k)) =
            m_.basis.basisQ14[j * P + k] * m_.basis.basisScale[j];
      invSigma[static_cast<Eigen::Index>(j)] = 1.0f / m_.basis.sigma[j];
    }
    for (size_t k = 0; k < P; ++k)
      psi[static_cast<Eigen::Index>(k)] = m_.basis.psiQ12[k] / (k < E ? 4096.0f : static_cast<float>(kFlowOne));
    Eigen::VectorXf zf(J);
    projEigen_ = time([&](int i) {
      Eigen::Map<const Eigen::VectorXf> e(eriF_[static_cast<size_t>(i)].data(), static_cast<Eigen::Index>(P));
      zf.noalias() = B * (e - psi);
      zf.array() *= invSigma.array();
    });
  }

  // The fixed-point SVR (with the FAPs' linear terms on the flow, when the model has them),
  // and libsvm's svm_predict over the same support vectors.
  void svr() {
    svrFixed_ = time([&](int i) {
      engine_.predict(z_[static_cast<size_t>(i)], faps_);
      engine_.addLinear(eri_[static_cast<size_t>(i)], faps_);
    });
    LibsvmBank bank(m_);
    // Per model, the node list starts at its group's first feature (libsvm indices are
    // renumbered from 1 within the slice).
    std::vector<int> modelGroup;
    for (size_t gi = 0; gi < m_.groups.size(); ++gi)
      for (size_t k = 0; k < m_.groups[gi].faps.size(); ++k) modelGroup.push_back(static_cast<int>(gi));
    std::vector<std::vector<std::vector<svm_node>>> zg(m_.groups.size(), std::vector<std::vector<svm_node>>(kFrames));
    for (size_t gi = 0; gi < m_.groups.size(); ++gi)
      for (int i = 0; i < kFrames; ++i) {
        const auto& gr = m_.groups[gi];
        auto& v = zg[gi][static_cast<size_t>(i)];
        for (int j = 0; j < gr.featureCount; ++j)
          v.push_back({j + 1, z_[static_cast<size_t>(i)][static_cast<size_t>(gr.featureBegin + j)] / 4096.0});
        v.push_back({-1, 0});
      }
    auto libsvm = [&](size_t k, int i) {
      return svm_predict(&bank.models[k], zg[static_cast<size_t>(modelGroup[k])][static_cast<size_t>(i)].data());
    };
    svrLibsvm_ = time([&](int i) {
      for (size_t k = 0; k < bank.models.size(); ++k) sink_ += libsvm(k, i);
    });
    // Agreement of the two SVR paths on these frames (sanity of the comparison).
    for (int i = 0; i < kFrames; ++i) {
      engine_.predict(z_[static_cast<size_t>(i)], faps_);
      for (size_t k = 0; k < bank.models.size(); ++k) worst_ = std::max(worst_, std::fabs(libsvm(k, i) - faps_[k]));
    }
  }

  // Face detection on the same frames: core's full search, its tracking search near the
  // last face (the tracker's steady state between full searches), OpenCV's
  // detectMultiScale with its thread pool and on one thread.
  void detection() {
    LbpDetector det(cascade_, SynthCamera::kWidth, SynthCamera::kHeight);
    std::vector<Box> boxes(static_cast<size_t>(kFrames));
    detectFull_ = time([&](int i) {
      const auto d = det.detect(f_.view(i));
      boxes[static_cast<size_t>(i)] = d.empty() ? Box{} : d[0].box;
      windowsFull_ = det.windowsEvaluated();
    });
    TrackerParams tp;
    detectTrack_ = time([&](int i) {
      const Box& b = boxes[static_cast<size_t>(i > 0 ? i - 1 : 0)];
      const int mgn = static_cast<int>(tp.searchMargin * static_cast<float>(b.width));
      det.detectIn(f_.view(i), {b.x - mgn, b.y - mgn, b.width + 2 * mgn, b.height + 2 * mgn}, tp.trackMinNeighbors,
                   static_cast<int>(static_cast<float>(b.width) / tp.scaleRange),
                   static_cast<int>(static_cast<float>(b.width) * tp.scaleRange) + 1);
      windowsTrack_ = det.windowsEvaluated();
    });
    cv::CascadeClassifier cc(kDefaultFaceCascade);
    std::vector<cv::Rect> ocvFaces;
    opencvThreads_ = time([&](int i) { cc.detectMultiScale(f_.grey[static_cast<size_t>(i)], ocvFaces, 1.1, 3); });
    threads_ = cv::getNumThreads();
    cv::setNumThreads(1);
    opencvOne_ = time([&](int i) { cc.detectMultiScale(f_.grey[static_cast<size_t>(i)], ocvFaces, 1.1, 3); });
    cv::setNumThreads(threads_);
  }

  // The whole aligner (tracker, eyes, registration to the neutral) per frame; then the
  // whole vision stage as `eriface run`'s vision thread calls it, calibrated: alignment,
  // warp, ERI, flow, projection, SVR, smoothing, measured as one.
  void alignment() {
    FaceAligner aligner(cascade_, g_, SynthCamera::kWidth, SynthCamera::kHeight);
    aligner.setReference(rec_);
    alignUs_ = time([&](int i) { aligner.align(f_.view(i)); });
    // Its parts: the tracker alone (detection in the window, every 24th frame the full
    // search, and the eyes), the eye locator alone on the tracked boxes, and the
    // registration to the neutral (both starts) from the tracker's eyes.
    FaceTracker tracker(cascade_, SynthCamera::kWidth, SynthCamera::kHeight);
    std::vector<FaceObservation> seen(static_cast<size_t>(kFrames));
    alignTrackerUs_ = time([&](int i) { seen[static_cast<size_t>(i)] = tracker.update(f_.view(i)); });
    EyeLocator eyes;
    alignEyesUs_ = time([&](int i) {
      const EyeEstimate e = eyes.locate(f_.view(i), seen[static_cast<size_t>(i)].box);
      sink_ += e.leftScore;
    });
    NeutralRegistration reg(g_);
    reg.setReference(rec_);
    alignRegistrationUs_ = time([&](int i) {
      const Affine start = similarityFor(g_, seen[static_cast<size_t>(i)].eyes);
      const RegistrationResult a = reg.refine(f_.view(i), start);
      const RegistrationResult b = reg.refine(f_.view(i), i > 0 ? a.transform : start);
      sink_ += a.residual + b.residual;
    });
    VisionStage stage(m_, cascade_, SynthCamera::kWidth, SynthCamera::kHeight);
    stage.adoptCalibration(rec_);
    FapMessage message;
    stage.sizeMessage(message);
    int64_t frameNs = 0;
    stageUs_ = time([&](int i) {
      VisionFrame f;
      f.image = f_.view(i);
      f.timeNs = frameNs += 41666667;
      stage.process(f, false, message);
    });
  }

  // The landmark CNNs the real-face work uses as teachers, one forward pass per frame in a
  // crop around the face (what a landmark tracker costs per frame once it follows a face),
  // on one thread like the vision stage: Face Mesh V2 (256x256 crop, its own pre-processing)
  // and OpenSeeFace's lm_model0 (224x224, ImageNet normalisation). Left out when the
  // files are not there (they are kept outside the project).
  void teachers() {
    namespace fs = std::filesystem;
    if (teachers_.empty() || !fs::is_directory(teachers_)) return;
    const int threadsBefore = cv::getNumThreads();
    cv::setNumThreads(1);
    const fs::path mesh = fs::path(teachers_) / "teacher-mesh" / "face_landmarks_detector_fp32_cv46.onnx";
    if (fs::is_regular_file(mesh)) {
      FaceMeshTeacher t(mesh.string());
      std::vector<MeshRoi> rois(static_cast<size_t>(kFrames));
      for (int i = 0; i < kFrames; ++i) {
        const EyePair& e = f_.eyes[static_cast<size_t>(i)];
        const float dx = e.leftX - e.rightX, dy = e.leftY - e.rightY;
        rois[static_cast<size_t>(i)] = {0.5f * (e.leftX + e.rightX),
                                        0.5f * (e.leftY + e.rightY) + 0.4f * std::hypot(dx, dy),
                                        3.2f * std::hypot(dx, dy), std::atan2(dy, dx)};
      }
      meshUs_ =
          time([&](int i) { sink_ += t.run(f_.grey[static_cast<size_t>(i)], rois[static_cast<size_t>(i)]).presence; });
    }
    const fs::path osf = fs::path(teachers_) / "teacher" / "lm_model0_opt_cv46.onnx";
    if (fs::is_regular_file(osf)) {
      cv::dnn::Net net = cv::dnn::readNetFromONNX(osf.string());
      cv::Mat colour, crop, blob;
      osfUs_ = time([&](int i) {
        const EyePair& e = f_.eyes[static_cast<size_t>(i)];
        const int side = static_cast<int>(3.0f * std::hypot(e.leftX - e.rightX, e.leftY - e.rightY));
        const int cx = static_cast<int>(0.5f * (e.leftX + e.rightX)),
                  cy = static_cast<int>(0.5f * (e.leftY + e.rightY));
        const cv::Rect r = cv::Rect(cx - side / 2, cy - side / 3, side, side) &
                           cv::Rect(0, 0, SynthCamera::kWidth, SynthCamera::kHeight);
        cv::cvtColor(f_.grey[static_cast<size_t>(i)](r), colour, cv::COLOR_GRAY2RGB);
        cv::resize(colour, crop, cv::Size(224, 224), 0, 0, cv::INTER_LINEAR);
        crop.convertTo(crop, CV_32FC3, 1.0 / 255.0);
        cv::subtract(crop, cv::Scalar(0.485, 0.456, 0.406), crop);
        cv::divide(crop, cv::Scalar(0.229, 0.224, 0.225), crop);
        blob = cv::dnn::blobFromImage(crop);
        net.setInput(blob);
        sink_ += net.forward().at<float>(0);
      });
    }
    cv::setNumThreads(threadsBefore);
  }

  // The render stage as `eriface run` configures it (640x480, supersampled 2x, the display's
  // 100x120 head grid), drawing the synthetic truth's FAPs.
  void render() {
    Config defaults;
    AvatarParams look;
    look.headRows = defaults.headRows;
    look.headCols = defaults.headCols;
    AvatarView avatar(look, defaults.width, defaults.height, 2);
    std::vector<FapFrame> shown(static_cast<size_t>(kFrames));
    {
      SynthCamera again(1, kFrames);
      cv::Mat scratch;
      for (int i = 0; i < kFrames; ++i) shown[static_cast<size_t>(i)] = again.render(i, scratch).fap;
    }
    avatar.render(shown[0]);
    renderUs_ = time([&](int i) { avatar.render(shown[static_cast<size_t>(i)]); });
  }

  double fixedTotal() const { return warpEriFixed_ + projFixed_ + svrFixed_; }
  double floatTotal() const { return warpEriFloat_ + projEigen_ + svrLibsvm_; }
  double visionUs() const { return alignUs_ + fixedTotal() + flowUs_; }

  const std::string teachers_;
  const EriModel& m_;
  const CanonicalGeometry& g_;
  const int reps_;
  const LbpCascade cascade_ = loadLbpCascade(kDefaultFaceCascade);
  BenchFrames f_;
  FrameInput input_;
  EriEngine engine_;
  // P: the projection's input (mask pixels, then the flow features); E: the ERI's part.
  const size_t P, E, J, F;
  NeutralRecord rec_;
  EriLightNormaliser light_{m_.geometry, m_.mask};  // applied when the model normalises the light
  std::vector<float> neutralF_;
  std::vector<uint8_t> canon_;
  std::vector<uint16_t> smooth_;
  std::vector<std::vector<int16_t>> eri_, z_;
  std::vector<std::vector<float>> eriF_;
  std::vector<float> faps_;
  double warpEriFixed_ = 0, warpEriFloat_ = 0, flowUs_ = 0, flowOpencvUs_ = 0, projFixed_ = 0, projEigen_ = 0;
  double svrFixed_ = 0, svrLibsvm_ = 0, worst_ = 0, sink_ = 0;
  double detectFull_ = 0, detectTrack_ = 0, opencvThreads_ = 0, opencvOne_ = 0, alignUs_ = 0, stageUs_ = 0,
         renderUs_ = 0, alignTrackerUs_ = 0, alignEyesUs_ = 0, alignRegistrationUs_ = 0, meshUs_ = 0, osfUs_ = 0;
  long windowsFull_ = 0, windowsTrack_ = 0;
  int threads_ = 0;
};

nlohmann::json Bench::results() const {
  return {{"frame", "320x240 grey, canonical " + std::to_string(g_.width) + "x" + std::to_string(g_.height)},
          {"frames", kFrames},
          {"repetitions", reps_},
          {"masked_pixels", E},
          {"flow_features", P - E},
          {"flow_us", flowUs_},
          {"flow_opencv_us", flowOpencvUs_},
          {"flow_opencv_over_ours", flowUs_ > 0 ? flowOpencvUs_ / flowUs_ : 0.0},
          {"eigen_eris", J},
          {"faps", F},
          {"support_vectors", m_.totalSupportVectors()},
          {"warp_eri_fixed_us", warpEriFixed_},
          {"warp_eri_float_us", warpEriFloat_},
          {"projection_fixed_us", projFixed_},
          {"projection_eigen_us", projEigen_},
          {"svr_fixed_us", svrFixed_},
          {"svr_libsvm_us", svrLibsvm_},
          {"engine_fixed_us", fixedTotal()},
          {"engine_float_us", floatTotal()},
          {"float_over_fixed", floatTotal() / fixedTotal()},
          {"svr_max_abs_diff_fapu", worst_},
          {"detect_full_us", detectFull_},
          {"detect_tracking_us", detectTrack_},
          {"detect_opencv_us", opencvThreads_},
          {"detect_opencv_threads", threads_},
          {"detect_opencv_one_thread_us", opencvOne_},
          {"opencv_over_tracking", opencvThreads_ / detectTrack_},
          {"opencv_one_thread_over_full", opencvOne_ / detectFull_},
          {"detect_windows_full", windowsFull_},
          {"detect_windows_tracking", windowsTrack_},
          {"align_us", alignUs_},
          {"align_tracker_us", alignTrackerUs_},
          {"align_eyes_us", alignEyesUs_},
          {"align_registration_us", alignRegistrationUs_},
          {"vision_us", visionUs()},
          {"vision_stage_us", stageUs_},
          {"render_us", renderUs_},
          {"end_to_end_us", visionUs() + renderUs_},
          {"teacher_mesh_us", meshUs_},
          {"teacher_osf_us", osfUs_},
          {"teacher_over_vision", meshUs_ > 0 || osfUs_ > 0 ? std::max(meshUs_, osfUs_) / visionUs() : 0.0}};
}

void Bench::print() const {
  std::printf("per frame (us)        fixed      float   float/fixed\n");
  std::printf("warp + ERI        %9.1f  %9.1f   %6.2f\n", warpEriFixed_, warpEriFloat_, warpEriFloat_ / warpEriFixed_);
  std::printf("projection        %9.1f  %9.1f   %6.2f  (Eigen)\n", projFixed_, projEigen_, projEigen_ / projFixed_);
  std::printf("SVR               %9.1f  %9.1f   %6.2f  (libsvm svm_predict)\n", svrFixed_, svrLibsvm_,
              svrLibsvm_ / svrFixed_);
  std::printf("engine            %9.1f  %9.1f   %6.2f\n", fixedTotal(), floatTotal(), floatTotal() / fixedTotal());
  if (m_.hasFlow())
    std::printf(
        "flow (%zu patches) %9.1f us (patch warps, flow, features); OpenCV Farneback (1 thread) %.1f us, %.2fx\n",
        m_.flows.size(), flowUs_, flowOpencvUs_, flowOpencvUs_ / flowUs_);
  std::printf(
      "%zu masked pixels, %zu flow features, J = %zu, %zu FAPs, %zu support vectors; SVR paths agree within %.3f "
      "FAPU\n",
      E, P - E, J, F, m_.totalSupportVectors(), worst_);
  std::printf("face detection    %9.1f us full search (%ld windows), %.1f us tracking (%ld windows)\n", detectFull_,
              windowsFull_, detectTrack_, windowsTrack_);
  std::printf("OpenCV            %9.1f us detectMultiScale (%d threads), %.1f us on one thread\n", opencvThreads_,
              threads_, opencvOne_);
  std::printf("                  OpenCV / tracking %.1fx; OpenCV (1 thread) / full search %.2fx\n",
              opencvThreads_ / detectTrack_, opencvOne_ / detectFull_);
  std::printf("aligner           %9.1f us per frame (tracker, eyes, registration); vision total %.1f us\n", alignUs_,
              visionUs());
  std::printf("                  tracker %.1f us (of which eyes %.1f us), registration %.1f us\n", alignTrackerUs_,
              alignEyesUs_, alignRegistrationUs_);
  std::printf("vision stage      %9.1f us per frame (VisionStage::process, as the vision thread runs it)\n", stageUs_);
  std::printf(
      "render            %9.1f us per frame (640x480, llvmpipe); end to end %.1f us (vision + render, one core "
      "each in the pipeline)\n",
      renderUs_, visionUs() + renderUs_);
  if (meshUs_ > 0 || osfUs_ > 0)
    std::printf(
        "landmark CNNs     %9.1f us Face Mesh V2, %.1f us OpenSeeFace lm_model0 (one pass, one thread, OpenCV DNN); "
        "%.1fx the vision stage\n",
        meshUs_, osfUs_, std::max(meshUs_, osfUs_) / visionUs());
  else
    std::printf("landmark CNNs     not timed (no teacher models at --teachers)\n");
}

}  // namespace

int runBench(const BenchOptions& o) {
  const EriModel m = readModelFile(o.model.empty() ? defaultModelPath() : o.model);
  std::string teachers = o.teachers;
  if (teachers.empty()) {
    const char* shared = std::getenv("ERIFACE_SHARED");
    teachers = (shared && *shared ? std::string(shared) : std::string("../shared")) + "/models";
  }
  Bench bench(m, o.reps, teachers);
  bench.measure();
  if (o.json)
    std::printf("%s\n", bench.results().dump(1).c_str());
  else
    bench.print();
  return bench.sink() == 12345.678 ? 1 : 0;  // the sum keeps libsvm's calls from being optimised away
}

}  // namespace eriface

// `eriface-tools label`: a real person's video or stills labelled with FAPs by the landmark
// teacher (Face Mesh V2), written in the dataset layout `synth` writes, so `train` and
// `eval` read real and synthetic people alike:
//   video.avi   the frames scaled so the neutral face's inter-ocular distance is
//               --eye-distance and centred in a --width x --height frame (the kiosk's
//               framing), opened by a 24-frame neutral block (the neutral frames, repeated);
//   labels.fap  per frame the FAPs of meshLabelledFaps() (none where the teacher found no
//               face; the neutral block is 0: it is the reference);
//   meta.json   per frame the eye centres, the face box, the 478 landmarks, the teacher's
//               confidence; which FAPs are labelled and how the neutral was chosen.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <optional>
#include <sstream>

#include "cli_error.hpp"
#include "commands.hpp"
#include "fap/fap_file.hpp"
#include "image_file.hpp"
#include "storage/storage.hpp"
#include "teacher/face_mesh.hpp"
#include "teacher/head_pose.hpp"
#include "teacher/mesh_faps.hpp"

namespace eriface {
namespace {

namespace fs = std::filesystem;

constexpr int kNeutralBlock = 24;  // the frames loadSequence takes as the neutral opening

// The frames of a video, or a list of stills, read one at a time (twice: landmarks, then output).
class Frames {
 public:
  explicit Frames(const std::string& input) : input_(input) {
    std::error_code ec;
    if (fs::is_directory(input, ec)) {
      for (const auto& e : fs::directory_iterator(input)) {
        const std::string ext = e.path().extension().string();
        if (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".pgm" || ext == ".ppm" || ext == ".bmp")
          stills_.push_back(e.path().string());
      }
      // Natural order: "2.pgm" before "10.pgm".
      std::sort(stills_.begin(), stills_.end(), [](const std::string& a, const std::string& b) {
        const std::string sa = fs::path(a).stem().string(), sb = fs::path(b).stem().string();
        return sa.size() != sb.size() ? sa.size() < sb.size() : sa < sb;
      });
      if (stills_.empty()) throw UsageError(input + ": a folder without images (.png, .jpg, .pgm, .ppm, .bmp)");
    } else if (fs::path(input).extension() == ".txt") {
      std::ifstream in(input);
      if (!in) throw UsageError(input + ": cannot be read");
      for (std::string line; std::getline(in, line);)
        if (!line.empty() && line[0] != '#') stills_.push_back(line);
      if (stills_.empty()) throw UsageError(input + ": lists no images");
    } else if (!fs::is_regular_file(input, ec)) {
      throw UsageError(input + ": no such file or folder (give a video, a folder of images or a .txt list)");
    }
    rewind();
  }
  bool video() const { return stills_.empty(); }
  double fps() const { return fps_; }
  void rewind() {
    next_ = 0;
    if (video()) {
      cap_.open(input_);
      if (!cap_.isOpened()) throw UsageError(input_ + ": cannot be opened as a video");
      fps_ = cap_.get(cv::CAP_PROP_FPS);
      if (!(fps_ > 0 && fps_ < 1000)) fps_ = 25;
    }
  }
  // The next frame, or false at the end. `name` says what it was.
  bool read(cv::Mat& bgr, std::string& name) {
    if (video()) {
      if (!cap_.read(bgr)) return false;
      name = "frame " + std::to_string(next_++);
      return true;
    }
    if (next_ >= static_cast<int>(stills_.size())) return false;
    name = stills_[static_cast<size_t>(next_++)];
    bgr = cv::imread(name, cv::IMREAD_COLOR);
    if (bgr.empty()) throw UsageError(name + ": cannot be read as an image");
    return true;
  }

 private:
  std::string input_;
  std::vector<std::string> stills_;
  cv::VideoCapture cap_;
  double fps_ = 24;
  int next_ = 0;
};

// "A-B" or "A" -> [first, last]; empty -> the default.
std::pair<int, int> neutralRange(const std::string& spec, const Frames& f, int frames) {
  if (spec.empty()) {
    if (!f.video()) return {0, 0};
    return {0, std::max(0, std::min(frames, static_cast<int>(std::lround(f.fps()))) - 1)};
  }
  int a = -1, b = -1;
  char dash = 0;
  std::istringstream in(spec);
  in >> a;
  if (in >> dash) {
    if (dash != '-' || !(in >> b)) a = -1;
  } else {
    b = a;
  }
  if (a < 0 || b < a || b >= frames)
    throw UsageError("--neutral " + spec + ": give A-B or A, 0-based frames within the input's " +
                     std::to_string(frames));
  return {a, b};
}

struct Labelled {
  std::optional<MeshResult> mesh;
  std::string name;
  const char* foundBy = "";  // "tracking" (the last frame's square), "cascade", "whole picture"
};

// A face the mesh can have found: eyes apart by 8 % of the picture or more, level within
// 45 degrees, the mouth below them.
bool plausible(const MeshResult& m, cv::Size size) {
  const Pt2 l = m.points[mesh::kLeftIris], r = m.points[mesh::kRightIris], mo = m.points[mesh::kInnerUpperLip];
  const float dx = l.x - r.x, dy = l.y - r.y, d = std::hypot(dx, dy);
  const float down = ((mo.x - 0.5f * (l.x + r.x)) * -dy + (mo.y - 0.5f * (l.y + r.y)) * dx) / std::max(d, 1e-3f);
  return d >= 0.08f * static_cast<float>(std::max(size.width, size.height)) && dx > std::fabs(dy) && down > 0.5f * d;
}

// Pass 1: the teacher over every frame. A video tracks (the previous frame's square, two
// passes) and detects again when the face is lost; each still is detected afresh.
std::vector<Labelled> runTeacher(FaceMeshTeacher& teacher, Frames& in, int maxFrames, std::vector<cv::Mat>* keep,
                                 const std::pair<int, int>* keepRange) {
  std::vector<Labelled> out;
  cv::Mat bgr;
  std::string name;
  std::optional<MeshRoi> last;
  while ((maxFrames == 0 || static_cast<int>(out.size()) < maxFrames) && in.read(bgr, name)) {
    Labelled l;
    l.name = name;
    if (in.video() && last) {
      MeshResult r = teacher.track(bgr, *last, 2);
      if (r.presence >= 0.5f && r.next.side >= 16) l.mesh = r, l.foundBy = "tracking";
    }
    if (!l.mesh && (l.mesh = teacher.detect(bgr, 3))) l.foundBy = "cascade";
    if (!l.mesh && !in.video()) {
      // A still cropped to the face (the cascades miss faces that fill the picture): the
      // whole picture as the first square.
      const MeshRoi whole{0.5f * static_cast<float>(bgr.cols), 0.5f * static_cast<float>(bgr.rows),
                          1.1f * static_cast<float>(std::max(bgr.cols, bgr.rows)), 0.0f};
      l.mesh = teacher.track(bgr, whole, 3);
      l.foundBy = "whole picture";
    }
    if (l.mesh && (l.mesh->presence < 0.5f || !plausible(*l.mesh, bgr.size()))) l.mesh.reset();
    last = l.mesh ? std::optional<MeshRoi>(l.mesh->next) : std::nullopt;
    const int i = static_cast<int>(out.size());
    if (keep && i >= keepRange->first && i <= keepRange->second) keep->push_back(bgr.clone());
    out.push_back(std::move(l));
    if ((i + 1) % 50 == 0) std::fprintf(stderr, "label: %d frames\n", i + 1);
  }
  return out;
}

Pt2 mapPt(const cv::Matx23d& a, Pt2 p) {
  return {static_cast<float>(a(0, 0) * p.x + a(0, 1) * p.y + a(0, 2)),
          static_cast<float>(a(1, 0) * p.x + a(1, 1) * p.y + a(1, 2))};
}

// The output frame: `a` maps source pixels to output pixels (a scale and a shift).
void place(const cv::Mat& src, const cv::Matx23d& a, cv::Size size, cv::Mat& out) {
  const double s = a(0, 0);
  if (s < 1) {  // shrink with area averaging first, so no detail aliases
    cv::Mat small;
    cv::resize(src, small, cv::Size(), s, s, cv::INTER_AREA);
    const double sx = static_cast<double>(small.cols) / src.cols, sy = static_cast<double>(small.rows) / src.rows;
    const cv::Matx23d t(s / sx, 0, a(0, 2) + 0.5 * (s / sx - 1), 0, s / sy, a(1, 2) + 0.5 * (s / sy - 1));
    cv::warpAffine(small, out, t, size, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  } else {
    cv::warpAffine(src, out, a, size, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  }
}

nlohmann::json frameMeta(int index, int source, const char* label, const MeshResult* m, const MeshFaps* f,
                         const cv::Matx23d& a) {
  nlohmann::json j = {{"index", index}, {"source_frame", source}, {"label", label}};
  if (!m) return j;
  auto P = [&](int i) { return mapPt(a, m->points[static_cast<size_t>(i)]); };
  auto mid = [&](int i, int k) {
    const Pt2 p = P(i), q = P(k);
    return Pt2{0.5f * (p.x + q.x), 0.5f * (p.y + q.y)};
  };
  // The eye centres are the iris centres, the convention of synth's pupils and of the
  // device's aligner; the face box comes from the corners' midpoints, which a closed lid
  // does not move.
  const Pt2 l = mid(mesh::kLeftEyeOuter, mesh::kLeftEyeInner), r = mid(mesh::kRightEyeOuter, mesh::kRightEyeInner);
  const float d = std::hypot(l.x - r.x, l.y - r.y), cx = 0.5f * (l.x + r.x), cy = 0.5f * (l.y + r.y);
  const Pt2 li = P(mesh::kLeftIris), ri = P(mesh::kRightIris);
  j["eye_left"] = {li.x, li.y};
  j["eye_right"] = {ri.x, ri.y};
  j["face_box"] = {cx - 0.8f * d, cy - 0.57f * d, 1.6f * d, 1.6f * d};
  j["presence"] = m->presence;
  if (f) j["rigid_residual_pct"] = f->rigidResidual;
  nlohmann::json pts = nlohmann::json::array();
  for (int i = 0; i < kMeshPoints; ++i) {
    const Pt2 p = P(i);
    pts.push_back({std::round(p.x * 100) / 100, std::round(p.y * 100) / 100});
  }
  j["landmarks"] = std::move(pts);
  return j;
}

// Head motion: removed in 3-D against the first neutral frame (--head 3d), or left to
// meshFaps' image-plane similarity alone (--head similarity).
struct HeadMotion {
  const MeshResult* reference;
  bool in3d;
  MeshLandmarks points(const MeshResult& m, float* turn) const {
    if (!in3d) return m.points;
    const Frontalised f = frontalise(m, *reference);
    if (turn) *turn = f.turnDegrees;
    return f.points;
  }
};

void drawOverlay(const cv::Mat& frame, const MeshResult& m, const FapFrame& faps, const cv::Matx23d& a,
                 const std::string& path) {
  cv::Mat big;
  cv::resize(frame, big, cv::Size(), 2, 2, cv::INTER_LINEAR);
  auto at = [&](int i) {
    const Pt2 p = mapPt(a, m.points[static_cast<size_t>(i)]);
    return cv::Point2f(2 * p.x + 0.5f, 2 * p.y + 0.5f);
  };
  for (int i = 0; i < kMeshFacePoints; ++i) cv::circle(big, at(i), 1, cv::Scalar(90, 90, 90), cv::FILLED);
  const int lids[] = {mesh::kLeftUpperLid, mesh::kLeftLowerLid, mesh::kRightUpperLid, mesh::kRightLowerLid};
  for (int i : lids) cv::circle(big, at(i), 2, cv::Scalar(0, 255, 255), cv::FILLED);
  for (const int(*b)[2] : {&mesh::kLeftBrowInner, &mesh::kLeftBrowMid, &mesh::kLeftBrowOuter, &mesh::kRightBrowInner,
                           &mesh::kRightBrowMid, &mesh::kRightBrowOuter})
    for (int i : *b) cv::circle(big, at(i), 2, cv::Scalar(255, 128, 0), cv::FILLED);
  for (int i : {mesh::kInnerUpperLip, mesh::kInnerLowerLip, mesh::kLeftInnerCorner, mesh::kRightInnerCorner,
                mesh::kLeftOuterCorner, mesh::kRightOuterCorner, mesh::kChin})
    cv::circle(big, at(i), 2, cv::Scalar(0, 0, 255), cv::FILLED);
  char text[160];
  std::snprintf(text, sizeof text, "jaw %.0f  corners %.0f %.0f  lids %.0f %.0f  brows %.0f %.0f", faps.get(3),
                faps.get(12), faps.get(13), faps.get(19), faps.get(20), faps.get(31), faps.get(32));
  cv::putText(big, text, cv::Point(6, big.rows - 8), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(255, 255, 255), 1,
              cv::LINE_AA);
  writeImageFile(path, big);
}

std::unique_ptr<FaceMeshTeacher> openTeacher(const std::string& path) {
  try {
    return std::make_unique<FaceMeshTeacher>(path);
  } catch (const TeacherError& e) {
    throw UsageError(e.what());  // a missing or wrong file is the user's to fix: exit code 2
  }
}

}  // namespace

int runLabel(const LabelOptions& o) {
  const std::unique_ptr<FaceMeshTeacher> teacherPtr = openTeacher(o.teacher);
  FaceMeshTeacher& teacher = *teacherPtr;
  Frames in(o.input);
  std::error_code ec;
  fs::create_directories(o.outDir, ec);
  if (ec) throw UsageError(o.outDir + ": cannot create the output folder (" + ec.message() + ")");
  if (!o.overlayDir.empty()) {
    fs::create_directories(o.overlayDir, ec);
    if (ec) throw UsageError(o.overlayDir + ": cannot create the overlay folder (" + ec.message() + ")");
  }

  // The neutral range is checked against the frame count after the first pass; the frames
  // are kept for the neutral block as they go by (a range past the end keeps none).
  const std::pair<int, int> want = neutralRange(o.neutral, in, 1 << 30);
  std::vector<cv::Mat> neutralImages;
  const std::vector<Labelled> frames = runTeacher(teacher, in, o.maxFrames, &neutralImages, &want);
  const int n = static_cast<int>(frames.size());
  if (n == 0) throw UsageError(o.input + ": no frames");
  const std::pair<int, int> range = neutralRange(o.neutral, in, n);
  std::vector<int> neutralIdx;
  for (int i = range.first; i <= range.second; ++i)
    if (frames[static_cast<size_t>(i)].mesh) neutralIdx.push_back(i);
  if (neutralIdx.empty())
    throw UsageError(o.input + ": the teacher found no face in the neutral frames " + std::to_string(range.first) +
                     "-" + std::to_string(range.second) + " (choose others with --neutral A-B)");
  const HeadMotion head{&*frames[static_cast<size_t>(neutralIdx.front())].mesh, o.head == "3d"};
  MeshNeutral neutral;
  try {
    std::vector<MeshLandmarks> neutralPts;
    for (int i : neutralIdx) neutralPts.push_back(head.points(*frames[static_cast<size_t>(i)].mesh, nullptr));
    neutral = meshNeutral(neutralPts);
  } catch (const std::invalid_argument& e) {
    throw UsageError(o.input + ": the neutral frames do not give a face: " + e.what());
  }
  // Source -> output: the neutral's iris midpoint to (width / 2, 0.45 height), its
  // inter-ocular distance to --eye-distance.
  const Pt2 li = neutral.points[mesh::kLeftIris], ri = neutral.points[mesh::kRightIris];
  const double s = o.eyeDistance / neutral.interOcular;
  const cv::Matx23d a(s, 0, 0.5 * o.width - s * 0.5 * (li.x + ri.x), 0, s, 0.45 * o.height - s * 0.5 * (li.y + ri.y));
  const cv::Size size(o.width, o.height);

  const double fps = in.video() ? in.fps() : 24.0;
  const std::string videoPath = (fs::path(o.outDir) / "video.avi").string();
  cv::VideoWriter writer(videoPath, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps, size);
  if (!writer.isOpened()) throw std::runtime_error(videoPath + ": cannot open for writing an MJPG video");
  FapSequence labels;
  labels.name = "eriface_label";
  labels.fps = fps;
  nlohmann::json metaFrames = nlohmann::json::array();
  cv::Mat out;

  // The neutral block: the neutral frames with a face, in turn, labelled 0.
  FapFrame zero;
  for (int fap : meshLabelledFaps()) zero.set(fap, 0.0f);
  for (int k = 0; k < kNeutralBlock; ++k) {
    const size_t j = static_cast<size_t>(k) % neutralIdx.size();
    const int src = neutralIdx[j];
    const size_t kept = static_cast<size_t>(src - want.first);
    if (kept >= neutralImages.size()) throw std::logic_error("label: a neutral frame was not kept");
    place(neutralImages[kept], a, size, out);
    writer.write(out);
    labels.frames.push_back(zero);
    metaFrames.push_back(frameMeta(k, src, "neutral", &*frames[static_cast<size_t>(src)].mesh, nullptr, a));
  }
  in.rewind();
  cv::Mat bgr;
  std::string name;
  int noFace = 0;
  for (int i = 0; i < n && in.read(bgr, name); ++i) {
    const Labelled& l = frames[static_cast<size_t>(i)];
    place(bgr, a, size, out);
    writer.write(out);
    if (!l.mesh) {
      ++noFace;
      labels.frames.emplace_back();
      metaFrames.push_back(frameMeta(kNeutralBlock + i, i, "no_face", nullptr, nullptr, a));
      continue;
    }
    float turn = 0;
    MeshFaps f;
    try {
      f = meshFaps(neutral, head.points(*l.mesh, &turn), o.raw);
    } catch (const std::invalid_argument&) {  // degenerate points: no face after all
      ++noFace;
      labels.frames.emplace_back();
      metaFrames.push_back(frameMeta(kNeutralBlock + i, i, "no_face", nullptr, nullptr, a));
      continue;
    }
    labels.frames.push_back(f.faps);
    metaFrames.push_back(frameMeta(kNeutralBlock + i, i, "teacher", &*l.mesh, &f, a));
    if (head.in3d) metaFrames.back()["head_turn_deg"] = std::round(turn * 10) / 10;
    metaFrames.back()["found_by"] = l.foundBy;
    if (!o.overlayDir.empty() && i % o.overlayEvery == 0) {
      char file[32];
      std::snprintf(file, sizeof file, "frame_%05d.png", i);
      drawOverlay(out, *l.mesh, f.faps, a, (fs::path(o.overlayDir) / file).string());
    }
  }
  writer.release();
  writeFileAtomically((fs::path(o.outDir) / "labels.fap").string(), formatFap(labels));

  nlohmann::json meta;
  meta["source"] = o.input;
  meta["source_kind"] = in.video() ? "video" : "stills";
  if (!in.video()) {
    nlohmann::json names = nlohmann::json::array();
    for (const Labelled& l : frames) names.push_back(l.name);
    meta["source_stills"] = names;
  }
  meta["fps"] = fps;
  meta["frame_count"] = kNeutralBlock + n;
  meta["teacher"] = {{"model", fs::path(o.teacher).filename().string()},
                     {"name", "MediaPipe Face Mesh V2 (478 points) through OpenCV DNN"}};
  meta["labelled_faps"] = meshLabelledFaps();
  meta["labels_scaled"] = !o.raw;
  meta["head_motion"] = head.in3d ? "3d" : "similarity";
  meta["neutral"] = {{"source_frames", {range.first, range.second}},
                     {"frames_with_face", neutralIdx.size()},
                     {"block", kNeutralBlock},
                     {"fapu_pixels",
                      {{"irisd", neutral.fapu.irisd * s},
                       {"es", neutral.fapu.es * s},
                       {"ens", neutral.fapu.ens * s},
                       {"mns", neutral.fapu.mns * s},
                       {"mw", neutral.fapu.mw * s}}}};
  meta["scale"] = s;
  meta["frames_without_face"] = noFace;
  meta["conventions"] = {
      {"eye_left", "the face's own left eye (image right): its iris centre (mesh point 473), pixels"},
      {"eye_right", "the face's own right eye (image left): its iris centre (mesh point 468), pixels"},
      {"face_box",
       "[x, y, width, height]: as synth's, from the midpoints of the eyes' corners (mesh points "
       "33, 133 and 263, 362)"},
      {"landmarks", "the teacher's 478 points in output pixels"},
      {"labels",
       "frames 0-23 are the neutral frames repeated (FAPs 0, the reference); then every input frame in order "
       "(source_frame); a frame without a face has no FAPs"}};
  meta["frames"] = std::move(metaFrames);
  writeFileAtomically((fs::path(o.outDir) / "meta.json").string(), meta.dump() + '\n');
  std::printf("label: %d frames (%d without a face) of %s, neutral frames %d-%d (%zu with a face), scale %.3f, to %s\n",
              n, noFace, o.input.c_str(), range.first, range.second, neutralIdx.size(), s, o.outDir.c_str());
  return 0;
}

}  // namespace eriface

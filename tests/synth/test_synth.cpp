// The synthetic camera: the files `eriface synth` writes, determinism, and that a face
// detector trained on real faces finds the synthetic people.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>
#include <opencv2/videoio.hpp>

#include "fap/fap_file.hpp"
#include "synth/synth_camera.hpp"
#include "synth/synth_script.hpp"

using namespace eriface;
namespace fs = std::filesystem;

namespace {

fs::path tempDir(const std::string& name) {
  fs::path p = fs::temp_directory_path() / ("eriface-test-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(p);
  return p;
}

int runSynth(const fs::path& out, int frames, int seed) {
  std::string cmd = std::string(ERIFACE_BINARY) + " synth --out " + out.string() + " --frames " +
                    std::to_string(frames) + " --seed " + std::to_string(seed) + " > /dev/null 2>&1";
  return std::system(cmd.c_str());
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

}  // namespace

TEST(Synth, WritesVideoLabelsAndMeta) {
  fs::path d = tempDir("files");
  ASSERT_EQ(runSynth(d, 240, 1), 0);
  cv::VideoCapture cap((d / "video.avi").string());
  ASSERT_TRUE(cap.isOpened());
  int n = 0;
  cv::Mat f;
  while (cap.read(f)) {
    ASSERT_EQ(f.cols, 320);
    ASSERT_EQ(f.rows, 240);
    ++n;
  }
  EXPECT_EQ(n, 240);
  FapSequence labels = readFapFile((d / "labels.fap").string());
  ASSERT_EQ(labels.frames.size(), 240u);
  EXPECT_DOUBLE_EQ(labels.fps, 24.0);
  // Starts neutral for at least a second; then expressions move the face.
  for (int i = 0; i < 24; ++i)
    for (int fap : {3, 12, 19, 31}) EXPECT_EQ(labels.frames[static_cast<size_t>(i)].get(fap), 0) << i;
  float maxJaw = 0;
  for (const auto& fr : labels.frames) maxJaw = std::max(maxJaw, fr.get(3));
  EXPECT_GT(maxJaw, 100);
  auto meta = nlohmann::json::parse(slurp(d / "meta.json"));
  EXPECT_EQ(meta["seed"], 1);
  ASSERT_EQ(meta["frames"].size(), 240u);
  auto box = meta["frames"][0]["face_box"];
  EXPECT_GT(box[2].get<double>(), 40);
  EXPECT_GT(meta["frames"][0]["eye_left"][0].get<double>(), meta["frames"][0]["eye_right"][0].get<double>());
  fs::remove_all(d);
}

TEST(Synth, SameSeedSameBytes) {
  fs::path a = tempDir("det-a"), b = tempDir("det-b"), c = tempDir("det-c");
  ASSERT_EQ(runSynth(a, 48, 5), 0);
  ASSERT_EQ(runSynth(b, 48, 5), 0);
  ASSERT_EQ(runSynth(c, 48, 6), 0);
  for (const char* f : {"video.avi", "labels.fap", "meta.json"}) {
    EXPECT_EQ(slurp(a / f), slurp(b / f)) << f;
    EXPECT_NE(slurp(a / f), slurp(c / f)) << f;
  }
  for (auto& p : {a, b, c}) fs::remove_all(p);
}

// OpenCV's LBP frontal face cascade (trained on photographs), scale factor 1.1,
// minNeighbors 3, minimum 24x24: it must find the synthetic face in >= 90 % of the frames.
// Seeds here are not the ones the renderer was tuned on.
// A variation changes what it names and nothing else: winks close one upper lid while the
// other stays open, and --head-turn scales the head's rotation; the expressions, blinks and
// the rest of the motion are the seed's.
TEST(Synth, VariationsChangeOnlyWhatTheyName) {
  const std::vector<SynthFrame> plain = synthPerformance(203, 480, 24.0);
  SynthVariation wv;
  wv.winks = true;
  const std::vector<SynthFrame> winks = synthPerformance(203, 480, 24.0, wv);
  SynthVariation tv;
  tv.headTurn = 2.5;
  const std::vector<SynthFrame> turned = synthPerformance(203, 480, 24.0, tv);
  ASSERT_EQ(winks.size(), plain.size());
  ASSERT_EQ(turned.size(), plain.size());
  int winkFrames = 0, plainOneSided = 0, changedLids = 0;
  double maxYaw = 0, maxTurnedYaw = 0;
  for (size_t i = 0; i < plain.size(); ++i) {
    const FapFrame &p = plain[i].fap, &w = winks[i].fap, &t = turned[i].fap;
    for (int n : synthFaps()) {
      if (n != 19 && n != 20) {
        EXPECT_EQ(w.get(n), p.get(n)) << "frame " << i << " FAP " << n;
      }
      if (n < 48 || n > 50) {
        EXPECT_EQ(t.get(n), p.get(n)) << "frame " << i << " FAP " << n;
      }
    }
    for (int n : {48, 49, 50}) EXPECT_NEAR(t.get(n), 2.5 * p.get(n), 2.0) << "frame " << i << " FAP " << n;
    const bool left = w.get(19) > 600 && w.get(20)<200, right = w.get(20)> 600 && w.get(19) < 200;
    if (left || right) {
      ++winkFrames;
      EXPECT_NE(winks[i].label.find(left ? "+wink_left" : "+wink_right"), std::string::npos) << winks[i].label;
    }
    if (std::abs(p.get(19) - p.get(20)) > 400) ++plainOneSided;
    if (w.get(19) != p.get(19) || w.get(20) != p.get(20)) ++changedLids;
    maxYaw = std::max(maxYaw, std::abs(static_cast<double>(p.get(49))));
    maxTurnedYaw = std::max(maxTurnedYaw, std::abs(static_cast<double>(t.get(49))));
  }
  EXPECT_EQ(plainOneSided, 0);  // the default people never close one lid alone
  EXPECT_GE(winkFrames, 30);    // 20 s: about five winks of 0.5-0.9 s
  EXPECT_LT(changedLids, 240);  // and only around them
  EXPECT_GT(maxTurnedYaw, 2.4 * maxYaw);
  EXPECT_FALSE(winks[0].fap.get(19) != 0 || winks[0].fap.get(20) != 0);  // the neutral opening stays
}

TEST(Synth, RealFaceDetectorFindsTheSyntheticPeople) {
  cv::CascadeClassifier cascade(ERIFACE_CASCADE);
  ASSERT_FALSE(cascade.empty()) << ERIFACE_CASCADE << " (Debian package opencv-data)";
  int found = 0, total = 0;
  double iouSum = 0;
  for (uint32_t seed : {21u, 22u, 23u, 24u, 25u}) {
    SynthCamera cam(seed, 240);
    int seedFound = 0;
    cv::Mat bgr, grey;
    for (int i = 0; i < 240; ++i) {
      const auto& truth = cam.render(i, bgr);
      cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
      std::vector<cv::Rect> faces;
      cascade.detectMultiScale(grey, faces, 1.1, 3, 0, cv::Size(24, 24));
      ++total;
      if (faces.empty()) continue;
      ++seedFound;
      cv::Rect2f t(truth.faceBox[0], truth.faceBox[1], truth.faceBox[2], truth.faceBox[3]);
      double best = 0;
      for (const auto& r : faces) {
        cv::Rect2f rf(r);
        best = std::max(best, static_cast<double>((rf & t).area() / (rf | t).area()));
      }
      iouSum += best;
    }
    found += seedFound;
    std::printf("seed %u: detected in %d / 240 frames\n", seed, seedFound);
  }
  const double rate = static_cast<double>(found) / total;
  std::printf("detection rate %.3f over %d frames; mean IoU with the meta.json face box %.2f\n", rate, total,
              found ? iouSum / found : 0.0);
  EXPECT_GE(rate, 0.90);
  EXPECT_GE(iouSum / std::max(found, 1), 0.5);
}

// Enrollment end to end on the product's path: a synthetic visitor who copies the avatar at
// 70 % of its size, 0.4 s late (synth --imitate), is enrolled by `eval --enroll` (the device's
// detector alignment, recorder and fit, the fixed-point personal model through its file's
// bytes), and the two seconds after are scored.
TEST(Synth, AnImitatingVisitorEnrollsAndThePersonalModelWidensTheAvatarsRange) {
  fs::path d = tempDir("imitate");
  const std::string synth = std::string(ERIFACE_BINARY) + " synth --out " + d.string() +
                            " --frames 240 --seed 211 --imitate 0.7,0.4 > /dev/null 2>&1";
  ASSERT_EQ(std::system(synth.c_str()), 0);
  auto meta = nlohmann::json::parse(slurp(d / "meta.json"));
  ASSERT_TRUE(meta.contains("enrollment"));
  const int start = meta["enrollment"]["start_frame"], frames = meta["enrollment"]["frames"];
  EXPECT_EQ(meta["frame_count"].get<int>(), start + frames + 240);
  FapSequence labels = readFapFile((d / "labels.fap").string());
  // In the smile's hold (step 1 of 3 s, the hold from 0.4 s) the visitor's corners are at
  // about 70 % of the avatar's 320.
  const float corner = labels.frames[static_cast<size_t>(start + 24 * 3 + 36)].get(12);
  EXPECT_NEAR(corner, 0.7f * 320, 0.12f * 320);

  const fs::path out = d / "enroll.json";
  const std::string eval = std::string(ERIFACE_BINARY) + " eval --model " + ERIFACE_DEFAULT_MODEL + " --data " +
                           d.string() + " --enroll --json > " + out.string() + " 2>/dev/null";
  ASSERT_EQ(std::system(eval.c_str()), 0);
  auto r = nlohmann::json::parse(slurp(out));
  const auto& s = r["sequences"][0];
  EXPECT_EQ(s["end"], "done");
  EXPECT_GE(s["expressions_taken"].size(), 9u);
  EXPECT_GT(s["fit"]["outputs"].get<int>(), 10);
  // The personal model brings the visitor's range towards the avatar's (1), and costs no
  // correlation.
  const double rg = s["generic_mean_range"], rp = s["personal_mean_range"];
  EXPECT_LT(std::fabs(rp - 1), std::fabs(rg - 1) - 0.1) << "generic " << rg << ", personal " << rp;
  EXPECT_GT(s["personal_mean_r"].get<double>(), s["generic_mean_r"].get<double>() - 0.02);
  fs::remove_all(d);
}

// The synthetic camera: the files `eriface synth` writes, determinism, and that a face
// detector trained on real faces finds the synthetic people.
#include <gtest/gtest.h>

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

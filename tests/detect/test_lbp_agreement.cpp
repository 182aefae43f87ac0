// core's LBP cascade detector against cv::CascadeClassifier on the same cascade and
// settings (scale 1.1, minNeighbors 3, OpenCV's default minimum size), on synthetic people
// and on real photographs from Debian packages (fetched by scripts/fetch-test-images.sh).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>
#include <set>
#include <tuple>

#include "alloc_counter.hpp"
#include "cascade/cascade_file.hpp"
#include "synth/synth_camera.hpp"

using namespace eriface;

namespace {

struct Tally {
  int opencv = 0, matched = 0, ours = 0, extra = 0, exact = 0;
  void add(const std::vector<cv::Rect>& ref, std::span<const Detection> got) {
    opencv += static_cast<int>(ref.size());
    ours += static_cast<int>(got.size());
    std::vector<bool> used(got.size(), false);
    for (const auto& r : ref) {
      const Box rb{r.x, r.y, r.width, r.height};
      int best = -1;
      float bestIou = 0.5f;
      for (size_t j = 0; j < got.size(); ++j)
        if (!used[j] && iou(rb, got[j].box) >= bestIou) best = static_cast<int>(j), bestIou = iou(rb, got[j].box);
      if (best >= 0) {
        used[static_cast<size_t>(best)] = true;
        ++matched;
        const Box& g = got[static_cast<size_t>(best)].box;
        if (g.x == r.x && g.y == r.y && g.width == r.width && g.height == r.height) ++exact;
      }
    }
    for (bool u : used) extra += u ? 0 : 1;
  }
};

std::vector<cv::Rect> opencvDetect(cv::CascadeClassifier& cc, const cv::Mat& grey) {
  std::vector<cv::Rect> faces;
  cc.detectMultiScale(grey, faces, 1.1, 3);
  return faces;
}

}  // namespace

TEST(LbpCascadeFile, LoadsDebiansCascade) {
  const LbpCascade c = loadLbpCascade(kDefaultFaceCascade);
  EXPECT_EQ(c.windowWidth, 45);
  EXPECT_EQ(c.windowHeight, 45);
  EXPECT_GT(c.stages.size(), 10u);
  EXPECT_GT(c.features.size(), 50u);
}

TEST(LbpCascadeFile, RejectsWhatIsNotAnLbpCascade) {
  EXPECT_THROW(
      {
        try {
          loadLbpCascade("/usr/share/opencv4/haarcascades/haarcascade_eye.xml");
        } catch (const CascadeError& e) {
          EXPECT_NE(std::string(e.what()).find("haarcascade_eye.xml"), std::string::npos) << e.what();
          throw;
        }
      },
      CascadeError);
  EXPECT_THROW(loadLbpCascade("/nonexistent/cascade.xml"), CascadeError);
  const std::string bad = testing::TempDir() + "bad_cascade.xml";
  {
    std::FILE* f = std::fopen(bad.c_str(), "w");
    std::fputs("<?xml version=\"1.0\"?>\n<opencv_storage><cascade><stageType>BOOST</stageType>", f);
    std::fclose(f);
  }
  EXPECT_THROW(loadLbpCascade(bad), CascadeError);
}

// Files OpenCV 4.6's parser crashes on or mis-reads (found by fuzzing) and files that are
// not cascade files at all: each a CascadeError naming the file and what is wrong.
std::string cascadeError(const std::string& path) {
  try {
    (void)loadLbpCascade(path);
  } catch (const CascadeError& e) {
    return e.what();
  }
  return "";
}

TEST(LbpCascadeFile, CorruptFilesAreErrorsNotCrashes) {
  const std::string kept = ERIFACE_FUZZ_REGRESSIONS "/fuzz_cascade_xml/";
  // A 30-byte XML whose declaration is broken: a SEGV inside OpenCV's parser, in its child.
  const std::string segv = cascadeError(kept + "xml_bad_declaration_segv");
  EXPECT_NE(segv.find("xml_bad_declaration_segv: OpenCV's parser crashed on it"), std::string::npos) << segv;
  // NUL bytes (OpenCV read past them from memory): refused before OpenCV sees them.
  const std::string nul = cascadeError(kept + "xml_nul_bytes_segv");
  EXPECT_NE(nul.find("binary data (byte 0x00 at offset 14)"), std::string::npos) << nul;
  // A YAML file cut short: OpenCV threw std::length_error, which escaped as a raw message.
  const std::string cut = cascadeError(kept + "yaml_cut_short_length_error");
  EXPECT_NE(cut.find("yaml_cut_short_length_error: "), std::string::npos) << cut;
  EXPECT_NE(cut.find("(OpenCV's parser: basic_string::_M_create)"), std::string::npos) << cut;
  // Not files a cascade comes in.
  EXPECT_NE(cascadeError("/dev/zero").find("/dev/zero: is not a regular file"), std::string::npos);
  EXPECT_NE(cascadeError(testing::TempDir()).find("is not a regular file"), std::string::npos);
  const std::string empty = testing::TempDir() + "empty_cascade.xml";
  std::fclose(std::fopen(empty.c_str(), "w"));
  EXPECT_NE(cascadeError(empty).find("is empty"), std::string::npos);
  // The good one still loads, through the same checks.
  EXPECT_EQ(cascadeError(kDefaultFaceCascade), "");
}

// One checker for many files (as the fuzzer keeps): a file OpenCV's parser crashes on
// ends its child, the next check forks another, and good and bad files after it are told
// apart as with a checker each. Its end leaves no child behind.
TEST(LbpCascadeFile, OneCheckerServesManyFilesAndOutlivesACrash) {
  auto slurp = [](const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  };
  const std::string good = slurp(kDefaultFaceCascade);
  const std::string crash = slurp(ERIFACE_FUZZ_REGRESSIONS "/fuzz_cascade_xml/xml_bad_declaration_segv");
  ASSERT_FALSE(good.empty());
  ASSERT_FALSE(crash.empty());
  {
    CascadeChecker checker;
    for (int round = 0; round < 3; ++round) {
      SCOPED_TRACE(round);
      EXPECT_NO_THROW(parseLbpCascade(good, "good.xml", checker));
      try {
        parseLbpCascade(crash, "crash.xml", checker);
        ADD_FAILURE() << "a file OpenCV's parser crashes on was accepted";
      } catch (const CascadeError& e) {
        EXPECT_NE(std::string(e.what()).find("crash.xml: OpenCV's parser crashed on it ("), std::string::npos)
            << e.what();
      }
      EXPECT_THROW(parseLbpCascade("<?xml version=\"1.0\"?>\n<opencv_storage></opencv_storage>\n", "none.xml", checker),
                   CascadeError);
    }
  }
  int status = 0;
  EXPECT_EQ(::waitpid(-1, &status, WNOHANG), -1) << "a checking child was left behind";
}

// A YAML file OpenCV 4.6's parser loops on for ever (found by fuzzing): the child is
// stopped at its CPU limit, the error names the file and the limit, and the next file gets
// a new child. The limit is the checker's (the program's is 5 s; 0.5 s here keeps it quick).
TEST(LbpCascadeFile, AParserThatLoopsIsStoppedAtItsCpuLimit) {
  std::ifstream in(ERIFACE_FUZZ_REGRESSIONS "/fuzz_cascade_xml/yaml_parser_loops", std::ios::binary);
  const std::string loops((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_FALSE(loops.empty());
  CascadeChecker checker(0.5);
  try {
    parseLbpCascade(loops, "loops.yml", checker);
    ADD_FAILURE() << "a file OpenCV's parser loops on was accepted";
  } catch (const CascadeError& e) {
    EXPECT_NE(std::string(e.what()).find("loops.yml: OpenCV's parser ran 0.5 s of CPU time without finishing"),
              std::string::npos)
        << e.what();
  }
  EXPECT_TRUE(checker.lastHitCpuLimit());
  std::ifstream goodIn(kDefaultFaceCascade, std::ios::binary);
  const std::string good((std::istreambuf_iterator<char>(goodIn)), std::istreambuf_iterator<char>());
  EXPECT_FALSE(parseLbpCascade(good, "good.xml", checker).stages.empty());
  EXPECT_FALSE(checker.lastHitCpuLimit());
}

// Values no trained cascade has, which the fixed-point detector cannot hold: refused by
// the validation (a NaN threshold, leaves whose stage sum passes the int32 range). And a
// white 4096 x 4096 frame, whose integral image passes 2^32 (it wraps, defined): every
// window of a cascade that accepts everything is still found.
TEST(LbpCascadeFile, RefusesValuesOutsideTheDetectorsFixedPointRange) {
  const LbpCascade good = loadLbpCascade(kDefaultFaceCascade);
  EXPECT_NO_THROW(validateCascade(good));
  LbpCascade c = good;
  c.stages[2].threshold = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(validateCascade(c), CascadeError);
  c = good;
  c.weaks[5].left = 1e8f;
  EXPECT_THROW(validateCascade(c), CascadeError);
}

TEST(LbpDetector, AWhiteFrameOfTheLargestSizeIsScannedExactly) {
  LbpCascade c = loadLbpCascade(kDefaultFaceCascade);
  // One stage, one weak classifier, both leaves above the threshold: every window passes
  // if the cell sums are right (all equal on a flat frame: code 255, whatever the subset).
  c.stages = {{0, 1, -0.5f}};
  c.weaks.resize(1);
  c.weaks[0].left = c.weaks[0].right = 1.0f;
  DetectParams p;
  p.scaleFactor = 4.0;  // few scales: 4096, 1024, 256, 64 wide
  p.minNeighbors = 0;
  LbpDetector d(c, 4096, 4096, p);
  std::vector<uint8_t> white(4096u * 4096u, 255);
  (void)d.detect(GreyView{white.data(), 4096, 4096, 4096});
  EXPECT_GT(d.windowsEvaluated(), 1000000);
  EXPECT_EQ(static_cast<long>(d.candidates().size()),
            std::min<long>(d.windowsEvaluated(), LbpDetector::kMaxCandidates));
}

TEST(LbpDetector, AgreesWithOpenCvOnSyntheticPeople) {
  const LbpCascade c = loadLbpCascade(kDefaultFaceCascade);
  cv::CascadeClassifier cc(kDefaultFaceCascade);
  LbpDetector det(c, SynthCamera::kWidth, SynthCamera::kHeight);
  Tally t;
  cv::Mat bgr, grey;
  for (uint32_t seed : {41u, 42u, 43u, 44u}) {
    SynthCamera cam(seed, 480);
    for (int i = 0; i < 480; i += 8) {
      cam.render(i, bgr);
      cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
      const auto got = det.detect({grey.data, grey.cols, grey.rows, static_cast<int>(grey.step)});
      t.add(opencvDetect(cc, grey), got);
    }
  }
  std::printf("synthetic: OpenCV %d faces, matched %d (%d identical boxes), ours %d, extra %d\n", t.opencv, t.matched,
              t.exact, t.ours, t.extra);
  ASSERT_GT(t.opencv, 150);
  EXPECT_GE(t.matched, 0.98 * t.opencv);
  EXPECT_LE(t.extra, 0.02 * t.opencv);
}

std::vector<cv::Mat> photographs() {
  const std::filesystem::path dir = ERIFACE_TEST_IMAGES;
  std::vector<std::filesystem::path> files;
  if (std::filesystem::is_directory(dir))
    for (const auto& e : std::filesystem::directory_iterator(dir)) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  std::vector<cv::Mat> out;
  for (const auto& f : files) {
    cv::Mat grey = cv::imread(f.string(), cv::IMREAD_GRAYSCALE);
    if (grey.empty() || grey.cols < 45 || grey.rows < 45) continue;
    out.push_back(grey);
  }
  return out;
}

// The product's settings on ~120 photographs (faces and not) at their size, and on the
// portraits among them at six sizes, mirrored and not.
TEST(LbpDetector, AgreesWithOpenCvOnPhotographs) {
  const LbpCascade c = loadLbpCascade(kDefaultFaceCascade);
  cv::CascadeClassifier cc(kDefaultFaceCascade);
  Tally t;
  int images = 0;
  auto run = [&](const cv::Mat& grey) {
    ++images;
    LbpDetector det(c, grey.cols, grey.rows);
    t.add(opencvDetect(cc, grey), det.detect({grey.data, grey.cols, grey.rows, static_cast<int>(grey.step)}));
  };
  for (const cv::Mat& grey : photographs()) run(grey);
  const std::filesystem::path dir = ERIFACE_TEST_IMAGES;
  int portraits = 0;
  for (const char* name : {"messi5.jpg", "astronaut.png", "grace_hopper.jpg", "camera.png", "basketball1.png"}) {
    const cv::Mat src = cv::imread((dir / name).string(), cv::IMREAD_GRAYSCALE);
    if (src.empty()) continue;
    ++portraits;
    for (double s : {0.6, 0.8, 1.25, 1.6, 2.0})
      for (bool mirror : {false, true}) {
        cv::Mat g;
        cv::resize(src, g, {}, s, s, cv::INTER_AREA);
        if (mirror) cv::flip(g, g, 1);
        run(g);
      }
  }
  std::printf("photographs: %d images, OpenCV %d detections, matched %d (%d identical boxes), ours %d, extra %d\n",
              images, t.opencv, t.matched, t.exact, t.ours, t.extra);
  ASSERT_EQ(portraits, 5) << "run scripts/fetch-test-images.sh";
  ASSERT_GE(images, 150);
  ASSERT_GE(t.opencv, 20);
  EXPECT_GE(t.matched, 0.98 * t.opencv);
  EXPECT_LE(t.extra, 0.02 * t.opencv);
}

// Every accepted window (minNeighbors 0: no grouping) of four LBP cascades, window for
// window, on the photographs: the evaluator, the scaling and the stepping are OpenCV's.
TEST(LbpDetector, SameRawWindowsAsOpenCvForFourCascades) {
  const auto images = photographs();
  ASSERT_GE(images.size(), 100u) << "run scripts/fetch-test-images.sh";
  long total = 0, same = 0, ours = 0;
  for (const char* name : {"lbpcascade_frontalface_improved", "lbpcascade_frontalface", "lbpcascade_profileface",
                           "lbpcascade_frontalcatface"}) {
    const std::string path = std::string("/usr/share/opencv4/lbpcascades/") + name + ".xml";
    const LbpCascade c = loadLbpCascade(path);
    cv::CascadeClassifier cc(path);
    DetectParams p;
    p.minNeighbors = 0;
    for (size_t i = 0; i < images.size(); i += 5) {
      const cv::Mat& grey = images[i];
      std::vector<cv::Rect> ref;
      cc.detectMultiScale(grey, ref, 1.1, 0);
      LbpDetector det(c, grey.cols, grey.rows, p);
      det.detect({grey.data, grey.cols, grey.rows, static_cast<int>(grey.step)});
      auto key = [](int x, int y, int w, int h) { return std::tuple(x, y, w, h); };
      std::multiset<std::tuple<int, int, int, int>> mine;
      for (const Box& raw : det.candidates()) {
        const Box b = clipToFrame(raw, grey.cols, grey.rows);
        mine.insert(key(b.x, b.y, b.width, b.height));
      }
      ours += static_cast<long>(mine.size());
      total += static_cast<long>(ref.size());
      for (const auto& r : ref) {
        auto it = mine.find(key(r.x, r.y, r.width, r.height));
        if (it != mine.end())
          ++same, mine.erase(it);
        else
          std::printf("  %s, image %zu (%dx%d): OpenCV's window %d,%d %dx%d not found\n", name, i, grey.cols, grey.rows,
                      r.x, r.y, r.width, r.height);
      }
      for (const auto& [x, y, w, h] : mine)
        std::printf("  %s, image %zu (%dx%d): extra window %d,%d %dx%d\n", name, i, grey.cols, grey.rows, x, y, w, h);
      EXPECT_FALSE(det.candidatesOverflowed());
    }
  }
  std::printf("raw windows: OpenCV %ld, ours %ld, identical %ld\n", total, ours, same);
  ASSERT_GT(total, 300);
  EXPECT_GE(same, total * 999 / 1000);
  EXPECT_LE(ours - same, total / 1000);
}

TEST(LbpDetector, DetectionAllocatesNothing) {
  const LbpCascade c = loadLbpCascade(kDefaultFaceCascade);
  LbpDetector det(c, SynthCamera::kWidth, SynthCamera::kHeight);
  SynthCamera cam(45, 48);
  cv::Mat bgr, grey;
  cam.render(30, bgr);
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  const GreyView v{grey.data, grey.cols, grey.rows, static_cast<int>(grey.step)};
  det.detect(v);
  test::AllocationScope counter;
  const auto full = det.detect(v);
  ASSERT_EQ(full.size(), 1u);
  const Box b = full[0].box;
  const auto near = det.detectIn(v, {b.x - b.width / 2, b.y - b.height / 2, 2 * b.width, 2 * b.height}, 3,
                                 b.width * 4 / 5, b.width * 5 / 4);
  EXPECT_EQ(counter.count(), 0u);
  ASSERT_EQ(near.size(), 1u);
  EXPECT_GT(iou(near[0].box, b), 0.8f);
}

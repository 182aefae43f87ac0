#include "cascade/cascade_file.hpp"

#include <filesystem>
#include <opencv2/core.hpp>

namespace eriface {

namespace {

[[noreturn]] void fail(const std::string& path, const std::string& what) { throw CascadeError(path + ": " + what); }

}  // namespace

LbpCascade loadLbpCascade(const std::string& path) {
  if (!std::filesystem::exists(path))
    fail(path, "no such cascade file (Debian's opencv-data package installs them in /usr/share/opencv4/lbpcascades)");
  cv::FileStorage fs;
  try {
    if (!fs.open(path, cv::FileStorage::READ)) fail(path, "cannot be read as an OpenCV cascade (XML or YAML)");
  } catch (const cv::Exception& e) {
    fail(path, std::string("is not a valid cascade file: ") + e.what());
  }
  LbpCascade c;
  try {
    const cv::FileNode root = fs.getFirstTopLevelNode();
    if (root.empty() || root["stages"].empty())
      fail(path, "has no <cascade> with <stages> (an old-format Haar cascade is not supported)");
    const std::string stageType = static_cast<std::string>(root["stageType"]);
    const std::string featureType = static_cast<std::string>(root["featureType"]);
    if (stageType != "BOOST") fail(path, "stageType is '" + stageType + "', expected BOOST");
    if (featureType != "LBP")
      fail(path, "featureType is '" + featureType + "', expected LBP (Haar and HOG cascades are not supported)");
    c.windowWidth = static_cast<int>(root["width"]);
    c.windowHeight = static_cast<int>(root["height"]);
    const cv::FileNode fp = root["featureParams"];
    if (!fp.empty() && !fp["maxCatCount"].empty() && static_cast<int>(fp["maxCatCount"]) != 256)
      fail(path, "LBP features must have 256 categories");
    int stageIndex = 0;
    for (const auto& st : root["stages"]) {
      LbpCascade::Stage s;
      s.firstWeak = static_cast<int>(c.weaks.size());
      s.threshold = static_cast<float>(static_cast<double>(st["stageThreshold"]));
      for (const auto& wn : st["weakClassifiers"]) {
        std::vector<int> nodes;
        std::vector<double> leaves;
        wn["internalNodes"] >> nodes;
        wn["leafValues"] >> leaves;
        if (nodes.size() != 11 || leaves.size() != 2)
          fail(path, "stage " + std::to_string(stageIndex) +
                         ": a weak classifier is not a stump with a 256-bit category set (11 node values, 2 leaves)");
        LbpCascade::Weak w;
        w.feature = nodes[2];
        for (size_t i = 0; i < 8; ++i) w.subset[i] = static_cast<int32_t>(nodes[3 + i]);
        w.left = static_cast<float>(leaves[0]);
        w.right = static_cast<float>(leaves[1]);
        c.weaks.push_back(w);
      }
      s.weakCount = static_cast<int>(c.weaks.size()) - s.firstWeak;
      c.stages.push_back(s);
      ++stageIndex;
    }
    for (const auto& fn : root["features"]) {
      std::vector<int> r;
      fn["rect"] >> r;
      if (r.size() != 4) fail(path, "a feature's rect does not have 4 numbers");
      c.features.push_back({r[0], r[1], r[2], r[3]});
    }
  } catch (const cv::Exception& e) {
    fail(path, std::string("malformed cascade: ") + e.what());
  }
  try {
    validateCascade(c);
  } catch (const CascadeError& e) {
    fail(path, e.what());
  }
  return c;
}

}  // namespace eriface

// The Prometheus textfile: every family has its HELP and TYPE before its samples, every
// sample line is `name{labels} value` with the value a number, counters end in _total,
// label values are escaped, and the figures are the snapshot's.
#include <gtest/gtest.h>

#include <cstdio>
#include <map>
#include <sstream>
#include <string>

#include "service/metrics.hpp"
#include "service/service.hpp"
#include "util/alloc_count.hpp"

namespace eriface {
namespace {

bool isNameChar(char ch) { return (ch >= 'a' && ch <= 'z') || (ch >= '0' && ch <= '9') || ch == '_'; }

// A metric name at `i`; false if none.
bool readName(const std::string& line, size_t& i, std::string& name) {
  const size_t from = i;
  while (i < line.size() && isNameChar(line[i])) ++i;
  name = line.substr(from, i - from);
  return !name.empty() && !(name[0] >= '0' && name[0] <= '9');
}

// `name{key="value",...} number`, label values with \\, \" and \n escapes: the sample's
// name, its name with the labels as written (the key of `values`), and its value.
bool parseSample(const std::string& line, std::string& name, std::string& key, double& v) {
  size_t i = 0;
  if (!readName(line, i, name)) return false;
  if (i < line.size() && line[i] == '{') {
    ++i;
    while (true) {
      std::string label;
      if (!readName(line, i, label) || i + 1 >= line.size() || line[i] != '=' || line[i + 1] != '"') return false;
      for (i += 2; i < line.size() && line[i] != '"'; ++i)
        if (line[i] == '\\' && ++i >= line.size()) return false;
      if (i >= line.size()) return false;
      ++i;
      if (i < line.size() && line[i] == ',') {
        ++i;
        continue;
      }
      if (i < line.size() && line[i] == '}') {
        ++i;
        break;
      }
      return false;
    }
  }
  key = line.substr(0, i);
  if (i >= line.size() || line[i] != ' ') return false;
  const std::string num = line.substr(i + 1);
  if (num.empty() || num.find(' ') != std::string::npos) return false;
  size_t used = 0;
  try {
    v = std::stod(num, &used);
  } catch (const std::exception&) {
    return false;
  }
  return used == num.size();
}

TEST(Metrics, TextFormatIsWellFormedAndCarriesTheSnapshot) {
  MetricsSnapshot m;
  m.version = "0.1.0";
  m.model = "/srv/models/a \"b\"\\c\nd.erim";
  m.startTimeS = 1797710000.125;
  m.fps = 23.95;
  m.latencyP50S = 0.021;
  m.latencyP99S = 0.0357;
  m.framesCaptured = 5760;
  m.framesShown = 5747;
  m.dropsVision = 2;
  m.dropsRender = 11;
  m.cameraUp = true;
  m.calibrated = true;
  m.calibrationsAccepted = 5;
  m.calibrationsRejected = 1;
  m.cameraLosses = 3;
  m.enrollmentsDone = 1;
  const std::string text = formatPrometheus(m);
  std::istringstream in(text);
  std::map<std::string, std::string> typed;
  std::map<std::string, double> values;
  std::string helped;
  for (std::string line; std::getline(in, line);) {
    std::string name, key;
    if (line.rfind("# HELP ", 0) == 0) {
      size_t i = 7;
      ASSERT_TRUE(readName(line, i, name) && i + 1 < line.size() && line[i] == ' ') << line;
      helped = name;
    } else if (line.rfind("# TYPE ", 0) == 0) {
      size_t i = 7;
      ASSERT_TRUE(readName(line, i, name) && i < line.size() && line[i] == ' ') << line;
      const std::string type = line.substr(i + 1);
      ASSERT_TRUE(type == "gauge" || type == "counter") << line;
      EXPECT_EQ(name, helped) << "TYPE without its HELP: " << line;
      EXPECT_FALSE(typed.count(name)) << "family twice: " << line;
      typed[name] = type;
      if (type == "counter") {
        EXPECT_TRUE(name.ends_with("_total")) << line;
      }
    } else {
      double v = 0;
      ASSERT_TRUE(parseSample(line, name, key, v)) << "not a sample line: " << line;
      ASSERT_TRUE(typed.count(name)) << "sample before its TYPE: " << line;
      values[key] = v;
    }
  }
  EXPECT_EQ(values.at("eriface_up"), 1);
  EXPECT_DOUBLE_EQ(values.at("eriface_start_time_seconds"), 1797710000.125);
  EXPECT_DOUBLE_EQ(values.at("eriface_fps"), 23.95);
  EXPECT_DOUBLE_EQ(values.at("eriface_latency_p99_seconds"), 0.0357);
  EXPECT_EQ(values.at("eriface_frames_captured_total"), 5760);
  EXPECT_EQ(values.at("eriface_frames_shown_total"), 5747);
  EXPECT_EQ(values.at("eriface_frames_dropped_total{stage=\"vision\"}"), 2);
  EXPECT_EQ(values.at("eriface_frames_dropped_total{stage=\"render\"}"), 11);
  EXPECT_EQ(values.at("eriface_camera_up"), 1);
  EXPECT_EQ(values.at("eriface_face_tracked"), 0);
  EXPECT_EQ(values.at("eriface_calibrations_total{result=\"accepted\"}"), 5);
  EXPECT_EQ(values.at("eriface_calibrations_total{result=\"rejected\"}"), 1);
  EXPECT_EQ(values.at("eriface_camera_losses_total"), 3);
  EXPECT_EQ(values.at("eriface_enrollments_total{result=\"done\"}"), 1);
  // The model's path with a quote, a backslash and a line feed, escaped on one line.
  EXPECT_NE(text.find(R"(model="/srv/models/a \"b\"\\c\nd.erim")"), std::string::npos) << text;
  m.up = false;
  EXPECT_NE(formatPrometheus(m).find("\neriface_up 0\n"), std::string::npos);
}

TEST(Metrics, TheTestsLineParserRefusesMalformedLines) {
  std::string name, key;
  double v = 0;
  EXPECT_TRUE(parseSample("a_b{x=\"1\",y=\"q\\\"r\"} 2.5", name, key, v));
  EXPECT_EQ(v, 2.5);
  for (const char* bad : {"a_b{x=\"1} 2", "a_b{x=1} 2", "a_b 2 3", "a_b", "9a 1", "a_b{x=\"1\"} two", "a_b  1"})
    EXPECT_FALSE(parseSample(bad, name, key, v)) << bad;
}

TEST(Metrics, LabelValuesAreEscaped) {
  EXPECT_EQ(prometheusLabelValue("plain"), "plain");
  EXPECT_EQ(prometheusLabelValue("a\"b"), "a\\\"b");
  EXPECT_EQ(prometheusLabelValue("a\\b"), "a\\\\b");
  EXPECT_EQ(prometheusLabelValue("a\nb"), "a\\nb");
}

// The supervisor writes a statistics line every 10 s for months: the line and its journal
// fields go out without a heap allocation (the call took a std::string before: one each).
TEST(Service, TheStatisticsLineAllocatesNothing) {
  Service service;
  JournalFields f;
  f.fps = 24.0;
  f.face = "tracking";
  char line[256];
  std::snprintf(line, sizeof line, "%.1f fps, camera %s, face %s, %s, latency p50 %.0f ms p99 %.0f ms, %d drops", 24.0,
                "ok", "tracking", "calibrated", 18.0, 25.0, 0);
  const uint64_t before = threadHeapAllocations();
  service.logStats(line, f);
  EXPECT_EQ(threadHeapAllocations() - before, 0u);
}

}  // namespace
}  // namespace eriface

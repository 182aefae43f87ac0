// The Prometheus textfile: every family has its HELP and TYPE before its samples, every
// sample line is `name{labels} value` with the value a number, counters end in _total,
// label values are escaped, and the figures are the snapshot's.
#include <gtest/gtest.h>

#include <map>
#include <regex>
#include <sstream>
#include <string>

#include "service/metrics.hpp"

namespace eriface {
namespace {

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
  const std::regex sample(
      R"(^([a-z_][a-z0-9_]*)(\{([a-z_][a-z0-9_]*="([^"\\]|\\.)*",?)+\})? (-?[0-9.e+]+|NaN|[+-]Inf)$)");
  const std::regex help(R"(^# HELP ([a-z_][a-z0-9_]*) .+$)"), type(R"(^# TYPE ([a-z_][a-z0-9_]*) (gauge|counter)$)");
  std::map<std::string, std::string> typed;
  std::map<std::string, double> values;
  std::string helped;
  for (std::string line; std::getline(in, line);) {
    std::smatch mt;
    if (std::regex_match(line, mt, help)) {
      helped = mt[1];
    } else if (std::regex_match(line, mt, type)) {
      EXPECT_EQ(mt[1].str(), helped) << "TYPE without its HELP: " << line;
      EXPECT_FALSE(typed.count(mt[1])) << "family twice: " << line;
      typed[mt[1]] = mt[2];
      if (mt[2] == "counter") {
        EXPECT_TRUE(mt[1].str().ends_with("_total")) << line;
      }
    } else {
      ASSERT_TRUE(std::regex_match(line, mt, sample)) << "not a sample line: " << line;
      ASSERT_TRUE(typed.count(mt[1])) << "sample before its TYPE: " << line;
      values[mt[1].str() + mt[2].str()] = std::stod(mt[5]);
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

TEST(Metrics, LabelValuesAreEscaped) {
  EXPECT_EQ(prometheusLabelValue("plain"), "plain");
  EXPECT_EQ(prometheusLabelValue("a\"b"), "a\\\"b");
  EXPECT_EQ(prometheusLabelValue("a\\b"), "a\\\\b");
  EXPECT_EQ(prometheusLabelValue("a\nb"), "a\\nb");
}

}  // namespace
}  // namespace eriface

// The service's statistics in Prometheus' text exposition format (version 0.0.4), for the
// textfile collector of node-exporter (Debian's prometheus-node-exporter reads every
// *.prom file in /var/lib/prometheus/node-exporter): the supervisor writes the file
// atomically every [stats] journal_interval_s, the same figures as the journal's line, and
// a last time at a clean stop with eriface_up 0. Counters count from the process's start;
// eriface_start_time_seconds tells a restart from a reset.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

namespace eriface {

struct MetricsSnapshot {
  bool up = true;  // false: the last file of a clean stop
  std::string version, model;
  double startTimeS = 0;                    // the process's start, seconds since the epoch (wall clock)
  double fps = 0;                           // frames shown per second over the last interval
  double latencyP50S = 0, latencyP99S = 0;  // capture to shown, over the last statistics interval
  uint64_t framesCaptured = 0, framesShown = 0, dropsVision = 0, dropsRender = 0;
  bool cameraUp = false, faceTracked = false, calibrated = false, personalModel = false;
  uint64_t calibrationsAccepted = 0, calibrationsRejected = 0, cameraLosses = 0;
  uint64_t enrollmentsDone = 0, enrollmentsFailed = 0;
};

// A label value as the format wants it: backslash, double quote and line feed escaped.
std::string prometheusLabelValue(std::string_view v);

// The whole file: HELP and TYPE before each metric family, one sample a line.
std::string formatPrometheus(const MetricsSnapshot& m);

}  // namespace eriface

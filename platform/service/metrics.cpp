#include "service/metrics.hpp"

#include <cmath>
#include <cstdio>

namespace eriface {
namespace {

class Writer {
 public:
  void family(const char* name, const char* type, const char* help) {
    out_ += "# HELP ";
    out_ += name;
    out_ += ' ';
    out_ += help;
    out_ += "\n# TYPE ";
    out_ += name;
    out_ += ' ';
    out_ += type;
    out_ += '\n';
  }
  void sample(const char* name, double v, const std::string& labels = {}) {
    out_ += name;
    if (!labels.empty()) out_ += '{' + labels + '}';
    char buf[40];
    // Integers exactly (counters past 2^53 are years of frames away), the rest to 15 digits (a start time in seconds
    // needs 13).
    if (!std::isfinite(v))
      std::snprintf(buf, sizeof buf, " %s\n", std::isnan(v) ? "NaN" : (v > 0 ? "+Inf" : "-Inf"));
    else if (v == std::floor(v) && std::fabs(v) < 1e15)
      std::snprintf(buf, sizeof buf, " %.0f\n", v);
    else
      std::snprintf(buf, sizeof buf, " %.15g\n", v);
    out_ += buf;
  }
  void one(const char* name, const char* type, const char* help, double v) {
    family(name, type, help);
    sample(name, v);
  }
  std::string take() { return std::move(out_); }

 private:
  std::string out_;
};

double flag(bool b) { return b ? 1.0 : 0.0; }
double count(uint64_t n) { return static_cast<double>(n); }

}  // namespace

std::string prometheusLabelValue(std::string_view v) {
  std::string out;
  out.reserve(v.size());
  for (const char ch : v) {
    if (ch == '\\')
      out += "\\\\";
    else if (ch == '"')
      out += "\\\"";
    else if (ch == '\n')
      out += "\\n";
    else
      out += ch;
  }
  return out;
}

std::string formatPrometheus(const MetricsSnapshot& m) {
  Writer w;
  w.one("eriface_up", "gauge", "1 while the service runs; 0 in the file its clean stop leaves", flag(m.up));
  w.family("eriface_info", "gauge", "the program's version and the model in use (always 1)");
  w.sample("eriface_info", 1,
           "version=\"" + prometheusLabelValue(m.version) + "\",model=\"" + prometheusLabelValue(m.model) + "\"");
  w.one("eriface_start_time_seconds", "gauge", "when the process started, seconds since the epoch", m.startTimeS);
  w.one("eriface_fps", "gauge", "frames shown per second over the last interval", m.fps);
  w.one("eriface_latency_p50_seconds", "gauge",
        "median time from capture to screen over the last statistics interval (since start at start and exit)",
        m.latencyP50S);
  w.one("eriface_latency_p99_seconds", "gauge",
        "99th percentile of the time from capture to screen over the last statistics interval (since start at start "
        "and exit)",
        m.latencyP99S);
  w.one("eriface_frames_captured_total", "counter", "frames the camera delivered", count(m.framesCaptured));
  w.one("eriface_frames_shown_total", "counter", "frames drawn on the screen", count(m.framesShown));
  w.family("eriface_frames_dropped_total", "counter",
           "frames overwritten before the next stage took them (vision: a camera frame; render: an estimate)");
  w.sample("eriface_frames_dropped_total", count(m.dropsVision), "stage=\"vision\"");
  w.sample("eriface_frames_dropped_total", count(m.dropsRender), "stage=\"render\"");
  w.one("eriface_camera_up", "gauge", "1 while the camera delivers frames", flag(m.cameraUp));
  w.one("eriface_face_tracked", "gauge", "1 while a face is tracked", flag(m.faceTracked));
  w.one("eriface_calibrated", "gauge", "1 when a neutral face is calibrated", flag(m.calibrated));
  w.one("eriface_personal_model", "gauge", "1 while an enrolled visitor's personal model is in use",
        flag(m.personalModel));
  w.family("eriface_calibrations_total", "counter", "neutral calibrations by result");
  w.sample("eriface_calibrations_total", count(m.calibrationsAccepted), "result=\"accepted\"");
  w.sample("eriface_calibrations_total", count(m.calibrationsRejected), "result=\"rejected\"");
  w.one("eriface_camera_losses_total", "counter", "times the camera went away", count(m.cameraLosses));
  w.family("eriface_enrollments_total", "counter", "enrollments by result (done: a personal model fitted)");
  w.sample("eriface_enrollments_total", count(m.enrollmentsDone), "result=\"done\"");
  w.sample("eriface_enrollments_total", count(m.enrollmentsFailed), "result=\"failed\"");
  return w.take();
}

}  // namespace eriface

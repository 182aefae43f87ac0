#include "config.hpp"

#include <toml++/toml.h>

#include <filesystem>
#include <functional>
#include <map>

#include "cli_error.hpp"
#include "pipeline/enrollment.hpp"
#include "util/read_file.hpp"

namespace eriface {

namespace {

struct Key {
  std::function<void(const toml::node&, const std::string& where)> set;
};

std::string where(const std::string& file, const toml::node& n, const std::string& key) {
  return file + ":" + std::to_string(n.source().begin.line) + ": " + key;
}

}  // namespace

std::string defaultModelPath() {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  std::vector<fs::path> candidates = {"models/default.erim"};
  if (!ec) candidates.push_back(exe.parent_path().parent_path() / "share/eriface/default.erim");
#ifdef ERIFACE_SOURCE_MODEL
  candidates.push_back(ERIFACE_SOURCE_MODEL);
#endif
  for (const auto& c : candidates)
    if (fs::exists(c, ec)) return c.string();
  return candidates.front().string();
}

Config loadConfig(const std::string& path) {
  // A config is a few hundred bytes; 1 MiB is a file that is not one.
  std::string text;
  try {
    text = readFileCapped(path, 1u << 20, "config");
  } catch (const FileReadError& e) {
    if (e.kind() == FileReadError::Kind::Missing) throw UsageError(path + ": no such config file");
    throw UsageError(e.what());
  }
  return parseConfig(text, path);
}

Config parseConfig(std::string_view text, const std::string& path) {
  Config c;
  toml::table t;
  try {
    t = toml::parse(text, path);
  } catch (const toml::parse_error& e) {
    throw UsageError(path + ":" + std::to_string(e.source().begin.line) +
                     ": not valid TOML: " + std::string(e.description()));
  }
  auto str = [&](std::string& dst) {
    return [&dst](const toml::node& n, const std::string& w) {
      if (!n.is_string()) throw UsageError(w + " must be a string");
      dst = n.as_string()->get();
    };
  };
  auto boolean = [&](bool& dst) {
    return [&dst](const toml::node& n, const std::string& w) {
      if (!n.is_boolean()) throw UsageError(w + " must be true or false");
      dst = n.as_boolean()->get();
    };
  };
  auto integer = [&](int& dst, long lo, long hi) {
    return [&dst, lo, hi](const toml::node& n, const std::string& w) {
      if (!n.is_integer()) throw UsageError(w + " must be an integer");
      const long v = static_cast<long>(n.as_integer()->get());
      if (v < lo || v > hi)
        throw UsageError(w + " = " + std::to_string(v) + " is outside " + std::to_string(lo) + "-" +
                         std::to_string(hi));
      dst = static_cast<int>(v);
    };
  };
  auto real = [&](double& dst, double lo, double hi) {
    return [&dst, lo, hi](const toml::node& n, const std::string& w) {
      double v;
      if (n.is_floating_point())
        v = n.as_floating_point()->get();
      else if (n.is_integer())
        v = static_cast<double>(n.as_integer()->get());
      else
        throw UsageError(w + " must be a number");
      if (!(v >= lo && v <= hi))
        throw UsageError(w + " = " + std::to_string(v) + " is outside " + std::to_string(lo) + "-" +
                         std::to_string(hi));
      dst = v;
    };
  };
  // A list of enrollment step names, each checked against the built-in steps.
  auto steps = [&](std::vector<std::string>& dst) {
    return [&dst](const toml::node& n, const std::string& w) {
      if (!n.is_array()) throw UsageError(w + " must be a list of expression names");
      dst.clear();
      for (const auto& e : *n.as_array()) {
        if (!e.is_string()) throw UsageError(w + " must be a list of expression names (strings)");
        dst.push_back(e.as_string()->get());
      }
      try {
        (void)makeEnrollmentPlan(dst);
      } catch (const std::invalid_argument& e) {
        throw UsageError(w + ": " + e.what());
      }
    };
  };
  auto oneOf = [&](std::string& dst, std::vector<std::string> allowed) {
    return [&dst, allowed](const toml::node& n, const std::string& w) {
      if (!n.is_string()) throw UsageError(w + " must be a string");
      const std::string v = n.as_string()->get();
      for (const auto& a : allowed)
        if (v == a || v.rfind(a + ":", 0) == 0) {
          dst = v;
          return;
        }
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      throw UsageError(w + " = \"" + v + "\" is not one of " + list);
    };
  };
  const std::map<std::string, std::map<std::string, Key>> schema = {
      {"source",
       {{"uri", {str(c.source)}},
        {"free_run", {boolean(c.freeRun)}},
        {"width", {integer(c.captureWidth, 64, 4096)}},
        {"height", {integer(c.captureHeight, 48, 4096)}},
        {"fps", {real(c.captureFps, 1, 120)}},
        {"input", {integer(c.captureInput, -1, 255)}}}},
      {"display",
       {{"kind", {oneOf(c.display, {"headless", "none", "kms"})}},
        {"width", {integer(c.width, 64, 4096)}},
        {"height", {integer(c.height, 64, 4096)}},
        {"device", {str(c.kmsDevice)}},
        {"connector", {str(c.kmsConnector)}},
        {"mode", {str(c.kmsMode)}},
        {"overlay", {boolean(c.overlay)}},
        {"head_rows", {integer(c.headRows, 40, 200)}},
        {"head_cols", {integer(c.headCols, 48, 240)}}}},
      {"avatar",
       {{"file", {str(c.avatarFile)}}, {"morphs", {oneOf(c.avatarScheme, {"auto", "arkit", "valid", "points"})}}}},
      {"gpio",
       {{"enabled", {boolean(c.gpioEnabled)}},
        {"chip", {str(c.gpioChip)}},
        {"line", {integer(c.gpioLine, 0, 4095)}},
        {"active_low", {boolean(c.gpioActiveLow)}},
        {"bias", {oneOf(c.gpioBias, {"pull-up", "pull-down", "disable", "as-is"})}},
        {"long_press_s", {real(c.longPress, 0.5, 30)}},
        {"double_press_ms", {integer(c.doublePressMs, 0, 1000)}},
        {"debounce_ms", {integer(c.debounceMs, 1, 200)}}}},
      {"enrollment",
       {{"enabled", {boolean(c.enrollmentEnabled)}},
        {"expressions", {steps(c.enrollmentSteps)}},
        {"hold_s", {real(c.enrollmentHold, 1, 6)}}}},
      {"model", {{"path", {str(c.model)}}}},
      {"calibration",
       {{"state_dir", {str(c.stateDir)}},
        {"frames", {integer(c.calibrationFrames, 4, 240)}},
        {"timeout_s", {real(c.calibrationTimeout, 0.5, 60)}},
        {"from_start", {boolean(c.calibrateFromStart)}}}},
      {"filter",
       {{"min_cutoff_hz", {real(c.minCutoff, 0.01, 50)}},
        {"beta", {real(c.beta, 0, 10)}},
        {"eyelid_beta", {real(c.eyelidBeta, 0, 10)}}}},
      {"stats",
       {{"journal_interval_s", {real(c.journalInterval, 1, 3600)}}, {"prometheus_file", {str(c.prometheusFile)}}}},
      {"testing",
       {{"stall_vision_after_frames", {integer(c.stallVisionAfterFrames, 0, 100000000)}},
        {"stall_file", {str(c.stallFile)}},
        {"fit_delay_ms", {integer(c.fitDelayMs, 0, 60000)}},
        {"camera_lost_after_frames", {integer(c.cameraLostAfterFrames, 0, 100000000)}},
        {"camera_lost_for_s", {real(c.cameraLostForS, 0, 3600)}},
        {"display_lost_after_frames", {integer(c.displayLostAfterFrames, 0, 100000000)}},
        {"display_lost_for_s", {real(c.displayLostForS, 0, 3600)}},
        {"capture_held_off_every_frames", {integer(c.captureHeldOffEveryFrames, 0, 100000000)}},
        {"capture_held_off_ms", {integer(c.captureHeldOffMs, 0, 10000)}}}},
  };
  for (const auto& [section, node] : t) {
    const std::string s(section.str());
    const auto sec = schema.find(s);
    if (sec == schema.end()) throw UsageError(where(path, node, "[" + s + "]") + " is not a known section");
    if (!node.is_table()) throw UsageError(where(path, node, s) + " must be a table ([" + s + "])");
    for (const auto& [key, value] : *node.as_table()) {
      const std::string k(key.str());
      const auto it = sec->second.find(k);
      if (it == sec->second.end()) throw UsageError(where(path, value, s + "." + k) + " is not a known key");
      it->second.set(value, where(path, value, s + "." + k));
    }
  }
  return c;
}

}  // namespace eriface

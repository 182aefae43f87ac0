// The program's configuration: TOML (Debian's tomlplusplus), /etc/eriface/eriface.toml or
// --config F; every key has a default (systemd/eriface.toml.example lists them all); an
// unknown key, a wrong type or an out-of-range value is an error naming the key and line.
// Command-line flags override the file.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace eriface {

struct Config {
  // [source]
  std::string source = "synth:seed=1";
  bool freeRun = false;
  int captureWidth = 320, captureHeight = 240;  // cameras: wanted size (the nearest is taken)
  double captureFps = 24;
  int captureInput = -1;  // V4L2 input (VIDIOC_S_INPUT); -1: as the driver has it
  // [display]
  std::string display = "headless";
  int width = 640, height = 480;  // headless; KMS uses the screen's mode
  std::string kmsDevice, kmsConnector, kmsMode;
  bool overlay = false;  // start with the debug overlay on (the long press toggles it)
  // The on-screen avatar's head grid: coarser than the synthetic camera's 150 x 180, which
  // looks the same at kiosk resolution and renders ~40 % faster on software GL.
  int headRows = 100, headCols = 120;
  // [avatar] a glTF 2.0 file (.glb / .gltf) instead of the built-in head; its morph targets
  // named as ARKit's blendshapes or as the VALID avatars' ("auto": the one that names more)
  std::string avatarFile;
  std::string avatarScheme = "auto";
  // [gpio] the calibration button
  bool gpioEnabled = false;
  std::string gpioChip = "gpiochip0";
  int gpioLine = 17;
  bool gpioActiveLow = true;
  std::string gpioBias = "pull-up";
  double longPress = 2.0;  // seconds: toggles the debug overlay
  int debounceMs = 20;
  int doublePressMs = 400;  // a second press this soon: the double press (enrollment); 0: off
  // [enrollment]
  bool enrollmentEnabled = true;             // false: no enrollment, and a saved personal model is removed at start
  std::vector<std::string> enrollmentSteps;  // empty: every built-in expression
  double enrollmentHold = 2.2;               // seconds each expression is held
  // [model]
  std::string model;  // empty: defaultModelPath()
  // [calibration]
  std::string stateDir = "/var/lib/eriface";
  int calibrationFrames = 24;
  double calibrationTimeout = 5.0;  // seconds
  bool calibrateFromStart = false;
  bool enrollFromStart = false;  // --enroll-from-start (tests, measurements)
  // [filter]
  double minCutoff = 1.5, beta = 0.02, eyelidBeta = 0.5;
  // [stats]
  double journalInterval = 10.0;  // seconds between journal lines
  std::string prometheusFile;     // the statistics for node-exporter's textfile collector ("": none)
  // [testing] (only for tests: never set these on a kiosk)
  int stallVisionAfterFrames = 0;
  std::string stallFile;  // the vision stage hangs once this file exists

  int fitDelayMs = 0;  // a finished enrollment fit is held back this long

  int cameraLostAfterFrames = 0;      // the source goes away after this many frames ...
  double cameraLostForS = 0;          // ... for this long, then comes back
  int displayLostAfterFrames = 0;     // headless: the display "goes away" after this many frames ...
  double displayLostForS = 0;         // ... and cannot be opened again for this long
  int captureHeldOffEveryFrames = 0;  // the capture thread is held off after every this many frames ...
  int captureHeldOffMs = 60;          // ... for this long, before it hands the frame on
};

inline constexpr const char* kDefaultConfigPath = "/etc/eriface/eriface.toml";

// The default model: ./models/default.erim, else the installed one (<prefix>/share/eriface/
// default.erim next to <prefix>/bin/eriface), else the source tree's this program was built from.
std::string defaultModelPath();

// Reads `path` over the defaults. Throws ConfigError (a UsageError) naming file, line, key.
Config loadConfig(const std::string& path);
// The same from the file's text (`path` names it in the messages).
Config parseConfig(std::string_view text, const std::string& path);

}  // namespace eriface

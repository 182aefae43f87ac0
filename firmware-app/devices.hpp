// `eriface run`'s devices, opened from the config: the frame source (camera, file or the
// synthetic person), the screen and the calibration button. A device the config asks for
// that the machine lacks is an error naming it; all of them are named at once.
#pragma once

#include <memory>
#include <stdexcept>
#include <string>

#include "commands.hpp"
#include "config.hpp"
#include "display/kms_display.hpp"
#include "gpio/gpio_button.hpp"
#include "source/frame_source.hpp"

namespace eriface {

// Devices the config asks for are missing: one line per device (main prints it).
class DeviceError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Devices {
  std::unique_ptr<FrameSource> source;
  std::unique_ptr<RenderTarget> screen;  // kms displays (and the tests' losing one) only
  std::unique_ptr<GpioButton> button;    // [gpio] enabled only
};

// What kind of source and display the config names (checked: UsageError otherwise).
struct DeviceKinds {
  bool synth = false, file = false, v4l2 = false, libcamera = false;
  bool kms = false;
};
DeviceKinds deviceKinds(Config& cfg);

// The button of [gpio] (also to take it back after its chip went away; `chip` non-empty:
// that chip instead of [gpio] chip). Throws GpioError.
std::unique_ptr<GpioButton> openButton(const Config& cfg, const std::string& chip = "");
// Opens the camera, the screen, the button and a file: source. Throws DeviceError for
// missing devices, UsageError for a bad file.
Devices openDevices(const Config& cfg, const DeviceKinds& kinds);
// Then (once the model has loaded, so that a bad model is reported before the wait) the
// synthetic person, rendered now (`frames` bounds it; 0: 1200 frames), and the test-only
// camera loss of [testing].
// `synth` null: a synth: source is an error naming eriface-tools.
void finishSource(Devices& d, const Config& cfg, const DeviceKinds& kinds, int frames, SynthOpener synth);

}  // namespace eriface

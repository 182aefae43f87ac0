// The calibration button on a GPIO line through libgpiod (Debian 12's v1 API; v2 behind a
// version check): both edges, active-low and bias from the config, debounced in software.
// Polled without blocking from the supervisor's loop: no thread of its own.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>

#include "gpio/debounce.hpp"

namespace eriface {

class GpioError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct GpioOptions {
  std::string chip = "gpiochip0";  // name, number, label or /dev path (gpiod_chip_open_lookup)
  int line = 17;
  bool activeLow = true;         // a button to ground with a pull-up
  std::string bias = "pull-up";  // pull-up, pull-down, disable, as-is
  DebounceParams debounce;
};

class GpioButton {
 public:
  // Requests the line; throws GpioError naming the chip or line and what to check.
  explicit GpioButton(const GpioOptions& o);
  // Tests: reads kernel line events (struct gpioevent_data, GPIO uAPI v1) from `eventFd`
  // through libgpiod's own reader, as the real line's file descriptor delivers them.
  GpioButton(int eventFd, const DebounceParams& p, bool pressedAtStart = false);
  ~GpioButton();
  GpioButton(const GpioButton&) = delete;
  GpioButton& operator=(const GpioButton&) = delete;

  // Reads what the line reported and returns the next button event, or None. Never blocks,
  // never allocates. `nowNs` is CLOCK_MONOTONIC.
  ButtonEvent poll(int64_t nowNs);
  std::string describe() const { return describe_; }
  uint64_t edges() const { return edges_; }
  // The chip went away (a USB GPIO adapter unplugged, its driver unbound, gpio-sim's device
  // removed): the kernel hangs up the line's file descriptor. The events before it were
  // read; the line and chip are released, and poll() reports nothing more. A new
  // GpioButton is how the owner takes the button back.
  bool gone() const { return gone_; }
  // The chip's label (libgpiod v1; empty otherwise): a chip that comes back often has
  // another number (gpiochip0 -> gpiochip1) but the same label, which opens it too.
  const std::string& chipLabel() const { return label_; }

 private:
  void* chip_ = nullptr;  // gpiod_chip*
  void* line_ = nullptr;  // gpiod_line* (v1) or gpiod_line_request* (v2)
  int fd_ = -1;
  Debouncer deb_;
  std::string describe_, label_;
  uint64_t edges_ = 0;
  bool gone_ = false;
  void hangUp();
};

}  // namespace eriface

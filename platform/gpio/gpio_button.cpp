// libgpiod backend of the button. The major version is detected at configure time
// (ERIFACE_GPIOD_MAJOR); Debian 12 has 1.6, so the v2 branch is not compiled there.
#include "gpio/gpio_button.hpp"

#include <gpiod.h>
#include <poll.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#ifndef ERIFACE_GPIOD_MAJOR
#define ERIFACE_GPIOD_MAJOR 1
#endif

namespace eriface {
namespace {

constexpr const char* kConsumer = "eriface";

// Kernels before 5.7 stamped v1 line events with CLOCK_REALTIME; then the stamp is not
// comparable with our clock and the time of reading stands in for it.
int64_t eventTime(int64_t stampNs, int64_t nowNs) {
  const int64_t d = nowNs - stampNs;
  return d >= 0 && d < 10'000'000'000 ? stampNs : nowNs;
}

std::string chipHint(const std::string& chip) {
  return "gpio: " + chip + ": no such GPIO chip (ls /dev/gpiochip*; gpiodetect lists them; set [gpio] chip, or " +
         "[gpio] enabled = false to run without the button)";
}

}  // namespace

#if ERIFACE_GPIOD_MAJOR < 2

GpioButton::GpioButton(const GpioOptions& o) : deb_(o.debounce) {
  auto* chip = gpiod_chip_open_lookup(o.chip.c_str());
  if (!chip) {
    if (errno == EACCES || errno == EPERM)
      throw GpioError("gpio: " + o.chip +
                      ": permission denied (the user needs access to /dev/gpiochip*: group gpio, "
                      "or the service's DeviceAllow=)");
    throw GpioError(chipHint(o.chip));
  }
  chip_ = chip;
  label_ = gpiod_chip_label(chip) ? gpiod_chip_label(chip) : "";
  const std::string where = "gpio: " + std::string(gpiod_chip_name(chip)) + " line " + std::to_string(o.line);
  auto fail = [&](const std::string& m) {
    gpiod_chip_close(chip);
    chip_ = nullptr;
    throw GpioError(where + ": " + m);
  };
  if (o.line < 0 || static_cast<unsigned>(o.line) >= gpiod_chip_num_lines(chip))
    fail("no such line (the chip has " + std::to_string(gpiod_chip_num_lines(chip)) + " lines; set [gpio] line)");
  gpiod_line* line = gpiod_chip_get_line(chip, static_cast<unsigned>(o.line));
  if (!line) fail(std::string("cannot get the line: ") + std::strerror(errno));
  int flags = o.activeLow ? GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW : 0;
  if (o.bias == "pull-up")
    flags |= GPIOD_LINE_REQUEST_FLAG_BIAS_PULL_UP;
  else if (o.bias == "pull-down")
    flags |= GPIOD_LINE_REQUEST_FLAG_BIAS_PULL_DOWN;
  else if (o.bias == "disable")
    flags |= GPIOD_LINE_REQUEST_FLAG_BIAS_DISABLE;
  if (gpiod_line_request_both_edges_events_flags(line, kConsumer, flags) != 0) {
    const int e = errno;
    if (e == EBUSY) {
      const char* user = gpiod_line_consumer(line);
      fail(std::string("in use by ") + (user ? user : "another program") + " (gpioinfo shows who holds it)");
    }
    fail(std::string("cannot request edge events: ") + std::strerror(e));
  }
  line_ = line;
  fd_ = gpiod_line_event_get_fd(line);
  const int v = gpiod_line_get_value(line);  // held at start-up: not a press
  deb_ = Debouncer(o.debounce, v == 1);
  describe_ = where + (o.activeLow ? " (active low, " : " (active high, ") + o.bias + ")";
}

GpioButton::~GpioButton() {
  if (line_) gpiod_line_release(static_cast<gpiod_line*>(line_));
  if (chip_) gpiod_chip_close(static_cast<gpiod_chip*>(chip_));
}

ButtonEvent GpioButton::poll(int64_t nowNs) {
  // Always read after a wait: the fd is readable while events are queued in the kernel.
  pollfd p{fd_, POLLIN, 0};
  while (fd_ >= 0 && ::poll(&p, 1, 0) == 1) {
    if (!(p.revents & POLLIN)) {
      if (p.revents & (POLLERR | POLLHUP | POLLNVAL)) hangUp();  // the chip is gone
      break;
    }
    gpiod_line_event ev[16];
    const int n = gpiod_line_event_read_fd_multiple(fd_, ev, 16);
    if (n <= 0) {
      if (n < 0 && errno == ENODEV) hangUp();
      break;
    }
    for (int i = 0; i < n; ++i) {
      const int64_t ts = static_cast<int64_t>(ev[i].ts.tv_sec) * 1'000'000'000 + ev[i].ts.tv_nsec;
      deb_.edge(eventTime(ts, nowNs), ev[i].event_type == GPIOD_LINE_EVENT_RISING_EDGE);
      ++edges_;
    }
  }
  return deb_.poll(nowNs);
}

void GpioButton::hangUp() {
  gone_ = true;
  if (line_) gpiod_line_release(static_cast<gpiod_line*>(line_));
  if (chip_) gpiod_chip_close(static_cast<gpiod_chip*>(chip_));
  line_ = chip_ = nullptr;
  fd_ = -1;
}

#else  // libgpiod v2

GpioButton::GpioButton(const GpioOptions& o) : deb_(o.debounce) {
  const std::string path = o.chip.rfind("/dev/", 0) == 0 ? o.chip : "/dev/" + o.chip;
  auto* chip = gpiod_chip_open(path.c_str());
  if (!chip) throw GpioError(chipHint(o.chip));
  chip_ = chip;
  const std::string where = "gpio: " + o.chip + " line " + std::to_string(o.line);
  gpiod_line_settings* s = gpiod_line_settings_new();
  gpiod_line_settings_set_direction(s, GPIOD_LINE_DIRECTION_INPUT);
  gpiod_line_settings_set_edge_detection(s, GPIOD_LINE_EDGE_BOTH);
  gpiod_line_settings_set_active_low(s, o.activeLow);
  gpiod_line_settings_set_event_clock(s, GPIOD_LINE_CLOCK_MONOTONIC);
  if (o.bias == "pull-up")
    gpiod_line_settings_set_bias(s, GPIOD_LINE_BIAS_PULL_UP);
  else if (o.bias == "pull-down")
    gpiod_line_settings_set_bias(s, GPIOD_LINE_BIAS_PULL_DOWN);
  else if (o.bias == "disable")
    gpiod_line_settings_set_bias(s, GPIOD_LINE_BIAS_DISABLED);
  gpiod_line_config* lc = gpiod_line_config_new();
  const unsigned offset = static_cast<unsigned>(o.line);
  gpiod_line_config_add_line_settings(lc, &offset, 1, s);
  gpiod_request_config* rc = gpiod_request_config_new();
  gpiod_request_config_set_consumer(rc, kConsumer);
  gpiod_line_request* req = gpiod_chip_request_lines(chip, rc, lc);
  const int e = errno;
  gpiod_request_config_free(rc);
  gpiod_line_config_free(lc);
  gpiod_line_settings_free(s);
  if (!req) {
    gpiod_chip_close(chip);
    chip_ = nullptr;
    throw GpioError(where + ": cannot request edge events: " + std::strerror(e));
  }
  line_ = req;
  fd_ = gpiod_line_request_get_fd(req);
  deb_ = Debouncer(o.debounce, gpiod_line_request_get_value(req, offset) == GPIOD_LINE_VALUE_ACTIVE);
  describe_ = where + (o.activeLow ? " (active low, " : " (active high, ") + o.bias + ")";
}

GpioButton::~GpioButton() {
  if (line_) gpiod_line_request_release(static_cast<gpiod_line_request*>(line_));
  if (chip_) gpiod_chip_close(static_cast<gpiod_chip*>(chip_));
}

void GpioButton::hangUp() {
  gone_ = true;
  if (line_) gpiod_line_request_release(static_cast<gpiod_line_request*>(line_));
  if (chip_) gpiod_chip_close(static_cast<gpiod_chip*>(chip_));
  line_ = chip_ = nullptr;
  fd_ = -1;
}

ButtonEvent GpioButton::poll(int64_t nowNs) {
  if (line_) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, 0) == 1 && !(p.revents & POLLIN) && (p.revents & (POLLERR | POLLHUP | POLLNVAL))) hangUp();
  }
  if (line_) {
    // v2: a buffer for 16 events, made once (no allocation per call).
    static thread_local gpiod_edge_event_buffer* buf = gpiod_edge_event_buffer_new(16);
    auto* req = static_cast<gpiod_line_request*>(line_);
    while (gpiod_line_request_wait_edge_events(req, 0) == 1) {
      const int n = gpiod_line_request_read_edge_events(req, buf, 16);
      if (n <= 0) break;
      for (int i = 0; i < n; ++i) {
        gpiod_edge_event* ev = gpiod_edge_event_buffer_get_event(buf, static_cast<unsigned long>(i));
        deb_.edge(eventTime(static_cast<int64_t>(gpiod_edge_event_get_timestamp_ns(ev)), nowNs),
                  gpiod_edge_event_get_event_type(ev) == GPIOD_EDGE_EVENT_RISING_EDGE);
        ++edges_;
      }
    }
  }
  return deb_.poll(nowNs);
}

#endif

// The test constructor reads v1 uAPI records; with v2 it is not available.
GpioButton::GpioButton(int eventFd, const DebounceParams& p, bool pressedAtStart)
    : fd_(eventFd), deb_(p, pressedAtStart), describe_("gpio: event fd " + std::to_string(eventFd)) {
#if ERIFACE_GPIOD_MAJOR >= 2
  throw GpioError("gpio: reading a raw event fd needs the libgpiod v1 backend");
#endif
}

}  // namespace eriface

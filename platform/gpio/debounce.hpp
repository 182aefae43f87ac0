// Software debounce of a push button on edge timestamps (libgpiod v1 has no kernel
// debounce): a level counts once it has held for `settle`; a press shorter than `longPress`
// is a Press when it ends, one that reaches `longPress` is a LongPress at that moment.
// A pure function of the timestamps it is given: tests drive it with made-up times.
#pragma once

#include <cstdint>
#include <limits>

namespace eriface {

struct DebounceParams {
  int64_t settleNs = 20'000'000;        // longer than any bounce (contacts: ~1-10 ms)
  int64_t longPressNs = 2'000'000'000;  // hold this long for the long press
};

enum class ButtonEvent : uint8_t { None, Press, LongPress };

class Debouncer {
 public:
  explicit Debouncer(DebounceParams p = {}, bool pressedAtStart = false)
      : p_(p), raw_(pressedAtStart), stable_(pressedAtStart), longSent_(pressedAtStart) {}

  // The line changed to `pressed` at time t (edges must come in time order).
  void edge(int64_t tNs, bool pressed) {
    advance(tNs);
    raw_ = pressed;
    lastEdge_ = tNs;  // a repeated level (a missed edge in between) restarts the settle too
  }
  // Time is now t: the next event, or None. Call until None.
  ButtonEvent poll(int64_t tNs) {
    advance(tNs);
    if (n_ == 0) return ButtonEvent::None;
    const ButtonEvent e = q_[0];
    q_[0] = q_[1];
    --n_;
    return e;
  }
  // When poll() may next have something to say (max when nothing is pending).
  int64_t nextDeadlineNs() const {
    if (raw_ != stable_) return lastEdge_ + p_.settleNs;
    if (stable_ && !longSent_) return pressStart_ + p_.longPressNs;
    return std::numeric_limits<int64_t>::max();
  }
  bool pressed() const { return stable_; }

 private:
  void push(ButtonEvent e) {
    if (n_ < 2) q_[n_++] = e;
  }
  void advance(int64_t t) {
    if (raw_ != stable_ && t - lastEdge_ >= p_.settleNs) {
      stable_ = raw_;
      if (stable_) {
        pressStart_ = lastEdge_;
        longSent_ = false;
      } else if (!longSent_) {
        push(lastEdge_ - pressStart_ >= p_.longPressNs ? ButtonEvent::LongPress : ButtonEvent::Press);
        longSent_ = true;
      }
    }
    if (stable_ && !longSent_ && t - pressStart_ >= p_.longPressNs) {
      push(ButtonEvent::LongPress);
      longSent_ = true;
    }
  }

  DebounceParams p_;
  bool raw_, stable_, longSent_;
  int64_t lastEdge_ = 0, pressStart_ = 0;
  ButtonEvent q_[2] = {};
  int n_ = 0;
};

}  // namespace eriface

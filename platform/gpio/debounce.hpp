// Software debounce of a push button on edge timestamps (libgpiod v1 has no kernel
// debounce): a level counts once it has held for `settle`; a press shorter than `longPress`
// is a Press when it ends, one that reaches `longPress` is a LongPress at that moment. With
// `doublePress` > 0, a short press followed within that time by a second short press is one
// DoublePress (the enrollment), and a lone short press is a Press once that time has passed
// without a second (so a Press comes `doublePress` later than without it).
// A pure function of the timestamps it is given: tests drive it with made-up times.
#pragma once

#include <cstdint>
#include <limits>

namespace eriface {

struct DebounceParams {
  int64_t settleNs = 20'000'000;        // longer than any bounce (contacts: ~1-10 ms)
  int64_t longPressNs = 2'000'000'000;  // hold this long for the long press
  int64_t doublePressNs = 0;            // a second press this soon after a release: a double press (0: off)
};

enum class ButtonEvent : uint8_t { None, Press, LongPress, DoublePress };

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
    if (pendingPress_) return releasedAt_ + p_.doublePressNs;
    return std::numeric_limits<int64_t>::max();
  }
  bool pressed() const { return stable_; }

 private:
  void push(ButtonEvent e) {
    if (n_ < 2) q_[n_++] = e;
  }
  // A short press ended at `at`: a Press, the second half of a DoublePress, or (double
  // presses on) pending until the window closes.
  void shortPress(int64_t at) {
    if (p_.doublePressNs <= 0) {
      push(ButtonEvent::Press);
    } else if (pendingPress_) {
      pendingPress_ = false;
      push(ButtonEvent::DoublePress);
    } else {
      pendingPress_ = true;
      releasedAt_ = at;
    }
  }
  void advance(int64_t t) {
    if (raw_ != stable_ && t - lastEdge_ >= p_.settleNs) {
      stable_ = raw_;
      if (stable_) {
        // A press that starts after the window is a new one: the pending one was a Press.
        if (pendingPress_ && lastEdge_ - releasedAt_ > p_.doublePressNs)
          pendingPress_ = false, push(ButtonEvent::Press);
        pressStart_ = lastEdge_;
        longSent_ = false;
      } else if (!longSent_) {
        if (lastEdge_ - pressStart_ >= p_.longPressNs)
          push(ButtonEvent::LongPress);
        else
          shortPress(lastEdge_);
        longSent_ = true;
      }
    }
    if (stable_ && !longSent_ && t - pressStart_ >= p_.longPressNs) {
      if (pendingPress_) pendingPress_ = false, push(ButtonEvent::Press);  // a press, then a hold
      push(ButtonEvent::LongPress);
      longSent_ = true;
    }
    if (pendingPress_ && !stable_ && raw_ == stable_ && t - releasedAt_ > p_.doublePressNs) {
      pendingPress_ = false;
      push(ButtonEvent::Press);
    }
  }

  DebounceParams p_;
  bool raw_, stable_, longSent_;
  bool pendingPress_ = false;
  int64_t lastEdge_ = 0, pressStart_ = 0, releasedAt_ = 0;
  ButtonEvent q_[2] = {};
  int n_ = 0;
};

}  // namespace eriface

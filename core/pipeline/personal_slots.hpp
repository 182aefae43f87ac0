// The personal model in use, swapped between two frames without a lock: two slots, the
// one the vision thread reads named by `active`. The vision thread announces the slot it is
// about to read (`inUse`) and checks that it is still the active one; a publisher (the
// enrollment's fit thread, start-up) fills the other slot only when the vision thread is not
// reading it, then makes it active. The reader never waits; a publisher waits at most the
// rest of one frame. Built (and destroyed) by the publisher: the frame path allocates nothing.
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <optional>
#include <thread>

#include "eri/personal.hpp"

namespace eriface {

class PersonalSlots {
 public:
  // ---- the vision thread ----
  // The active personal model (null: none), valid until release().
  PersonalApplier* acquire() {
    for (;;) {
      const int a = active_.load(std::memory_order_seq_cst);
      inUse_.store(a, std::memory_order_seq_cst);
      if (active_.load(std::memory_order_seq_cst) == a) return a < 0 ? nullptr : &*slots_[static_cast<size_t>(a)];
    }
  }
  void release() { inUse_.store(-1, std::memory_order_seq_cst); }

  // ---- a publisher (one at a time) ----
  // Builds the applier for `p` over `generic` in the free slot and makes it active. Throws
  // PersonalModelError (and changes nothing) when `p` does not fit the model.
  void publish(const EriModel& generic, const PersonalModel& p) {
    const int a = active_.load(std::memory_order_seq_cst);
    const int target = a == 0 ? 1 : 0;
    while (inUse_.load(std::memory_order_seq_cst) == target)
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    slots_[static_cast<size_t>(target)].reset();
    slots_[static_cast<size_t>(target)].emplace(generic, p);
    active_.store(target, std::memory_order_seq_cst);
  }
  // Back to the generic model (from any thread: the slots stay as they are until the next
  // publish, which waits for the reader as always).
  void clear() { active_.store(-1, std::memory_order_seq_cst); }
  bool active() const { return active_.load(std::memory_order_relaxed) >= 0; }

 private:
  std::array<std::optional<PersonalApplier>, 2> slots_;
  std::atomic<int> active_{-1}, inUse_{-1};
};

}  // namespace eriface

// The lock-free triple buffer ("mailbox") between pipeline stages: the writer never waits,
// the reader always gets the newest complete value, and a value the reader never took is
// simply overwritten (the pipeline counts those as drops). Values live in the mailbox;
// nothing is allocated after construction.
//
// State: one atomic byte holds the index of the "middle" slot and a dirty bit. The writer
// owns one slot, the reader another, the middle one is in flight.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>

namespace eriface {

template <class T>
class Mailbox {
 public:
  Mailbox() = default;
  Mailbox(const Mailbox&) = delete;
  Mailbox& operator=(const Mailbox&) = delete;

  // Before the threads start: size or prepare every slot (e.g. allocate frame buffers).
  template <class F>
  void forEachSlot(F&& f) {
    for (auto& s : slots_) f(s);
  }

  // Writer side: fill writeSlot(), then publish(). Returns true when the previous value
  // was never read (it was dropped).
  T& writeSlot() { return slots_[write_]; }
  bool publish() {
    // acq_rel: release makes the slot's contents visible to the reader that acquires this
    // middle index; acquire makes the slot we get back (the reader's old one, or the
    // unread middle) safe to overwrite only after the reader's last use of it.
    const uint8_t old = middle_.exchange(static_cast<uint8_t>(write_ | kDirty), std::memory_order_acq_rel);
    write_ = old & kIndex;
    return (old & kDirty) != 0;
  }

  // Reader side: true when a value newer than the last one read is available; it is then
  // in readSlot() until the next take().
  bool take() {
    // Relaxed peek: a stale "not dirty" only delays the read to the next call.
    if ((middle_.load(std::memory_order_relaxed) & kDirty) == 0) return false;
    // acq_rel: acquire pairs with publish()'s release (the slot's contents are complete);
    // release hands our old read slot back to the writer after our reads of it.
    const uint8_t old = middle_.exchange(static_cast<uint8_t>(read_), std::memory_order_acq_rel);
    read_ = old & kIndex;
    return true;
  }
  const T& readSlot() const { return slots_[read_]; }
  T& readSlot() { return slots_[read_]; }

 private:
  static constexpr uint8_t kDirty = 0x80, kIndex = 0x03;
  std::array<T, 3> slots_{};
  alignas(64) std::atomic<uint8_t> middle_{1};
  alignas(64) uint8_t write_ = 0;  // writer's private slot index
  alignas(64) uint8_t read_ = 2;   // reader's private slot index
};

}  // namespace eriface

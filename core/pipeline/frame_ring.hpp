// The lock-free ring between the capture and the vision thread: frames live in place in
// Capacity slots (plus one spare), single producer, single consumer, and neither side ever
// waits. Unlike the newest-value mailbox it keeps a short backlog, because frames come in
// bursts: a capture thread held off for a period reads the camera's queued buffers (or the
// synthetic camera's due frames) back to back, and a mailbox would overwrite the first of
// them before the vision thread woke. Here a burst of up to Capacity - 2 frames is
// processed in full, in order. A longer backlog means the vision stage is slower than the
// camera: the reader then skips to the newest (those frames are drops), so the latency
// stays within a frame or two. When the ring is full (the reader held off for Capacity - 1
// frames), the writer's frame goes into the spare slot and is dropped. Both kinds of drop
// are returned to the caller, which counts them. Nothing is allocated after construction.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>

namespace eriface {

template <class T, size_t Capacity = 4>
class FrameRing {
  static_assert(Capacity >= 4 && (Capacity & (Capacity - 1)) == 0, "capacity: a power of two, at least 4");

 public:
  // A backlog of this many frames or more when the reader takes is skipped to the newest.
  static constexpr size_t kSkipAt = Capacity - 1;

  FrameRing() = default;
  FrameRing(const FrameRing&) = delete;
  FrameRing& operator=(const FrameRing&) = delete;

  // Before the threads start: size or prepare every slot (e.g. allocate frame buffers).
  template <class F>
  void forEachSlot(F&& f) {
    for (auto& s : slots_) f(s);
    f(spare_);
  }

  // Writer side: fill writeSlot(), then publish(). publish() returns true when the frame
  // was dropped (the ring was full; it was written to the spare slot).
  T& writeSlot() {
    const size_t t = tail_.load(std::memory_order_relaxed);  // only we write the tail
    if (t - headCache_ >= Capacity) {
      // acquire: the reader's last use of the slot we would overwrite happened before it
      // advanced the head past it.
      headCache_ = head_.load(std::memory_order_acquire);
    }
    full_ = t - headCache_ >= Capacity;
    return full_ ? spare_ : slots_[t & (Capacity - 1)];
  }
  bool publish() {
    if (full_) return true;
    // release: the slot's contents are visible before the reader sees the new tail.
    tail_.store(tail_.load(std::memory_order_relaxed) + 1, std::memory_order_release);
    return false;
  }

  // Reader side: gives back the slot read last and takes the oldest frame waiting (or,
  // when kSkipAt or more wait, the newest, adding the ones passed over to `skipped`).
  // True when there was one; it is in readSlot() until the next take().
  bool take(uint64_t& skipped) {
    size_t h = head_.load(std::memory_order_relaxed);  // only we write the head
    if (holding_) {
      // release: our reads of the slot are done before the writer may reuse it.
      head_.store(++h, std::memory_order_release);
      holding_ = false;
    }
    // acquire: pairs with the writer's release of the tail (the slots are complete).
    const size_t t = tail_.load(std::memory_order_acquire);
    if (t == h) return false;
    if (t - h >= kSkipAt) {
      skipped += t - 1 - h;
      h = t - 1;
      head_.store(h, std::memory_order_release);
    }
    read_ = h & (Capacity - 1);
    holding_ = true;
    return true;
  }
  const T& readSlot() const { return slots_[read_]; }

 private:
  std::array<T, Capacity> slots_{};
  T spare_{};
  alignas(64) std::atomic<size_t> head_{0};  // the oldest slot the reader has not given back
  alignas(64) size_t read_ = 0;              // reader's: the slot it holds
  bool holding_ = false;
  alignas(64) std::atomic<size_t> tail_{0};  // one past the newest published
  alignas(64) size_t headCache_ = 0;         // writer's copy of the head
  bool full_ = false;
};

}  // namespace eriface

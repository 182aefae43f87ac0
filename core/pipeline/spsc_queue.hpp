// A bounded single-producer single-consumer queue (commands: calibrate, toggle overlay,
// quit) with head and tail on their own cache lines and each side caching the other's
// index, so the common case touches no shared line. Capacity is fixed at compile time.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <optional>

namespace eriface {

template <class T, size_t Capacity>
class SpscQueue {
  static_assert(Capacity >= 2 && (Capacity & (Capacity - 1)) == 0, "capacity must be a power of two");

 public:
  // Producer. False when full (the command is dropped; the caller counts it).
  bool tryPush(const T& v) {
    const size_t t = tail_.load(std::memory_order_relaxed);  // only we write the tail
    if (t - headCache_ == Capacity) {
      // acquire: the consumer's reads of the slot we will overwrite happened before it
      // advanced the head.
      headCache_ = head_.load(std::memory_order_acquire);
      if (t - headCache_ == Capacity) return false;
    }
    slots_[t & (Capacity - 1)] = v;
    // release: the slot's contents are visible before the consumer sees the new tail.
    tail_.store(t + 1, std::memory_order_release);
    return true;
  }

  // Consumer.
  std::optional<T> tryPop() {
    const size_t h = head_.load(std::memory_order_relaxed);  // only we write the head
    if (h == tailCache_) {
      // acquire: pairs with the producer's release of the tail (the slot is complete).
      tailCache_ = tail_.load(std::memory_order_acquire);
      if (h == tailCache_) return std::nullopt;
    }
    T v = slots_[h & (Capacity - 1)];
    // release: our read of the slot is done before the producer may reuse it.
    head_.store(h + 1, std::memory_order_release);
    return v;
  }

 private:
  std::array<T, Capacity> slots_{};
  alignas(64) std::atomic<size_t> head_{0};
  alignas(64) size_t tailCache_ = 0;  // consumer's copy of the tail
  alignas(64) std::atomic<size_t> tail_{0};
  alignas(64) size_t headCache_ = 0;  // producer's copy of the head
};

}  // namespace eriface

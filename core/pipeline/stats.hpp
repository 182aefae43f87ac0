// Fixed-size lock-free statistics: counters and a log-bucketed latency histogram that
// any thread may add to and the supervisor reads (p50, p99) without stopping anyone.
#pragma once

#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>

namespace eriface {

// A monotonically increasing count. Relaxed: counts carry no data other threads depend on.
class Counter {
 public:
  void add(uint64_t n = 1) { v_.fetch_add(n, std::memory_order_relaxed); }
  uint64_t get() const { return v_.load(std::memory_order_relaxed); }

 private:
  std::atomic<uint64_t> v_{0};
};

// Durations from 1 us to ~67 s in 4 buckets per octave (19 % wide: a percentile is
// exact to within half a bucket, about 9 %).
class LatencyHistogram {
 public:
  static constexpr int kPerOctave = 4, kOctaves = 26, kBuckets = kPerOctave * kOctaves;

  void add(double microseconds) {
    int b = 0;
    if (microseconds > 1.0) b = std::min(kBuckets - 1, static_cast<int>(std::log2(microseconds) * kPerOctave));
    // Relaxed: each bucket is an independent count; readers tolerate a sample in flight.
    buckets_[static_cast<size_t>(b)].fetch_add(1, std::memory_order_relaxed);
    count_.fetch_add(1, std::memory_order_relaxed);
  }
  uint64_t count() const { return count_.load(std::memory_order_relaxed); }
  // The q-quantile (0..1) in microseconds: the centre of the bucket that holds it; 0 when empty.
  double quantile(double q) const {
    uint64_t total = 0;
    std::array<uint64_t, kBuckets> snap{};
    for (int b = 0; b < kBuckets; ++b)
      total += snap[static_cast<size_t>(b)] = buckets_[static_cast<size_t>(b)].load(std::memory_order_relaxed);
    if (total == 0) return 0;
    const double want = q * static_cast<double>(total);
    uint64_t acc = 0;
    for (int b = 0; b < kBuckets; ++b) {
      acc += snap[static_cast<size_t>(b)];
      if (static_cast<double>(acc) >= want && snap[static_cast<size_t>(b)] > 0)
        return std::exp2((b + 0.5) / kPerOctave);
    }
    return std::exp2((kBuckets - 0.5) / kPerOctave);
  }

 private:
  std::array<std::atomic<uint64_t>, kBuckets> buckets_{};
  std::atomic<uint64_t> count_{0};
};

}  // namespace eriface

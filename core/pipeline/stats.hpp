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
    // The largest exactly (whole microseconds): one slow frame in an hour shows here, where a
    // bucket's quantile hides it. Relaxed compare-exchange: only the value matters.
    const uint64_t us = microseconds > 0 ? static_cast<uint64_t>(std::min(microseconds, 1e15)) : 0;
    uint64_t seen = maxUs_.load(std::memory_order_relaxed);
    while (us > seen && !maxUs_.compare_exchange_weak(seen, us, std::memory_order_relaxed)) {
    }
  }
  uint64_t count() const { return count_.load(std::memory_order_relaxed); }
  // The largest duration added, in microseconds (0 when empty).
  double max() const { return static_cast<double>(maxUs_.load(std::memory_order_relaxed)); }

  // The bucket counts as they are now.
  using Snapshot = std::array<uint64_t, kBuckets>;
  void snapshot(Snapshot& out) const {
    for (int b = 0; b < kBuckets; ++b)
      out[static_cast<size_t>(b)] = buckets_[static_cast<size_t>(b)].load(std::memory_order_relaxed);
  }
  // The q-quantile (0..1) of `counts` in microseconds: the centre of the bucket that holds
  // it; 0 when empty.
  static double quantileOf(const Snapshot& counts, double q) {
    uint64_t total = 0;
    for (uint64_t c : counts) total += c;
    if (total == 0) return 0;
    const double want = q * static_cast<double>(total);
    uint64_t acc = 0;
    for (int b = 0; b < kBuckets; ++b) {
      acc += counts[static_cast<size_t>(b)];
      if (static_cast<double>(acc) >= want && counts[static_cast<size_t>(b)] > 0)
        return std::exp2((b + 0.5) / kPerOctave);
    }
    return std::exp2((kBuckets - 0.5) / kPerOctave);
  }
  // Over everything added since the start.
  double quantile(double q) const {
    Snapshot snap;
    snapshot(snap);
    return quantileOf(snap, q);
  }

 private:
  std::array<std::atomic<uint64_t>, kBuckets> buckets_{};
  std::atomic<uint64_t> count_{0};
  std::atomic<uint64_t> maxUs_{0};
};

// The quantiles of what a histogram received between two reads (the last statistics
// interval), from the difference of its snapshots: a tail that comes and goes shows, where
// the quantiles since the start flatten it. One reader; no allocation.
class LatencyWindow {
 public:
  // Reads `h`; the quantiles of the samples since the previous read (or the start).
  void advance(const LatencyHistogram& h) {
    LatencyHistogram::Snapshot now;
    h.snapshot(now);
    for (size_t b = 0; b < now.size(); ++b) {
      // A bucket only grows (and one thread's loads of it never go back), so this is what
      // it gained; a sample added while the buckets are read counts in this window or the next.
      diff_[b] = now[b] - last_[b];
      last_[b] = now[b];
    }
  }
  double quantile(double q) const { return LatencyHistogram::quantileOf(diff_, q); }
  uint64_t count() const {
    uint64_t n = 0;
    for (uint64_t c : diff_) n += c;
    return n;
  }

 private:
  LatencyHistogram::Snapshot last_{}, diff_{};
};

}  // namespace eriface

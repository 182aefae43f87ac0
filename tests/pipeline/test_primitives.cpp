// The pipeline's lock-free parts under load (run natively and under ThreadSanitizer, the
// `tsan` preset): a torn or stale read of a mailbox value, a lost or duplicated queue
// item, or a data race fails these tests.
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <thread>

#include "pipeline/frame_ring.hpp"
#include "pipeline/mailbox.hpp"
#include "pipeline/one_euro.hpp"
#include "pipeline/personal_slots.hpp"
#include "pipeline/spsc_queue.hpp"
#include "pipeline/stats.hpp"
#include "tiny_model.hpp"

using namespace eriface;

namespace {

// A value big enough that copying it is not atomic: every word carries the sequence number.
struct Big {
  uint64_t seq = 0;
  std::array<uint64_t, 512> words{};
};

// A writer as fast as it goes (200,000 values) against a reader taking what it can, on
// two threads: what the reader saw, and what each side counted as dropped.
struct Stress {
  static constexpr uint64_t kWrites = 200000;
  uint64_t last = 0, reads = 0, torn = 0, backwards = 0, writerDrops = 0, readerSkips = 0;
};

// `take(skips)` is the reader's take (its skips added to `skips`), `read()` its slot.
template <class Box, class Take, class Read>
Stress stress(Box& box, Take take, Read read) {
  Stress r;
  std::atomic<bool> done{false};
  std::thread writer([&] {
    for (uint64_t s = 1; s <= Stress::kWrites; ++s) {
      Big& b = box.writeSlot();
      b.seq = s;
      for (auto& w : b.words) w = s;
      if (box.publish()) ++r.writerDrops;
    }
    done.store(true, std::memory_order_release);
  });
  while (true) {
    const bool finished = done.load(std::memory_order_acquire);
    if (take(r.readerSkips)) {
      const Big& b = read();
      for (uint64_t w : b.words) r.torn += (w != b.seq);
      r.backwards += (b.seq <= r.last);
      r.last = b.seq;
      ++r.reads;
    } else if (finished) {
      break;
    }
  }
  writer.join();
  return r;
}

}  // namespace

TEST(Mailbox, ReaderGetsNewestCompleteValuesInOrderUnderStress) {
  Mailbox<Big> box;
  const Stress r = stress(
      box, [&](uint64_t&) { return box.take(); }, [&]() -> const Big& { return box.readSlot(); });
  EXPECT_EQ(r.torn, 0u);
  EXPECT_EQ(r.backwards, 0u);
  EXPECT_EQ(r.last, Stress::kWrites);  // the newest value always arrives
  EXPECT_GT(r.reads, 0u);
  EXPECT_EQ(r.reads + r.writerDrops, Stress::kWrites);  // every value was either read or counted as dropped
}

// The capture -> vision ring: under a writer as fast as it goes, every frame is read whole
// and in order, or counted as a drop (the writer's when full, the reader's when it skips a
// backlog), never both and never lost.
TEST(FrameRing, EveryFrameReadWholeInOrderOrCountedUnderStress) {
  FrameRing<Big> ring;
  const Stress r = stress(
      ring, [&](uint64_t& skips) { return ring.take(skips); }, [&]() -> const Big& { return ring.readSlot(); });
  EXPECT_EQ(r.torn, 0u);
  EXPECT_EQ(r.backwards, 0u);
  EXPECT_GT(r.reads, 0u);
  EXPECT_EQ(r.reads + r.writerDrops + r.readerSkips, Stress::kWrites);
}

// What the ring is for: a burst of two frames back to back (a capture thread that was held
// off) is read in full, where the mailbox drops the first; a backlog of three (a vision
// stage slower than the camera) skips to the newest; a full ring drops the writer's frame.
TEST(FrameRing, BurstsAreKeptBacklogsSkippedToTheNewest) {
  FrameRing<int, 4> ring;
  uint64_t skipped = 0;
  EXPECT_FALSE(ring.take(skipped));
  ring.writeSlot() = 1;
  EXPECT_FALSE(ring.publish());
  ring.writeSlot() = 2;
  EXPECT_FALSE(ring.publish());
  ASSERT_TRUE(ring.take(skipped));
  EXPECT_EQ(ring.readSlot(), 1);
  ASSERT_TRUE(ring.take(skipped));
  EXPECT_EQ(ring.readSlot(), 2);
  EXPECT_EQ(skipped, 0u) << "a burst of two is processed in full";
  EXPECT_FALSE(ring.take(skipped));

  Mailbox<int> box;  // the same burst through the newest-value mailbox
  box.writeSlot() = 1;
  box.publish();
  box.writeSlot() = 2;
  EXPECT_TRUE(box.publish()) << "the mailbox overwrites the first of a burst";

  for (int v = 3; v <= 5; ++v) {
    ring.writeSlot() = v;
    EXPECT_FALSE(ring.publish());
  }
  ASSERT_TRUE(ring.take(skipped));
  EXPECT_EQ(ring.readSlot(), 5) << "a backlog of three skips to the newest";
  EXPECT_EQ(skipped, 2u);

  // Held: the reader keeps 5 while 6, 7, 8 arrive; the ring (4) is then full, and 9 is dropped.
  for (int v = 6; v <= 8; ++v) {
    ring.writeSlot() = v;
    EXPECT_FALSE(ring.publish());
  }
  EXPECT_EQ(ring.readSlot(), 5) << "the slot being read is not written";
  ring.writeSlot() = 9;
  EXPECT_TRUE(ring.publish()) << "full: the writer's frame is the drop";
  ASSERT_TRUE(ring.take(skipped));
  EXPECT_EQ(ring.readSlot(), 8);
  EXPECT_EQ(skipped, 4u);
  EXPECT_FALSE(ring.take(skipped));
  ring.writeSlot() = 10;
  EXPECT_FALSE(ring.publish()) << "room again once the reader gave its slot back";
  ASSERT_TRUE(ring.take(skipped));
  EXPECT_EQ(ring.readSlot(), 10);
}

// The run's ring (eight slots): a burst of six is read in full and in order, one of seven
// skips to the newest.
TEST(FrameRing, EightSlotsKeepABurstOfSix) {
  FrameRing<int, 8> ring;
  uint64_t skipped = 0;
  for (int v = 1; v <= 6; ++v) {
    ring.writeSlot() = v;
    EXPECT_FALSE(ring.publish());
  }
  for (int v = 1; v <= 6; ++v) {
    ASSERT_TRUE(ring.take(skipped));
    EXPECT_EQ(ring.readSlot(), v);
  }
  EXPECT_EQ(skipped, 0u);
  EXPECT_FALSE(ring.take(skipped));
  for (int v = 7; v <= 13; ++v) {
    ring.writeSlot() = v;
    EXPECT_FALSE(ring.publish());
  }
  ASSERT_TRUE(ring.take(skipped));
  EXPECT_EQ(ring.readSlot(), 13);
  EXPECT_EQ(skipped, 6u);
}

TEST(Mailbox, NothingNewNothingRead) {
  Mailbox<int> box;
  EXPECT_FALSE(box.take());
  box.writeSlot() = 7;
  EXPECT_FALSE(box.publish());
  EXPECT_TRUE(box.take());
  EXPECT_EQ(box.readSlot(), 7);
  EXPECT_FALSE(box.take());
  box.writeSlot() = 8;
  box.publish();
  box.writeSlot() = 9;
  EXPECT_TRUE(box.publish());  // 8 was never read
  EXPECT_TRUE(box.take());
  EXPECT_EQ(box.readSlot(), 9);
}

TEST(SpscQueue, EveryItemOnceInOrderUnderStress) {
  SpscQueue<uint64_t, 64> q;
  constexpr uint64_t kItems = 500000;
  std::thread producer([&] {
    for (uint64_t i = 1; i <= kItems;)
      if (q.tryPush(i)) ++i;
  });
  uint64_t expect = 1, wrong = 0;
  while (expect <= kItems)
    if (auto v = q.tryPop()) {
      wrong += (*v != expect);
      ++expect;
    }
  producer.join();
  EXPECT_EQ(wrong, 0u);
  EXPECT_FALSE(q.tryPop().has_value());
}

TEST(SpscQueue, FullQueueRefusesAndRecovers) {
  SpscQueue<int, 4> q;
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(q.tryPush(i));
  EXPECT_FALSE(q.tryPush(99));
  EXPECT_EQ(*q.tryPop(), 0);
  EXPECT_TRUE(q.tryPush(4));
  for (int i = 1; i <= 4; ++i) EXPECT_EQ(*q.tryPop(), i);
}

TEST(LatencyHistogram, PercentilesWithinHalfABucket) {
  LatencyHistogram h;
  EXPECT_EQ(h.quantile(0.5), 0.0);
  for (int i = 1; i <= 1000; ++i) h.add(1000.0 * i);  // 1 ms .. 1 s, uniform
  EXPECT_EQ(h.count(), 1000u);
  EXPECT_NEAR(h.quantile(0.5), 500000.0, 0.1 * 500000.0);
  EXPECT_NEAR(h.quantile(0.99), 990000.0, 0.1 * 990000.0);
  EXPECT_EQ(h.max(), 1000000.0) << "the largest is kept exactly, not as its bucket's centre";
}

TEST(LatencyHistogram, ConcurrentWritersLoseNothing) {
  LatencyHistogram h;
  Counter c;
  std::thread a([&] {
    for (int i = 0; i < 100000; ++i) h.add(100), c.add();
  });
  std::thread b([&] {
    for (int i = 0; i < 100000; ++i) h.add(20000), c.add();
  });
  a.join();
  b.join();
  EXPECT_EQ(h.count(), 200000u);
  EXPECT_EQ(c.get(), 200000u);
  EXPECT_LT(h.quantile(0.25), 200.0);
  EXPECT_GT(h.quantile(0.75), 10000.0);
  EXPECT_EQ(h.max(), 20000.0);
}

// The statistics line's quantiles: of the last interval only. An hour of 20 ms frames then
// ten seconds at 200 ms: since the start the p99 hardly moves; the window's is the tail.
TEST(LatencyWindow, QuantilesOfTheLastIntervalOnly) {
  LatencyHistogram h;
  LatencyWindow w;
  for (int i = 0; i < 86400; ++i) h.add(20000);
  w.advance(h);
  EXPECT_EQ(w.count(), 86400u);
  EXPECT_NEAR(w.quantile(0.99), 20000, 0.1 * 20000);
  for (int i = 0; i < 240; ++i) h.add(200000);
  w.advance(h);
  EXPECT_EQ(w.count(), 240u);
  EXPECT_NEAR(w.quantile(0.5), 200000, 0.1 * 200000);
  EXPECT_NEAR(h.quantile(0.99), 20000, 0.1 * 20000) << "since the start the tail is under 1 %";
  w.advance(h);
  EXPECT_EQ(w.count(), 0u);
  EXPECT_EQ(w.quantile(0.99), 0.0) << "nothing shown in the interval";
}

// A reader advancing while two threads add (ThreadSanitizer runs this): the windows add up
// to everything added.
TEST(LatencyWindow, WindowsAddUpWhileWritersRun) {
  LatencyHistogram h;
  LatencyWindow w;
  std::atomic<bool> done{false};
  uint64_t seen = 0;
  std::thread a([&] {
    for (int i = 0; i < 50000; ++i) h.add(100 + i % 1000);
  });
  std::thread b([&] {
    for (int i = 0; i < 50000; ++i) h.add(30000);
  });
  std::thread reader([&] {
    while (!done.load()) {
      w.advance(h);
      seen += w.count();
    }
  });
  a.join();
  b.join();
  done = true;
  reader.join();
  w.advance(h);
  seen += w.count();
  EXPECT_EQ(seen, 100000u);
}

TEST(OneEuro, StillSignalSmoothedStepFollowedQuickly) {
  OneEuroFilter f;
  const float dt = 1.0f / 24;
  // Jitter of +-20 FAPU on a still value: the output varies much less.
  float lo = 1e9f, hi = -1e9f;
  for (int i = 0; i < 240; ++i) {
    const float y = f.filter(100.0f + ((i % 2) ? 20.0f : -20.0f), dt);
    if (i > 24) lo = std::min(lo, y), hi = std::max(hi, y);
  }
  EXPECT_LT(hi - lo, 15.0f);
  // A blink: 0 -> 1000 FAPU in one frame; within 3 frames the output is past 800.
  OneEuroFilter g;
  for (int i = 0; i < 24; ++i) g.filter(0, dt);
  float y = 0;
  for (int i = 0; i < 3; ++i) y = g.filter(1000, dt);
  EXPECT_GT(y, 800.0f);
}

// The personal model swapped while the vision thread reads it: every published model sets
// all three FAPs to its own number, so a frame that sees two models mixed (a slot rebuilt
// while read) shows different values. Under ThreadSanitizer in the tsan preset.
TEST(PersonalSlots, AReaderNeverSeesAModelBeingReplaced) {
  const eriface::EriModel m = eriface::modelOfFaps({3, 12, 19}, 2);
  eriface::PersonalModel base;
  base.modelKey = eriface::personalModelKey(m);
  base.featureCount = 2;
  base.inputFaps = {3, 12, 19};
  eriface::PersonalSlots slots;
  std::atomic<bool> done{false};
  std::atomic<long> mixed{0}, seen{0};
  std::thread reader([&] {
    std::array<int16_t, 2> features{};
    std::array<float, 3> faps{};
    while (!done.load()) {
      faps = {0, 0, 0};
      if (eriface::PersonalApplier* p = slots.acquire()) {
        p->apply(features, faps);
        if (faps[0] != faps[1] || faps[1] != faps[2]) mixed.fetch_add(1);
        seen.fetch_add(1);
      }
      slots.release();
    }
  });
  for (int k = 1; k <= 300; ++k) {
    eriface::PersonalModel p = base;
    for (int fap : {3, 12, 19}) {
      eriface::PersonalOutput o;
      o.fap = fap;
      o.bias = static_cast<float>(k);
      o.weightQ.assign(p.inputs(), 0);
      p.outputs.push_back(o);
    }
    slots.publish(m, p);
    // Let the reader take this one a few times before the next replaces it.
    const long s0 = seen.load();
    for (int spin = 0; spin < 100000 && seen.load() < s0 + 3; ++spin) std::this_thread::yield();
    if (k % 50 == 0) slots.clear();
  }
  done.store(true);
  reader.join();
  EXPECT_EQ(mixed.load(), 0);
  EXPECT_GT(seen.load(), 300);
}

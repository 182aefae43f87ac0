// The button: the debounce on randomised bounce patterns, and the libgpiod v1 backend
// reading recorded event sequences through libgpiod's own event reader.
#include <gtest/gtest.h>
#include <linux/gpio.h>
#include <unistd.h>

#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "gpio/gpio_button.hpp"

namespace eriface {
namespace {

constexpr int64_t kMs = 1'000'000;

struct Edge {
  int64_t t;
  bool pressed;
};

// One press: idle, bounces (up to 10 ms) into pressed, a hold, bounces out, idle.
std::vector<Edge> bouncyPress(std::mt19937& rng, int64_t start, int64_t holdNs) {
  std::vector<Edge> e;
  auto bounce = [&](int64_t t0, bool to) {
    const int k = std::uniform_int_distribution<int>(0, 6)(rng);  // extra toggle pairs
    std::uniform_int_distribution<int64_t> within(0, 10 * kMs);
    std::vector<int64_t> ts{t0};
    for (int i = 0; i < 2 * k; ++i) ts.push_back(t0 + within(rng));
    std::sort(ts.begin(), ts.end());
    ts.erase(std::unique(ts.begin(), ts.end()), ts.end());
    if (ts.size() % 2 == 0) ts.pop_back();  // odd count: it ends at `to`
    for (size_t i = 0; i < ts.size(); ++i) e.push_back({ts[i], i % 2 == 0 ? to : !to});
  };
  bounce(start, true);
  bounce(start + holdNs, false);
  return e;
}

// Feeds the edges with polls at random moments (the supervisor's 50 ms loop, jittered)
// and returns the events seen.
std::vector<ButtonEvent> run(Debouncer& d, const std::vector<Edge>& edges, int64_t end, std::mt19937& rng) {
  std::vector<ButtonEvent> out;
  std::uniform_int_distribution<int64_t> gap(1 * kMs, 60 * kMs);
  int64_t t = edges.empty() ? 0 : edges.front().t - 5 * kMs;
  size_t i = 0;
  while (t < end) {
    t += gap(rng);
    while (i < edges.size() && edges[i].t <= t) d.edge(edges[i].t, edges[i].pressed), ++i;
    for (ButtonEvent e; (e = d.poll(t)) != ButtonEvent::None;) out.push_back(e);
  }
  return out;
}

TEST(Debounce, ThousandBouncyPressesGiveOnePressEach) {
  std::mt19937 rng(2026);
  Debouncer d;
  int64_t t = 100 * kMs;
  int presses = 0, other = 0;
  for (int k = 0; k < 1000; ++k) {
    const int64_t hold = std::uniform_int_distribution<int64_t>(50 * kMs, 1900 * kMs)(rng);
    const auto edges = bouncyPress(rng, t, hold);
    const int64_t end = t + hold + 10 * kMs + std::uniform_int_distribution<int64_t>(100 * kMs, 400 * kMs)(rng);
    const auto ev = run(d, edges, end, rng);
    for (ButtonEvent e : ev) (e == ButtonEvent::Press ? presses : other)++;
    ASSERT_EQ(ev.size(), 1u) << "pattern " << k << ": hold " << hold / kMs << " ms, " << edges.size() << " edges";
    t = end;
  }
  EXPECT_EQ(presses, 1000);
  EXPECT_EQ(other, 0);
}

TEST(Debounce, LongPressesAreRecognisedOnceWhileHeld) {
  std::mt19937 rng(7);
  Debouncer d;
  int64_t t = 100 * kMs;
  for (int k = 0; k < 200; ++k) {
    const int64_t hold = std::uniform_int_distribution<int64_t>(2050 * kMs, 5000 * kMs)(rng);
    const auto edges = bouncyPress(rng, t, hold);
    // Stop polling halfway through the hold after 2 s: the long press is already there.
    const auto during = run(d, {edges.begin(), edges.begin() + 1}, t + 2100 * kMs, rng);
    ASSERT_EQ(during.size(), 1u) << k;
    EXPECT_EQ(during[0], ButtonEvent::LongPress);
    const int64_t end = t + hold + 300 * kMs;
    const auto after = run(d, {edges.begin() + 1, edges.end()}, end, rng);
    EXPECT_TRUE(after.empty()) << "no short press when a long press ends (pattern " << k << ")";
    t = end;
  }
}

// Double presses on (the enrollment's gesture): two bouncy short presses 80-300 ms apart are
// one DoublePress; a lone press is still one Press, after the window; a press and then a hold
// are a Press and a LongPress.
TEST(Debounce, TwoQuickPressesAreOneDoublePressAndALoneOneStaysAPress) {
  std::mt19937 rng(99);
  DebounceParams p;
  p.doublePressNs = 400 * kMs;
  Debouncer d(p);
  int64_t t = 100 * kMs;
  for (int k = 0; k < 300; ++k) {
    const int64_t hold1 = std::uniform_int_distribution<int64_t>(60 * kMs, 300 * kMs)(rng);
    const int64_t gapNs = std::uniform_int_distribution<int64_t>(80 * kMs, 300 * kMs)(rng);
    const int64_t hold2 = std::uniform_int_distribution<int64_t>(60 * kMs, 300 * kMs)(rng);
    auto edges = bouncyPress(rng, t, hold1);
    const auto second = bouncyPress(rng, t + hold1 + 10 * kMs + gapNs, hold2);
    edges.insert(edges.end(), second.begin(), second.end());
    const int64_t end = t + hold1 + gapNs + hold2 + 1000 * kMs;
    const auto ev = run(d, edges, end, rng);
    ASSERT_EQ(ev.size(), 1u) << "pattern " << k;
    EXPECT_EQ(ev[0], ButtonEvent::DoublePress) << k;
    t = end;
  }
  for (int k = 0; k < 200; ++k) {
    const int64_t hold = std::uniform_int_distribution<int64_t>(50 * kMs, 1900 * kMs)(rng);
    const auto edges = bouncyPress(rng, t, hold);
    const int64_t end = t + hold + 900 * kMs;
    const auto ev = run(d, edges, end, rng);
    ASSERT_EQ(ev.size(), 1u) << "lone press " << k;
    EXPECT_EQ(ev[0], ButtonEvent::Press);
    t = end;
  }
  // A press, then within the window a hold: the press was a Press, the hold a LongPress.
  auto edges = bouncyPress(rng, t, 150 * kMs);
  const auto hold = bouncyPress(rng, t + 350 * kMs, 2500 * kMs);
  edges.insert(edges.end(), hold.begin(), hold.end());
  const auto ev = run(d, edges, t + 4000 * kMs, rng);
  ASSERT_EQ(ev.size(), 2u);
  EXPECT_EQ(ev[0], ButtonEvent::Press);
  EXPECT_EQ(ev[1], ButtonEvent::LongPress);
}

TEST(Debounce, HeldAtStartIsNoPressAndGlitchesAreIgnored) {
  Debouncer d({}, true);
  d.edge(10 * kMs, false);
  EXPECT_EQ(d.poll(100 * kMs), ButtonEvent::None) << "released after start-up: not a press";
  d.edge(200 * kMs, true);
  d.edge(205 * kMs, false);  // 5 ms glitch
  EXPECT_EQ(d.poll(400 * kMs), ButtonEvent::None);
  EXPECT_EQ(d.nextDeadlineNs(), std::numeric_limits<int64_t>::max());
}

// A recorded gpiomon log: the edges and the events the file says to expect.
struct Recording {
  std::vector<gpioevent_data> events;
  std::vector<ButtonEvent> expect;
};

Recording readRecording(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in) << path;
  Recording r;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("# expect:", 0) == 0) {
      std::istringstream s(line.substr(9));
      for (std::string w; s >> w;) r.expect.push_back(w == "Press" ? ButtonEvent::Press : ButtonEvent::LongPress);
      continue;
    }
    const auto lb = line.find('['), rb = line.find(']');
    if (line.rfind("event:", 0) != 0 || lb == std::string::npos || rb == std::string::npos) continue;
    const std::string ts = line.substr(lb + 1, rb - lb - 1);
    const auto dot = ts.find('.');
    gpioevent_data e{};
    e.timestamp = std::stoull(ts.substr(0, dot)) * 1'000'000'000ull + std::stoull(ts.substr(dot + 1));
    e.id = line.find("RISING") != std::string::npos ? GPIOEVENT_EVENT_RISING_EDGE : GPIOEVENT_EVENT_FALLING_EDGE;
    r.events.push_back(e);
  }
  return r;
}

class RecordedSequence : public ::testing::TestWithParam<const char*> {};

TEST_P(RecordedSequence, BackendReadsKernelEventsAndDebounces) {
  const Recording rec = readRecording(std::string(ERIFACE_TEST_DATA) + "/gpio/" + GetParam() + ".gpiomon");
  ASSERT_FALSE(rec.events.empty());
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  GpioButton button(fds[0], DebounceParams{});
  // The kernel queues events as they happen; the supervisor polls every 50 ms.
  std::vector<ButtonEvent> seen;
  const int64_t t0 = static_cast<int64_t>(rec.events.front().timestamp),
                t1 = static_cast<int64_t>(rec.events.back().timestamp);
  size_t next = 0;
  for (int64_t now = t0; now < t1 + 500 * kMs; now += 50 * kMs) {
    while (next < rec.events.size() && static_cast<int64_t>(rec.events[next].timestamp) <= now) {
      ASSERT_EQ(write(fds[1], &rec.events[next], sizeof(gpioevent_data)), static_cast<ssize_t>(sizeof(gpioevent_data)));
      ++next;
    }
    for (ButtonEvent e; (e = button.poll(now)) != ButtonEvent::None;) seen.push_back(e);
  }
  EXPECT_EQ(button.edges(), rec.events.size()) << "every kernel event was read";
  EXPECT_EQ(seen, rec.expect);
  close(fds[0]);
  close(fds[1]);
}

INSTANTIATE_TEST_SUITE_P(Gpiomon, RecordedSequence,
                         ::testing::Values("short_press_bouncy", "long_press", "glitches_then_double_press"));

// The chip goes away while the service runs (a USB GPIO adapter pulled out, gpio-sim's
// device removed): the kernel hangs up the line's descriptor. The press made before it
// still counts, then the button says it is gone and reports nothing more (it used to poll
// the dead descriptor for ever, silently); the supervisor logs it and reopens.
TEST(GpioButton, ChipGoingAwayIsSeenAfterTheLastEvents) {
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  GpioButton button(fds[0], DebounceParams{});
  const int64_t t0 = 1000 * kMs;
  for (const auto& [at, rising] : {std::pair{t0, true}, std::pair{t0 + 150 * kMs, false}}) {
    gpioevent_data e{};
    e.timestamp = static_cast<uint64_t>(at);
    e.id = rising ? GPIOEVENT_EVENT_RISING_EDGE : GPIOEVENT_EVENT_FALLING_EDGE;
    ASSERT_EQ(write(fds[1], &e, sizeof e), static_cast<ssize_t>(sizeof e));
  }
  close(fds[1]);  // the hang-up
  std::vector<ButtonEvent> seen;
  for (int64_t now = t0 + 200 * kMs; now < t0 + 1500 * kMs; now += 50 * kMs)
    for (ButtonEvent e; (e = button.poll(now)) != ButtonEvent::None;) seen.push_back(e);
  EXPECT_EQ(button.edges(), 2u) << "the events before the hang-up were read";
  EXPECT_EQ(seen, std::vector<ButtonEvent>{ButtonEvent::Press});
  EXPECT_TRUE(button.gone());
  EXPECT_EQ(button.poll(t0 + 5000 * kMs), ButtonEvent::None);
  close(fds[0]);
}

TEST(GpioButton, MissingChipIsAClearError) {
  GpioOptions o;
  o.chip = "gpiochip-not-here";
  try {
    GpioButton b(o);
    FAIL() << "opened a chip that does not exist";
  } catch (const GpioError& e) {
    EXPECT_NE(std::string(e.what()).find("gpio: gpiochip-not-here: no such GPIO chip (ls /dev/gpiochip*"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace eriface

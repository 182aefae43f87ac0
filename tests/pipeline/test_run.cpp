// The `eriface run` pipeline end to end: real-time delivery, fixed memory, systemd
// notifications and watchdog, calibration by signal, and crash-safe calibration files.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <random>
#include <string>
#include <thread>

#include "eri/flow.hpp"
#include "storage/storage.hpp"
#include "util/crc32.hpp"

namespace fs = std::filesystem;
using namespace eriface;

namespace {

std::string tmpDir(const std::string& name) {
  const fs::path p = fs::path(testing::TempDir()) / ("eriface-" + name + "-" + std::to_string(getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

nlohmann::json readJson(const std::string& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

pid_t spawn(const std::vector<std::string>& args, const std::vector<std::string>& env = {},
            const std::string& errFile = "") {
  const pid_t pid = fork();
  if (pid == 0) {
    for (const auto& e : env) putenv(strdup(e.c_str()));
    if (std::getenv("WATCHDOG_USEC")) setenv("WATCHDOG_PID", std::to_string(getpid()).c_str(), 1);
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    const int devnull = ::open("/dev/null", O_WRONLY);
    if (devnull >= 0 && !std::getenv("ERIFACE_TEST_VERBOSE")) dup2(devnull, 1);
    if (!errFile.empty()) {
      const int err = ::open(errFile.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (err >= 0) dup2(err, 2);
    }
    execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

// A NOTIFY_SOCKET of the test's own (what systemd listens on): a datagram socket with a
// 100 ms receive timeout; -1 on failure.
int notifySocket(const std::string& path) {
  const int fd = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return -1;
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::snprintf(addr.sun_path, sizeof addr.sun_path, "%s", path.c_str());
  if (bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    close(fd);
    return -1;
  }
  timeval tv{0, 100000};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  return fd;
}

int waitExit(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

// Reads the notify socket until the process exits (or `seconds` pass), handing each message
// to `onMessage`; the exit status, -1 when it did not exit in time.
int notifyUntilExit(int fd, pid_t pid, int seconds, const std::function<void(const std::string&)>& onMessage) {
  using Clock = std::chrono::steady_clock;
  const auto deadline = Clock::now() + std::chrono::seconds(seconds);
  while (Clock::now() < deadline) {
    char buf[512];
    const ssize_t n = recv(fd, buf, sizeof buf - 1, 0);
    if (n > 0) {
      buf[n] = 0;
      onMessage(std::string(buf));
    }
    int st = 0;
    if (waitpid(pid, &st, WNOHANG) == pid) return WIFEXITED(st) ? WEXITSTATUS(st) : 128;
  }
  return -1;
}

}  // namespace

// A calibration the visitor spoils (here: nobody in front of the camera) is refused with a
// journal line, and the refusal allocates nothing on the frame path: the vision thread only
// hands the reason to the supervisor, which writes the line.
TEST(Run, ARefusedCalibrationIsLoggedAndAllocatesNothing) {
  const std::string dir = tmpDir("refused");
  const std::string clip = dir + "/empty.avi";
  {
    cv::VideoWriter w(clip, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 24, cv::Size(320, 240));
    ASSERT_TRUE(w.isOpened());
    cv::Mat grey(240, 320, CV_8UC3, cv::Scalar(120, 120, 120));
    for (int i = 0; i < 200; ++i) w.write(grey);
  }
  const pid_t pid = spawn({ERIFACE_BINARY, "run", "--source", "file:" + clip, "--display", "none", "--free-run",
                           "--stats-json", dir + "/stats.json", "--state-dir", dir, "--calibrate-from-start"},
                          {}, dir + "/stderr.txt");
  // The clip ended with no neutral face taken: its outputs are written, and the run fails.
  ASSERT_EQ(waitExit(pid), 1);
  std::ifstream err(dir + "/stderr.txt");
  const std::string text((std::istreambuf_iterator<char>(err)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("calibration rejected: no face"), std::string::npos) << text;
  EXPECT_NE(text.find("the calibration from the start did not finish: it was rejected (no face)"), std::string::npos)
      << text;
  const auto s = readJson(dir + "/stats.json");
  EXPECT_EQ(s["allocations_after_warmup"].get<int>(), 0);
  EXPECT_NE(s["calibration"].get<std::string>(), "calibrated");
}

// A live 24 fps camera, 1200 frames: every frame capture delivered reaches vision, nothing
// is allocated after warm-up, and the statistics add up. The frame rate itself is a figure
// of this machine's load, not of the code: it is printed here and measured by the benchmark.
TEST(Run, RealTimeFixedMemoryAndStatistics) {
  const std::string dir = tmpDir("realtime");
  const pid_t pid = spawn({ERIFACE_BINARY, "run", "--source", "synth:seed=3", "--display", "headless", "--frames",
                           "1200", "--stats-json", dir + "/stats.json", "--state-dir", dir, "--calibrate-from-start"});
  ASSERT_EQ(waitExit(pid), 0);
  const auto s = readJson(dir + "/stats.json");
  std::printf(
      "display %.2f fps, dropped vision %d render %d, latency p50 %.1f p99 %.1f ms, allocations after warm-up %d\n",
      s["fps"]["display"].get<double>(), s["dropped"]["vision"].get<int>(), s["dropped"]["render"].get<int>(),
      s["latency_ms"]["p50"].get<double>(), s["latency_ms"]["p99"].get<double>(),
      s["allocations_after_warmup"].get<int>());
  EXPECT_EQ(s["frames_captured"].get<int>(), 1200);
  EXPECT_EQ(s["allocations_after_warmup"].get<int>(), 0);
  // Every allocation after warm-up is someone's: the frame threads' (none), the supervisor's
  // (at most one calibration's, about 50, should its save come after warm-up; the
  // statistics lines none), the fit's (no enrollment here) and the shutdown's.
  const auto& by = s["allocations_after_warmup_by_thread"];
  EXPECT_EQ(by["frame_threads"].get<int>(), 0);
  EXPECT_LE(by["supervisor"].get<int>(), 80);
  EXPECT_EQ(by["fit"].get<int>(), 0);
  EXPECT_EQ(by["frame_threads"].get<int>() + by["supervisor"].get<int>() + by["fit"].get<int>() +
                by["shutdown_and_other"].get<int>(),
            s["allocations_after_warmup_all_threads"].get<int>());
  EXPECT_EQ(s["calibration"].get<std::string>(), "calibrated");
  EXPECT_GT(s["latency_ms"]["p99"].get<double>(), 0.0);
  EXPECT_GE(s["latency_ms"]["max"].get<double>(), s["latency_ms"]["p99"].get<double>() * 0.9);
  EXPECT_GE(s["vision_ms"]["max"].get<double>(), s["vision_ms"]["p50"].get<double>() * 0.9);
  EXPECT_GE(s["latency_ms"]["p99"].get<double>(), s["latency_ms"]["p50"].get<double>());
  // Every frame vision took was either shown or overwritten by a newer one (counted), and
  // every processed frame is counted once by the face state it had.
  const int processed = s["frames_processed"].get<int>();
  EXPECT_EQ(processed + s["dropped"]["vision"].get<int>(), s["frames_captured"].get<int>());
  EXPECT_EQ(s["frames_displayed"].get<int>() + s["dropped"]["render"].get<int>(), processed);
  EXPECT_EQ(s["face_frames"]["tracking"].get<int>() + s["face_frames"]["lost"].get<int>() +
                s["face_frames"]["searching"].get<int>(),
            processed);
  EXPECT_LE(s["frames_estimated"].get<int>(), processed);
  EXPECT_GT(s["frames_estimated"].get<int>(), 1000);
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  std::printf("sanitizer build: drops not asserted (a sanitised vision stage is slower than the camera)\n");
#else
  // The render here is llvmpipe on the same two cores (up to 29 ms of a 41.7 ms frame): a
  // burst of it may hold the vision thread off for a frame now and then; 2 in 1200 at most.
  EXPECT_LE(s["dropped"]["vision"].get<int>(), 2);
#endif
  EXPECT_TRUE(fs::exists(dir + "/calibration.eric"));
}

// A capture thread held off for more than a frame (another process on the same cores)
// hands on the late frame and the next, overdue one back to back. Through the frame ring
// both are processed: no vision drop in 288 frames held off 12 times (the newest-value
// mailbox before it dropped the first of 19 of 20 bursts in 480 frames), so the tracker and
// the filters see every frame. The screen shows the newer of the two (they are a
// millisecond apart; a display cannot show both): the older one's FAPs are a render drop,
// counted. Every frame is accounted for.
TEST(Run, ACaptureThreadHeldOffLosesNoFrame) {
  const std::string dir = tmpDir("heldoff");
  const pid_t pid = spawn({ERIFACE_BINARY, "run", "--config", std::string(ERIFACE_TEST_DATA) + "/config/held_off.toml",
                           "--source", "synth:seed=5", "--display", "headless", "--frames", "288", "--stats-json",
                           dir + "/stats.json", "--state-dir", dir});
  ASSERT_EQ(waitExit(pid), 0);
  const auto s = readJson(dir + "/stats.json");
  std::printf("held off 12 times: dropped vision %d render %d, latency max %.1f ms\n",
              s["dropped"]["vision"].get<int>(), s["dropped"]["render"].get<int>(),
              s["latency_ms"]["max"].get<double>());
  EXPECT_EQ(s["frames_captured"].get<int>(), 288);
  EXPECT_EQ(s["frames_processed"].get<int>() + s["dropped"]["vision"].get<int>(), 288);
  EXPECT_EQ(s["frames_displayed"].get<int>() + s["dropped"]["render"].get<int>(), s["frames_processed"].get<int>());
  EXPECT_GE(s["latency_ms"]["max"].get<double>(), 60.0) << "the held-off frames were shown late, not lost";
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  std::printf("sanitizer build: drops not asserted (a sanitised vision stage is slower than the camera)\n");
#else
  EXPECT_EQ(s["dropped"]["vision"].get<int>(), 0);
#endif
}

// --free-run on a file is offline processing on the file's own frame times: the same file
// gives the same FAPs, byte for byte, however fast or slow the machine was.
TEST(Run, FreeRunOnAFileGivesTheSameFapsEveryTime) {
  const std::string dir = tmpDir("freerun");
  ASSERT_EQ(waitExit(spawn({ERIFACE_BINARY, "synth", "--out", dir + "/clip", "--frames", "120", "--seed", "8"})), 0);
  std::string out[2];
  for (int k = 0; k < 2; ++k) {
    out[k] = dir + "/run" + std::to_string(k) + ".fap";
    ASSERT_EQ(waitExit(spawn({ERIFACE_BINARY, "run", "--source", "file:" + dir + "/clip/video.avi", "--free-run",
                              "--display", "none", "--calibrate-from-start", "--state-dir",
                              dir + "/state" + std::to_string(k), "--fap-out", out[k]})),
              0);
  }
  auto slurp = [](const std::string& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  };
  const std::string a = slurp(out[0]), b = slurp(out[1]);
  EXPECT_GT(a.size(), 1000u);
  EXPECT_EQ(std::count(a.begin(), a.end(), '\n'), 2 + 2 * 120)
      << "a header line, then a mask and a value line per frame";
  EXPECT_TRUE(a == b) << "the two runs' FAPs differ";
}

// A NOTIFY_SOCKET of our own: READY, STATUS and WATCHDOG arrive; when the vision stage is
// made to stall (test-only config), WATCHDOG stops while the process keeps running.
TEST(Run, NotifiesSystemdAndStopsPettingTheWatchdogWhenStalled) {
  const std::string dir = tmpDir("notify");
  const std::string sock = dir + "/notify.sock";
  const int fd = notifySocket(sock);
  ASSERT_GE(fd, 0);
  const pid_t pid = spawn({ERIFACE_BINARY, "run", "--config", std::string(ERIFACE_TEST_DATA) + "/config/stall.toml",
                           "--source", "synth:seed=4", "--display", "none", "--frames", "240", "--state-dir", dir},
                          {"NOTIFY_SOCKET=" + sock, "WATCHDOG_USEC=600000"});
  using Clock = std::chrono::steady_clock;
  bool ready = false, status = false;
  int watchdogBefore = 0, watchdogAfter = 0;
  Clock::time_point readyAt{};
  const auto deadline = Clock::now() + std::chrono::seconds(120);
  while (Clock::now() < deadline) {
    char buf[512];
    const ssize_t n = recv(fd, buf, sizeof buf - 1, 0);
    if (ready && Clock::now() - readyAt > std::chrono::seconds(8)) break;
    if (n <= 0) continue;
    buf[n] = 0;
    const std::string m(buf);
    if (m.find("READY=1") != std::string::npos) ready = true, readyAt = Clock::now();
    if (m.find("STATUS=") != std::string::npos) status = true;
    if (m.find("WATCHDOG=1") != std::string::npos) {
      // The stall begins after 48 frames (2 s at 24 fps); allow one period of slack.
      if (Clock::now() - readyAt < std::chrono::milliseconds(1500)) ++watchdogBefore;
      if (Clock::now() - readyAt > std::chrono::milliseconds(3500)) ++watchdogAfter;
    }
  }
  const bool alive = kill(pid, 0) == 0;
  kill(pid, SIGTERM);
  waitExit(pid);
  close(fd);
  EXPECT_TRUE(ready);
  EXPECT_TRUE(status);
  EXPECT_GE(watchdogBefore, 2);
  EXPECT_EQ(watchdogAfter, 0);
  EXPECT_TRUE(alive);
}

// The camera goes away for three seconds and comes back: the journal says so, STATUS says
// "no camera", the avatar stays on screen (idle), systemd's watchdog keeps being petted
// (a missing camera is not a hung program) and frames resume.
TEST(Run, CameraLostAndBackKeepsTheServiceAlive) {
  const std::string dir = tmpDir("unplug");
  const std::string sock = dir + "/notify.sock";
  const int fd = notifySocket(sock);
  ASSERT_GE(fd, 0);
  const pid_t pid = spawn({ERIFACE_BINARY, "run", "--config", std::string(ERIFACE_TEST_DATA) + "/config/unplug.toml",
                           "--source", "synth:seed=4", "--display", "headless", "--frames", "144", "--state-dir", dir,
                           "--stats-json", dir + "/stats.json", "--record", dir + "/avatar.avi"},
                          {"NOTIFY_SOCKET=" + sock, "WATCHDOG_USEC=900000"}, dir + "/stderr.txt");
  bool noCamera = false, back = false;
  int watchdogWhileLost = 0;
  const int status = notifyUntilExit(fd, pid, 120, [&](const std::string& m) {
    if (m.find("STATUS=no camera") != std::string::npos)
      noCamera = true;
    else if (noCamera && m.find("STATUS=") != std::string::npos)
      back = true;
    if (noCamera && !back && m.find("WATCHDOG=1") != std::string::npos) ++watchdogWhileLost;
  });
  close(fd);
  ASSERT_EQ(status, 0);
  EXPECT_TRUE(noCamera) << "STATUS=no camera while it was away";
  EXPECT_TRUE(back) << "STATUS changed back when it returned";
  EXPECT_GE(watchdogWhileLost, 4) << "3 s without a camera, watchdog period 300 ms";
  std::ifstream err(dir + "/stderr.txt");
  const std::string log((std::istreambuf_iterator<char>(err)), std::istreambuf_iterator<char>());
  EXPECT_NE(log.find("camera lost: device gone"), std::string::npos) << log;
  EXPECT_NE(log.find("camera back: synth"), std::string::npos) << log;
  const auto s = readJson(dir + "/stats.json");
  EXPECT_EQ(s["camera"]["lost"].get<int>(), 1);
  EXPECT_EQ(s["camera"]["back"].get<int>(), 1);
  EXPECT_EQ(s["frames_captured"].get<int>(), 144) << "frames resumed after the camera came back";
  // The screen kept showing the avatar while the camera was away (idle frames, up to 10 a
  // second; at least 10 in the 3 s even on a loaded machine or under a sanitizer).
  cv::VideoCapture rec(dir + "/avatar.avi");
  int recorded = 0;
  for (cv::Mat f; rec.read(f);) ++recorded;
  EXPECT_GE(recorded, s["frames_displayed"].get<int>() + 10);
}

// The display goes away (as a KMS display does when its device is unplugged: the page flip
// fails) after 48 frames and cannot be opened again for 3 s: the journal says so, STATUS
// says "no display", systemd's watchdog keeps being petted (vision goes on: a missing
// screen is not a hung program, and a restart would not bring it back), the screen and
// the avatar are made again, frames are shown again, every frame is accounted for, and the
// reconnection's allocations are counted apart from the frame path's (none).
TEST(Run, DisplayLostAndBackKeepsTheServiceAlive) {
  const std::string dir = tmpDir("display");
  const std::string sock = dir + "/notify.sock";
  const int fd = notifySocket(sock);
  ASSERT_GE(fd, 0);
  const pid_t pid =
      spawn({ERIFACE_BINARY, "run", "--config", std::string(ERIFACE_TEST_DATA) + "/config/display_lost.toml",
             "--source", "synth:seed=4", "--display", "headless", "--frames", "240", "--state-dir", dir, "--stats-json",
             dir + "/stats.json", "--record", dir + "/avatar.avi"},
            {"NOTIFY_SOCKET=" + sock, "WATCHDOG_USEC=900000"}, dir + "/stderr.txt");
  bool noDisplay = false, back = false;
  int watchdogWhileLost = 0;
  const int status = notifyUntilExit(fd, pid, 120, [&](const std::string& m) {
    if (m.find("STATUS=no display") != std::string::npos)
      noDisplay = true;
    else if (noDisplay && m.find("STATUS=") != std::string::npos)
      back = true;
    if (noDisplay && !back && m.find("WATCHDOG=1") != std::string::npos) ++watchdogWhileLost;
  });
  close(fd);
  ASSERT_EQ(status, 0);
  EXPECT_TRUE(noDisplay) << "STATUS=no display while it was away";
  EXPECT_TRUE(back) << "STATUS changed back when it returned";
  EXPECT_GE(watchdogWhileLost, 4) << "3 s or more without a display, watchdog period 300 ms";
  std::ifstream err(dir + "/stderr.txt");
  const std::string log((std::istreambuf_iterator<char>(err)), std::istreambuf_iterator<char>());
  EXPECT_NE(log.find("display lost: page flip failed: No such device"), std::string::npos) << log;
  EXPECT_NE(log.find("display still away: no KMS device"), std::string::npos) << log;
  EXPECT_NE(log.find("display back: headless"), std::string::npos) << log;
  const auto s = readJson(dir + "/stats.json");
  EXPECT_EQ(s["screen"]["lost"].get<int>(), 1);
  EXPECT_EQ(s["screen"]["back"].get<int>(), 1);
  EXPECT_EQ(s["frames_captured"].get<int>(), 240);
  EXPECT_EQ(s["dropped"]["vision"].get<int>(), 0) << "vision went on while the screen was away";
  const int shown = s["frames_displayed"].get<int>();
  EXPECT_EQ(shown + s["dropped"]["render"].get<int>(), s["frames_processed"].get<int>());
  EXPECT_GT(shown, 48 + 24) << "frames were shown again after it came back";
  EXPECT_EQ(s["allocations_after_warmup"].get<int>(), 0);
  EXPECT_GT(s["allocations_after_warmup_by_thread"]["screen_reopened"].get<int>(), 0);
  // The recording is what the screen showed: the frames before the loss and after it, the
  // avatar drawn on the new screen (its face, not the background, in the middle).
  cv::VideoCapture rec(dir + "/avatar.avi");
  std::vector<cv::Mat> frames;
  for (cv::Mat f; rec.read(f);) frames.push_back(f.clone());
  EXPECT_EQ(static_cast<int>(frames.size()), shown);
  ASSERT_FALSE(frames.empty());
  const cv::Mat& last = frames.back();
  const cv::Vec3b centre = last.at<cv::Vec3b>(last.rows / 2, last.cols / 2), corner = last.at<cv::Vec3b>(2, 2);
  EXPECT_GT(cv::norm(cv::Vec3d(centre) - cv::Vec3d(corner)), 40.0) << "the last frame shows the avatar";
  cv::imwrite(dir + "/after.png", last);
}

// A crash (here a SIGSEGV sent to it) leaves its address, the mapping the instruction is in
// and a backtrace in the journal (stderr), and the process still dies of the signal, so
// that systemd restarts it and counts the failure.
TEST(Run, AFatalSignalLeavesItsBacktraceInTheJournal) {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  GTEST_SKIP() << "the sanitizers install their own crash handlers (and report a crash themselves)";
#endif
  const std::string dir = tmpDir("fatal");
  const std::string err = dir + "/stderr.txt";
  const pid_t pid = spawn(
      {ERIFACE_BINARY, "run", "--source", "synth:seed=3", "--display", "none", "--frames", "480", "--state-dir", dir},
      {}, err);
  std::string log;
  for (int i = 0; i < 600 && log.find("eriface: source ") == std::string::npos; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    std::ifstream in(err);
    log.assign((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  }
  ASSERT_NE(log.find("eriface: source "), std::string::npos) << log;
  kill(pid, SIGSEGV);
  EXPECT_EQ(waitExit(pid), 128 + SIGSEGV);
  std::ifstream in(err);
  log.assign((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_NE(log.find("eriface: fatal signal 11 (Segmentation fault) at address 0x"), std::string::npos) << log;
  // Where it was: the instruction's mapping (a library or the program, with the offset).
  EXPECT_NE(log.find("eriface: in mapping "), std::string::npos) << log;
  const size_t at = log.find("eriface: backtrace:");
  ASSERT_NE(at, std::string::npos) << log;
  int frames = 0;
  for (size_t p = log.find("eriface-tools(", at); p != std::string::npos; p = log.find("eriface-tools(", p + 1))
    ++frames;
  EXPECT_GE(frames, 3) << log;
}

// Cameras slower and faster than the 24 fps the product is tuned for: the same synthetic
// person as a 5 fps and a 60 fps file, played at its rate. At 5 fps every frame is taken,
// and the calibration is the same second as at 24 fps (5 frames; 24 frames, 4.8 s of a
// visitor holding still, were refused as "moving"). At 60 fps the capture thread passes 2
// frames of every 5 to vision (24 a second; vision at 60 dropped frames here and would
// not keep up on a kiosk's core), the rest counted as skipped. Both: no more vision drops
// than at 24 fps, every frame shown or counted, calibrated, nothing allocated, and systemd's watchdog petted
// without a gap of a whole period (1 s here), however long a frame takes to come.
TEST(Run, CamerasAtFiveAndSixtyFramesASecond) {
  const std::string dir = tmpDir("rates");
  ASSERT_EQ(waitExit(spawn({ERIFACE_BINARY, "synth", "--out", dir + "/clip", "--frames", "240", "--seed", "8"})), 0);
  std::vector<cv::Mat> frames;
  cv::VideoCapture in(dir + "/clip/video.avi");
  for (cv::Mat f; in.read(f);) frames.push_back(f.clone());
  ASSERT_EQ(frames.size(), 240u);
  for (const int fps : {5, 60}) {
    SCOPED_TRACE(std::to_string(fps) + " fps");
    const int n = 240 * fps / 24;  // the 10 s performance at its own speed
    const std::string clip = dir + "/at" + std::to_string(fps) + ".avi";
    {
      cv::VideoWriter w(clip, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps, frames[0].size());
      ASSERT_TRUE(w.isOpened());
      for (int i = 0; i < n; ++i) w.write(frames[static_cast<size_t>(i * 24 / fps)]);
    }
    const std::string sock = dir + "/notify" + std::to_string(fps) + ".sock";
    const int fd = notifySocket(sock);
    ASSERT_GE(fd, 0);
    const std::string stats = dir + "/stats" + std::to_string(fps) + ".json";
    const pid_t pid =
        spawn({ERIFACE_BINARY, "run", "--source", "file:" + clip, "--display", "none", "--calibrate-from-start",
               "--state-dir", dir + "/state" + std::to_string(fps), "--stats-json", stats},
              {"NOTIFY_SOCKET=" + sock, "WATCHDOG_USEC=1000000"});
    using Clock = std::chrono::steady_clock;
    Clock::time_point last{};
    double maxGapS = 0;
    int pets = 0;
    const int status = notifyUntilExit(fd, pid, 180, [&](const std::string& m) {
      if (m.find("READY=1") != std::string::npos) last = Clock::now();
      if (m.find("WATCHDOG=1") != std::string::npos && last != Clock::time_point{}) {
        maxGapS = std::max(maxGapS, std::chrono::duration<double>(Clock::now() - last).count());
        last = Clock::now();
        ++pets;
      }
    });
    close(fd);
    ASSERT_EQ(status, 0);
    const auto s = readJson(stats);
    const int captured = s["frames_captured"].get<int>(), skipped = s["frames_skipped"].get<int>();
    EXPECT_EQ(captured + skipped, n);
    EXPECT_EQ(skipped, fps == 5 ? 0 : n * 3 / 5);
    EXPECT_EQ(s["frames_displayed"].get<int>() + s["dropped"]["vision"].get<int>() + s["dropped"]["render"].get<int>(),
              captured);
#if !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
    // As in RealTimeFixedMemoryAndStatistics: the render shares the two cores (2 at most).
    // (A sanitised vision stage is slower than the camera: not asserted there.)
    EXPECT_LE(s["dropped"]["vision"].get<int>(), 2);
#endif
    const double visionRate = fps == 5 ? 5.0 : 24.0;
    EXPECT_NEAR(s["fps"]["capture"].get<double>(), visionRate, 0.1 * visionRate);
    EXPECT_EQ(s["calibration"].get<std::string>(), "calibrated");
    EXPECT_EQ(s["allocations_after_warmup"].get<int>(), 0);
    EXPECT_GE(pets, 14) << "a pet every half period (0.5 s) of the 10 s";
    EXPECT_LT(maxGapS, 1.0) << "the watchdog would have fired";
  }
}

// `eriface calibrate` signals the running instance (SIGUSR1): the calibration is taken
// and saved in the state directory.
TEST(Run, CalibrateCommandSignalsTheRunningInstance) {
  const std::string dir = tmpDir("calibrate");
  const std::string pidFile = dir + "/eriface.pid";
  const pid_t pid = spawn({ERIFACE_BINARY, "run", "--source", "synth:seed=5", "--display", "none", "--frames", "480",
                           "--stats-json", dir + "/stats.json", "--state-dir", dir, "--pid-file", pidFile});
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(90);
  while (!fs::exists(pidFile) && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_TRUE(fs::exists(pidFile));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_EQ(waitExit(spawn({ERIFACE_BINARY, "calibrate", "--pid-file", pidFile})), 0);
  ASSERT_EQ(waitExit(pid), 0);
  EXPECT_EQ(readJson(dir + "/stats.json")["calibration"].get<std::string>(), "calibrated");
  EXPECT_NO_THROW(loadCalibration(dir + "/calibration.eric", CanonicalGeometry{}));
}

// Signals that arrive together are all taken: SIGHUP is said to do nothing, SIGUSR2 asks
// for an enrollment, and the run goes on, SIGPIPE does not kill it, and a SIGTERM with a SIGUSR1 right behind it
// still stops the run (one signal slot lost the SIGTERM, and the run went on to its frame
// limit). The pid file goes with the run.
TEST(Run, SignalsArrivingTogetherAreAllTaken) {
  const std::string dir = tmpDir("signals");
  const std::string pidFile = dir + "/eriface.pid";
  const pid_t pid = spawn({ERIFACE_BINARY, "run", "--source", "synth:seed=5", "--display", "none", "--frames", "480",
                           "--stats-json", dir + "/stats.json", "--state-dir", dir, "--pid-file", pidFile},
                          {}, dir + "/stderr.txt");
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(90);
  while (!fs::exists(pidFile) && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_TRUE(fs::exists(pidFile));
  for (int s : {SIGHUP, SIGUSR2, SIGPIPE}) kill(pid, s);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  int status = 0;
  EXPECT_EQ(waitpid(pid, &status, WNOHANG), 0) << "SIGHUP, SIGUSR2 or SIGPIPE ended the run";
  kill(pid, SIGTERM);
  kill(pid, SIGUSR1);
  ASSERT_EQ(waitExit(pid), 0);
  const auto s = readJson(dir + "/stats.json");
  // 480 frames are 20 s of a 24 fps camera: the run stopped on the SIGTERM, 1 s in.
  EXPECT_LT(s["frames_captured"].get<int>(), 480);
  std::ifstream err(dir + "/stderr.txt");
  const std::string text((std::istreambuf_iterator<char>(err)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("SIGHUP: the config is read once"), std::string::npos) << text;
  EXPECT_NE(text.find("enrollment requested (SIGUSR2)"), std::string::npos) << text;
  EXPECT_NE(text.find("stopping on SIGTERM"), std::string::npos) << text;
  EXPECT_FALSE(fs::exists(pidFile)) << "the pid file outlived the run";
}

// A pid file naming a process that is not eriface (a stale file whose pid was reused) is
// refused, and that process is not signalled: SIGUSR1 would have killed this `sleep`.
TEST(Run, CalibrateRefusesAPidFileThatNamesAnotherProcess) {
  const std::string dir = tmpDir("stalepid");
  const pid_t sleeper = fork();
  if (sleeper == 0) {
    execl("/bin/sleep", "sleep", "30", static_cast<char*>(nullptr));
    _exit(127);
  }
  ASSERT_GT(sleeper, 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // exec'd: its comm is "sleep"
  const std::string pidFile = dir + "/eriface.pid";
  std::ofstream(pidFile) << sleeper << '\n';
  EXPECT_EQ(waitExit(spawn({ERIFACE_BINARY, "calibrate", "--pid-file", pidFile}, {}, dir + "/stderr.txt")), 2);
  int status = 0;
  EXPECT_EQ(waitpid(sleeper, &status, WNOHANG), 0) << "the unrelated process was signalled";
  std::ifstream err(dir + "/stderr.txt");
  const std::string text((std::istreambuf_iterator<char>(err)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("is 'sleep', not eriface"), std::string::npos) << text;
  kill(sleeper, SIGKILL);
  waitpid(sleeper, &status, 0);
  // A pid that is gone: the process just reaped.
  EXPECT_EQ(waitExit(spawn({ERIFACE_BINARY, "calibrate", "--pid-file", pidFile}, {}, dir + "/stderr2.txt")), 2);
}

// A calibration record of one grey level, with a mouth patch of the default flow's size.
static NeutralRecord uniformRecord(int level) {
  NeutralRecord r;
  r.geometry = CanonicalGeometry{};
  r.frames = 24;
  r.meanLevel = static_cast<float>(level);
  r.meanQ8.assign(static_cast<size_t>(r.geometry.width * r.geometry.height), static_cast<uint16_t>(level * 256));
  const FlowPatch p;
  r.flowReference.assign(static_cast<size_t>(p.width * p.height), static_cast<uint8_t>(level));
  return r;
}

// SIGKILL at random moments while calibrations are being saved: afterwards the file is
// always the old record or the new one, intact.
TEST(CalibrationStore, SurvivesSigkillAtAnyMoment) {
  const std::string dir = tmpDir("kill");
  const std::string path = dir + "/calibration.eric";
  CanonicalGeometry g;
  const NeutralRecord old = uniformRecord(100);
  std::mt19937 rng(12345);
  int seenA = 0, seenB = 0;
  for (int i = 0; i < 120; ++i) {
    saveCalibration(path, old);  // the old calibration (record A)
    int fds[2];
    ASSERT_EQ(pipe(fds), 0);
    const pid_t pid = fork();
    if (pid == 0) {
      dup2(fds[1], 1);
      close(fds[0]);
      execl(ERIFACE_CALIB_WRITER, ERIFACE_CALIB_WRITER, path.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    close(fds[1]);
    char ready = 0;
    ASSERT_EQ(read(fds[0], &ready, 1), 1) << "the writer did not start";
    close(fds[0]);
    std::this_thread::sleep_for(std::chrono::microseconds(std::uniform_int_distribution<int>(0, 20000)(rng)));
    kill(pid, SIGKILL);
    waitExit(pid);
    NeutralRecord r;
    ASSERT_NO_THROW(r = loadCalibration(path, g)) << "after kill " << i;
    ASSERT_TRUE(r.frames == 24 || r.frames == 30);
    const uint16_t want = r.frames == 24 ? 100 * 256 : 150 * 256;
    for (uint16_t v : r.meanQ8) ASSERT_EQ(v, want);
    ASSERT_EQ(r.flowReference.size(), 72u * 52u);
    for (uint8_t v : r.flowReference) ASSERT_EQ(v, want >> 8);
    (r.frames == 24 ? seenA : seenB)++;
  }
  std::printf("120 kills while saving: then record A (old or re-saved) %d, record B %d, never damaged\n", seenA, seenB);
  EXPECT_GT(seenB, 10);  // saves did complete between kills: the test exercised renames
  EXPECT_GT(seenA, 10);
}

// The save never writes through a symlink: one planted where the calibration goes is
// replaced by the file (its target untouched), one planted at the old fixed temporary name
// is not used; temporaries a killed writer left are cleaned up once they are a minute old.
TEST(CalibrationStore, NeverWritesThroughASymlinkAndCleansUpStaleTemporaries) {
  const std::string dir = tmpDir("symlink");
  const std::string path = dir + "/calibration.eric", victim = dir + "/victim.txt";
  { std::ofstream(victim) << "precious"; }
  ASSERT_EQ(symlink(victim.c_str(), path.c_str()), 0);
  ASSERT_EQ(symlink(victim.c_str(), (path + ".tmp").c_str()), 0);
  saveCalibration(path, uniformRecord(90));
  std::ifstream in(victim);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text, "precious");
  EXPECT_TRUE(fs::is_regular_file(fs::symlink_status(path))) << "the symlink was replaced by the file";
  EXPECT_NO_THROW(loadCalibration(path, CanonicalGeometry{}));
  const std::string stale = dir + "/.calibration.eric.AAAAAA", young = dir + "/.calibration.eric.BBBBBB";
  { std::ofstream(stale) << "left by a killed writer"; }
  { std::ofstream(young) << "another writer's, in progress"; }
  fs::last_write_time(stale, fs::file_time_type::clock::now() - std::chrono::minutes(5));
  saveCalibration(path, uniformRecord(91));
  EXPECT_FALSE(fs::exists(stale));
  EXPECT_TRUE(fs::exists(young));
  EXPECT_TRUE(fs::is_symlink(path + ".tmp")) << "not ours: left alone";
}

// Version 2 keeps the neutral mouth patch; a version-1 file (none) is still read, and a
// cut or padded file is refused by name.
TEST(CalibrationStore, KeepsTheMouthPatchAndReadsVersionOne) {
  const std::string dir = tmpDir("patch");
  const std::string path = dir + "/calibration.eric";
  CanonicalGeometry g;
  NeutralRecord r = uniformRecord(90);
  for (size_t i = 0; i < r.flowReference.size(); ++i) r.flowReference[i] = static_cast<uint8_t>(i * 7);
  saveCalibration(path, r);
  const NeutralRecord back = loadCalibration(path, g);
  EXPECT_EQ(back.flowReference, r.flowReference);
  EXPECT_EQ(back.meanQ8, r.meanQ8);
  // Version 1: the same without the patch field, CRC over what precedes it.
  std::string v1;
  {
    std::ifstream in(path, std::ios::binary);
    v1.assign(std::istreambuf_iterator<char>(in), {});
  }
  const size_t meanEnd = 4 + 4 * 4 + 4 + r.meanQ8.size() * 2;
  v1.resize(meanEnd);
  v1[4] = 1;
  const uint32_t crc = crc32(v1);
  v1.append(reinterpret_cast<const char*>(&crc), 4);
  std::ofstream(path, std::ios::binary).write(v1.data(), static_cast<std::streamsize>(v1.size()));
  const NeutralRecord old = loadCalibration(path, g);
  EXPECT_TRUE(old.flowReference.empty());
  EXPECT_EQ(old.meanQ8, r.meanQ8);
  // Cut inside the patch.
  saveCalibration(path, r);
  fs::resize_file(path, fs::file_size(path) - 100);
  try {
    (void)loadCalibration(path, g);
    FAIL() << "a truncated calibration was read";
  } catch (const CalibrationFileError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

namespace {

// The frames of an .avi the run recorded.
std::vector<cv::Mat> readRecording(const std::string& path) {
  cv::VideoCapture cap(path);
  EXPECT_TRUE(cap.isOpened()) << path;
  std::vector<cv::Mat> frames;
  cv::Mat f;
  while (cap.read(f)) frames.push_back(f.clone());
  return frames;
}

// The largest change between frames a tenth of the recording apart, after the calibration's
// first quarter.
double largestChange(const std::vector<cv::Mat>& frames) {
  double moved = 0;
  const size_t step = std::max<size_t>(frames.size() / 10, 1);
  for (size_t i = frames.size() / 4; i + step < frames.size(); i += step)
    moved = std::max(moved, cv::norm(frames[i], frames[i + step], cv::NORM_L1));
  return moved;
}

}  // namespace

// What the render thread draws reaches the recording: the avatar, lit, and moving.
TEST(Run, RecordsTheAvatarFromTheRenderThread) {
  const std::string dir = tmpDir("record");
  ASSERT_EQ(waitExit(spawn({ERIFACE_BINARY, "run", "--source", "synth:seed=6", "--display", "headless", "--frames",
                            "96", "--record", dir + "/avatar.avi", "--calibrate-from-start", "--state-dir", dir,
                            "--stats-json", dir + "/stats.json"})),
            0);
  const auto stats = readJson(dir + "/stats.json");
  const std::vector<cv::Mat> frames = readRecording(dir + "/avatar.avi");
  // Every frame the render thread showed is in the recording. How many it showed depends on
  // the machine (llvmpipe plus the encoder on a loaded CI core, a sanitizer build): a live
  // source drops what the renderer cannot keep up with, so only enough to judge the motion
  // by is asked for.
  EXPECT_EQ(frames.size(), stats["frames_displayed"].get<uint64_t>());
  ASSERT_GE(frames.size(), 24u);
  cv::Mat grey, centre;
  cv::cvtColor(frames[frames.size() - 4], grey, cv::COLOR_BGR2GRAY);
  centre = grey(cv::Rect(grey.cols / 3, grey.rows / 4, grey.cols / 3, grey.rows / 2));
  cv::Scalar mean, sd;
  cv::meanStdDev(centre, mean, sd);
  EXPECT_GT(mean[0], 60.0) << "the face in the middle of the picture is lit";
  EXPECT_GT(sd[0], 10.0) << "and has features";
  EXPECT_GT(largestChange(frames), 1000.0) << "the avatar moves";
}

#ifdef ERIFACE_VALID_AVATAR
// A glTF avatar ([avatar] file; the VALID avatar of the shared data) on the render thread:
// every shown frame recorded, skin in the middle of the picture, moving, no allocation.
TEST(Run, DrivesAGltfAvatarFromTheRenderThread) {
  const std::string dir = tmpDir("gltf");
  ASSERT_EQ(waitExit(spawn({ERIFACE_BINARY, "run", "--source", "synth:seed=6", "--display", "headless", "--frames",
                            "96", "--record", dir + "/avatar.avi", "--calibrate-from-start", "--state-dir", dir,
                            "--stats-json", dir + "/stats.json", "--avatar", ERIFACE_VALID_AVATAR})),
            0);
  const auto stats = readJson(dir + "/stats.json");
  EXPECT_EQ(stats["allocations_after_warmup"].get<uint64_t>(), 0u);
  const std::vector<cv::Mat> frames = readRecording(dir + "/avatar.avi");
  EXPECT_EQ(frames.size(), stats["frames_displayed"].get<uint64_t>());
  ASSERT_GE(frames.size(), 24u);
  const cv::Mat& last = frames[frames.size() - 4];
  const cv::Scalar face = cv::mean(last(cv::Rect(last.cols * 2 / 5, last.rows / 3, last.cols / 5, last.rows / 4)));
  EXPECT_GT(face[2], face[0] + 30) << "skin (red over blue) in the middle of the picture, not the background";
  EXPECT_GT(largestChange(frames), 1000.0) << "the avatar moves";
}
#endif

// [testing] stall_file: the vision stage hangs when the file appears (the VM test's watchdog
// fault), not before: WATCHDOG=1 keeps coming until then, and stops after.
TEST(Run, StallFileHangsTheVisionStageWhenItAppears) {
  const std::string dir = tmpDir("stallfile");
  const std::string sock = dir + "/notify.sock", stall = dir + "/stall", config = dir + "/stall.toml";
  std::ofstream(config) << "[testing]\nstall_file = \"" << stall << "\"\n";
  const int fd = notifySocket(sock);
  ASSERT_GE(fd, 0);
  const pid_t pid = spawn(
      {ERIFACE_BINARY, "run", "--config", config, "--source", "synth:seed=4", "--display", "none", "--state-dir", dir},
      {"NOTIFY_SOCKET=" + sock, "WATCHDOG_USEC=600000"});
  using Clock = std::chrono::steady_clock;
  Clock::time_point readyAt{}, stalledAt{};
  bool ready = false, stalled = false;
  int before = 0, after = 0;
  const auto deadline = Clock::now() + std::chrono::seconds(120);
  while (Clock::now() < deadline) {
    char buf[512];
    const ssize_t n = recv(fd, buf, sizeof buf - 1, 0);
    if (ready && !stalled && Clock::now() - readyAt > std::chrono::seconds(3)) {
      std::ofstream(stall) << "stall\n";
      stalled = true;
      stalledAt = Clock::now();
    }
    if (stalled && Clock::now() - stalledAt > std::chrono::seconds(5)) break;
    if (n <= 0) continue;
    buf[n] = 0;
    const std::string m(buf);
    if (m.find("READY=1") != std::string::npos) ready = true, readyAt = Clock::now();
    if (m.find("WATCHDOG=1") != std::string::npos) {
      if (!stalled) ++before;
      // The file is seen within 50 ms; one period (200 ms) of pets may already be under way.
      else if (Clock::now() - stalledAt > std::chrono::milliseconds(1500))
        ++after;
    }
  }
  const bool alive = kill(pid, 0) == 0;
  kill(pid, SIGTERM);
  waitExit(pid);
  close(fd);
  EXPECT_TRUE(ready);
  EXPECT_GE(before, 4) << "petted while the file was absent";
  EXPECT_EQ(after, 0) << "not petted once it appeared";
  EXPECT_TRUE(alive);
}

// --fap-out X.csv: a row per displayed frame, its capture time (CLOCK_MONOTONIC, rising)
// and a column for each estimated FAP.
TEST(Run, FapCsvKeepsTheCaptureTimeOfEachFrame) {
  const std::string dir = tmpDir("fapcsv");
  ASSERT_EQ(waitExit(spawn({ERIFACE_BINARY, "run", "--source", "synth:seed=6", "--display", "none", "--frames", "72",
                            "--fap-out", dir + "/faps.csv", "--calibrate-from-start", "--state-dir", dir,
                            "--stats-json", dir + "/stats.json"})),
            0);
  std::ifstream in(dir + "/faps.csv");
  std::string header;
  ASSERT_TRUE(std::getline(in, header));
  EXPECT_EQ(header.rfind("capture_ns,", 0), 0u) << header;
  EXPECT_NE(header.find(",fap3,"), std::string::npos) << header;
  EXPECT_NE(header.find(",fap12,"), std::string::npos) << header;
  const size_t columns = static_cast<size_t>(std::count(header.begin(), header.end(), ',')) + 1;
  long long last = 0;
  size_t rows = 0;
  for (std::string line; std::getline(in, line); ++rows) {
    EXPECT_EQ(static_cast<size_t>(std::count(line.begin(), line.end(), ',')) + 1, columns) << line;
    const long long t = std::stoll(line.substr(0, line.find(',')));
    EXPECT_GT(t, last) << "row " << rows;
    last = t;
  }
  EXPECT_EQ(rows, readJson(dir + "/stats.json")["frames_displayed"].get<size_t>());
  EXPECT_GE(rows, 48u);
}

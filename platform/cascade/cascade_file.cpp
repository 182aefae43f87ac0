#include "cascade/cascade_file.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <opencv2/core.hpp>
#include <sstream>

#include "util/clock.hpp"

namespace eriface {

namespace {

[[noreturn]] void fail(const std::string& path, const std::string& what) { throw CascadeError(path + ": " + what); }

// "5", "0.3": a limit as the message gives it.
std::string formatSeconds(double s) {
  std::ostringstream out;
  out << s;
  return out.str();
}

}  // namespace

LbpCascade loadLbpCascade(const std::string& path) {
  std::error_code ec;
  const auto st = std::filesystem::status(path, ec);
  if (!std::filesystem::exists(st))
    fail(path, "no such cascade file (Debian's opencv-data package installs them in /usr/share/opencv4/lbpcascades)");
  if (!std::filesystem::is_regular_file(st)) fail(path, "is not a regular file (a cascade is an XML or YAML file)");
  const auto size = std::filesystem::file_size(path, ec);
  if (ec || size > kMaxCascadeBytes)
    fail(path, "is larger than " + std::to_string(kMaxCascadeBytes >> 20) + " MB: not a cascade (they are < 1 MB)");
  std::ifstream in(path, std::ios::binary);
  std::string text(static_cast<size_t>(size), '\0');
  if (!in.read(text.data(), static_cast<std::streamsize>(size))) fail(path, "cannot be read");
  return parseLbpCascade(text, path);
}

namespace {

LbpCascade parseInProcess(const std::string& text, const std::string& path) {
  if (text.empty()) fail(path, "is empty (a cascade is an XML or YAML file)");
  // A cascade is text. Control bytes are refused before OpenCV's parser sees them: from
  // memory it reads past a NUL (a SEGV in OpenCV 4.6's XML parser, found by fuzzing:
  // tests/fuzz/regressions/fuzz_cascade_xml).
  for (size_t i = 0; i < text.size(); ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c < 0x20 && c != '\t' && c != '\n' && c != '\r') {
      char hex[8];
      std::snprintf(hex, sizeof hex, "0x%02x", c);
      fail(path, "has binary data (byte " + std::string(hex) + " at offset " + std::to_string(i) +
                     "): not a text cascade file");
    }
  }
  cv::FileStorage fs;
  try {
    // OpenCV's FileStorage parses it (XML, YAML or JSON, told apart by the first bytes).
    if (!fs.open(text, cv::FileStorage::READ | cv::FileStorage::MEMORY))
      fail(path, "cannot be read as an OpenCV cascade (XML or YAML)");
  } catch (const cv::Exception& e) {
    fail(path, std::string("is not a valid cascade file: ") + e.what());
  } catch (const CascadeError&) {
    throw;
  } catch (const std::exception& e) {
    // OpenCV's parser lets standard exceptions out too (a YAML file cut short gave
    // std::length_error "basic_string::_M_create"; tests/fuzz/regressions/fuzz_cascade_xml).
    fail(path, std::string("is not a valid cascade file (OpenCV's parser: ") + e.what() + ")");
  }
  LbpCascade c;
  try {
    const cv::FileNode root = fs.getFirstTopLevelNode();
    if (root.empty() || root["stages"].empty())
      fail(path, "has no <cascade> with <stages> (an old-format Haar cascade is not supported)");
    const std::string stageType = static_cast<std::string>(root["stageType"]);
    const std::string featureType = static_cast<std::string>(root["featureType"]);
    if (stageType != "BOOST") fail(path, "stageType is '" + stageType + "', expected BOOST");
    if (featureType != "LBP")
      fail(path, "featureType is '" + featureType + "', expected LBP (Haar and HOG cascades are not supported)");
    c.windowWidth = static_cast<int>(root["width"]);
    c.windowHeight = static_cast<int>(root["height"]);
    const cv::FileNode fp = root["featureParams"];
    if (!fp.empty() && !fp["maxCatCount"].empty() && static_cast<int>(fp["maxCatCount"]) != 256)
      fail(path, "LBP features must have 256 categories");
    int stageIndex = 0;
    for (const auto& st : root["stages"]) {
      LbpCascade::Stage s;
      s.firstWeak = static_cast<int>(c.weaks.size());
      s.threshold = static_cast<float>(static_cast<double>(st["stageThreshold"]));
      for (const auto& wn : st["weakClassifiers"]) {
        std::vector<int> nodes;
        std::vector<double> leaves;
        wn["internalNodes"] >> nodes;
        wn["leafValues"] >> leaves;
        if (nodes.size() != 11 || leaves.size() != 2)
          fail(path, "stage " + std::to_string(stageIndex) +
                         ": a weak classifier is not a stump with a 256-bit category set (11 node values, 2 leaves)");
        LbpCascade::Weak w;
        w.feature = nodes[2];
        for (size_t i = 0; i < 8; ++i) w.subset[i] = static_cast<int32_t>(nodes[3 + i]);
        w.left = static_cast<float>(leaves[0]);
        w.right = static_cast<float>(leaves[1]);
        c.weaks.push_back(w);
      }
      s.weakCount = static_cast<int>(c.weaks.size()) - s.firstWeak;
      c.stages.push_back(s);
      ++stageIndex;
    }
    for (const auto& fn : root["features"]) {
      std::vector<int> r;
      fn["rect"] >> r;
      if (r.size() != 4) fail(path, "a feature's rect does not have 4 numbers");
      c.features.push_back({r[0], r[1], r[2], r[3]});
    }
  } catch (const cv::Exception& e) {
    fail(path, std::string("malformed cascade: ") + e.what());
  } catch (const CascadeError&) {
    throw;
  } catch (const std::exception& e) {
    fail(path, std::string("malformed cascade (OpenCV's parser: ") + e.what() + ")");
  }
  try {
    validateCascade(c);
  } catch (const CascadeError& e) {
    fail(path, e.what());
  }
  return c;
}

// CPU seconds (user + system) that process `pid` has used so far, from /proc/PID/stat;
// -1 when it cannot be read.
double cpuSecondsOf(pid_t pid) {
  char name[64];
  std::snprintf(name, sizeof name, "/proc/%d/stat", static_cast<int>(pid));
  std::ifstream in(name);
  std::string stat((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const size_t close = stat.rfind(')');  // the command name may hold spaces and parentheses
  if (close == std::string::npos) return -1;
  std::istringstream fields(stat.substr(close + 1));
  std::string f;
  // Fields 3..13 (state .. cmajflt), then utime and stime in clock ticks.
  for (int i = 3; i <= 13; ++i) fields >> f;
  long long utime = 0, stime = 0;
  if (!(fields >> utime >> stime)) return -1;
  return static_cast<double>(utime + stime) / static_cast<double>(::sysconf(_SC_CLK_TCK));
}

enum class ReadEnd { kDone, kEof, kCpuLimit, kWallLimit };

// Reads exactly `n` bytes of `fd` into `out`, unless the peer closes it (kEof), or the
// child `pid` has used `cpuLimitS` seconds of CPU more than `cpuStartS`, or `wallLimitNs`
// have passed.
ReadEnd readReply(int fd, char* out, size_t n, pid_t pid, double cpuStartS, double cpuLimitS, int64_t wallLimitNs) {
  const int64_t deadline = monotonicNs() + wallLimitNs;
  // The child's CPU time is looked at every tenth of its limit (at most every 100 ms).
  const int64_t pollMs = std::clamp<int64_t>(static_cast<int64_t>(cpuLimitS * 100.0), 1, 100);
  size_t got = 0;
  while (got < n) {
    const int64_t left = deadline - monotonicNs();
    if (left <= 0) return ReadEnd::kWallLimit;
    if (cpuSecondsOf(pid) - cpuStartS >= cpuLimitS) return ReadEnd::kCpuLimit;
    pollfd p{fd, POLLIN, 0};
    const int r = ::poll(&p, 1, static_cast<int>(std::min<int64_t>(left / 1000000 + 1, pollMs)));
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) return ReadEnd::kWallLimit;
    if (r == 0) continue;
    const ssize_t k = ::read(fd, out + got, n - got);
    if (k < 0 && errno == EINTR) continue;
    if (k <= 0) return ReadEnd::kEof;
    got += static_cast<size_t>(k);
  }
  return ReadEnd::kDone;
}

bool readFull(int fd, void* buf, size_t n) {
  auto* p = static_cast<char*>(buf);
  for (size_t got = 0; got < n;) {
    const ssize_t k = ::read(fd, p + got, n - got);
    if (k < 0 && errno == EINTR) continue;
    if (k <= 0) return false;
    got += static_cast<size_t>(k);
  }
  return true;
}

bool sendFull(int fd, const void* buf, size_t n) {
  const auto* p = static_cast<const char*>(buf);
  for (size_t off = 0; off < n;) {
    const ssize_t k = ::send(fd, p + off, n - off, MSG_NOSIGNAL);  // a dead peer is EPIPE, not SIGPIPE
    if (k < 0 && errno == EINTR) continue;
    if (k <= 0) return false;
    off += static_cast<size_t>(k);
  }
  return true;
}

// The checking child's loop: a request is the text's and the name's lengths (two uint64)
// and their bytes; the reply is a code (0 parses and validates, 1 a CascadeError, 3 another
// exception) and the message's length (two uint32) and its bytes. EOF ends it.
[[noreturn]] void serveChecks(int fd) {
  const int devnull = ::open("/dev/null", O_WRONLY);
  if (devnull >= 0) ::dup2(devnull, 2);  // the parser's own noise (and a sanitizer's report)
  std::string text, path;
  while (true) {
    uint64_t len[2];
    if (!readFull(fd, len, sizeof len) || len[0] > kMaxCascadeBytes || len[1] > 4096) ::_exit(0);
    text.resize(len[0]);
    path.resize(len[1]);
    if (!readFull(fd, text.data(), text.size()) || !readFull(fd, path.data(), path.size())) ::_exit(0);
    uint32_t reply[2] = {0, 0};
    std::string msg;
    try {
      (void)parseInProcess(text, path);
    } catch (const CascadeError& e) {
      msg = e.what();
      reply[0] = 1;
    } catch (...) {
      reply[0] = 3;
    }
    reply[1] = static_cast<uint32_t>(msg.size());
    if (!sendFull(fd, reply, sizeof reply) || !sendFull(fd, msg.data(), msg.size())) ::_exit(0);
  }
}

}  // namespace

// OpenCV's parser first runs in a child process: OpenCV 4.6's XML and YAML parsers crash
// on some corrupt files (a 30-byte XML with a bad declaration is a SEGV; found by fuzzing,
// tests/fuzz/regressions/fuzz_cascade_xml), and a cascade file corrupted on the kiosk's
// flash must be an error naming it, not a crash at every restart. The child answers 0 when
// the text parses and validates, 1 with the error text when it does not; a child that dies
// instead crashed in the parser. Each file gets 5 s of the child's CPU time: a parser caught
// in a loop spins (OpenCV 4.6's YAML parser loops for ever on some corrupt files: found by
// fuzzing, tests/fuzz/regressions/fuzz_cascade_xml/yaml_parser_loops), and a loaded machine must not make a good file
// fail (under AddressSanitizer on a busy CI machine the default cascade once took more than 5 s of the clock). A child
// that does not run at all for 120 s is a stall, reported as such. It is forked, so it must be made before the caller
// starts threads: a lock another thread held at the fork stays held in the child. When no child can be made (fork or
// socketpair failing), the parse runs here as it would without the check.
void CascadeChecker::check(const std::string& text, const std::string& path) {
  lastHitCpuLimit_ = false;
  if (pid_ < 0) {
    int fds[2];
    if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, fds) != 0) return;
    const pid_t pid = ::fork();
    if (pid < 0) {
      ::close(fds[0]);
      ::close(fds[1]);
      return;
    }
    if (pid == 0) {
      ::close(fds[0]);
      serveChecks(fds[1]);
    }
    ::close(fds[1]);
    pid_ = pid;
    fd_ = fds[0];
  }
  const double cpuStart = std::max(0.0, cpuSecondsOf(pid_));
  const uint64_t len[2] = {text.size(), std::min<uint64_t>(path.size(), 4096)};
  uint32_t reply[2] = {0, 0};
  std::string msg;
  ReadEnd end = ReadEnd::kEof;
  if (sendFull(fd_, len, sizeof len) && sendFull(fd_, text.data(), text.size()) &&
      sendFull(fd_, path.data(), static_cast<size_t>(len[1]))) {
    end = readReply(fd_, reinterpret_cast<char*>(reply), sizeof reply, pid_, cpuStart, cpuLimitS_, 120'000'000'000);
    if (end == ReadEnd::kDone && reply[1] > 0) {
      msg.resize(std::min<uint32_t>(reply[1], 1u << 20));
      end = readReply(fd_, msg.data(), msg.size(), pid_, cpuStart, cpuLimitS_, 120'000'000'000);
    }
  }
  if (end == ReadEnd::kDone && reply[0] == 0) return;
  if (end == ReadEnd::kDone && reply[0] == 1 && !msg.empty()) throw CascadeError(msg);
  // The child is spent (it crashed, spun or stalled, or threw what it should not): the next
  // check makes another.
  if (end != ReadEnd::kEof) ::kill(pid_, SIGKILL);
  const int status = stop();
  lastHitCpuLimit_ = end == ReadEnd::kCpuLimit;
  if (end == ReadEnd::kCpuLimit)
    fail(path, "OpenCV's parser ran " + formatSeconds(cpuLimitS_) +
                   " s of CPU time without finishing: the file is corrupt (use a cascade from opencv-data)");
  if (end == ReadEnd::kWallLimit)
    fail(
        path,
        "the check of the file in a child process stalled for 120 s without running (load it before starting threads)");
  const std::string how = end == ReadEnd::kDone ? "an unexpected exception"
                          : WIFSIGNALED(status) ? std::string("signal ") + std::to_string(WTERMSIG(status))
                                                : "exit " + std::to_string(WEXITSTATUS(status));
  fail(path, "OpenCV's parser crashed on it (" + how +
                 "): the file is corrupt (reinstall opencv-data, or use a valid LBP cascade)");
}

int CascadeChecker::stop() {
  if (pid_ < 0) return 0;
  ::close(fd_);  // the child reads EOF and exits
  fd_ = -1;
  int status = 0;
  while (::waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
  }
  pid_ = -1;
  return status;
}

CascadeChecker::~CascadeChecker() { stop(); }

LbpCascade parseLbpCascade(const std::string& text, const std::string& path, CascadeChecker& checker) {
  checker.check(text, path);
  return parseInProcess(text, path);
}

LbpCascade parseLbpCascade(const std::string& text, const std::string& path) {
  CascadeChecker checker;
  return parseLbpCascade(text, path, checker);
}

}  // namespace eriface

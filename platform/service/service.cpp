#include "service/service.hpp"

#include <sys/stat.h>

#include <cstdio>
#include <cstdlib>

#ifdef ERIFACE_HAVE_SYSTEMD
#include <systemd/sd-daemon.h>
#include <systemd/sd-journal.h>
#endif

namespace eriface {

namespace {

// systemd's documented test: stderr is the journal when its device and inode are the ones
// JOURNAL_STREAM names. Then a line goes to the journal once (structured), not also as text.
bool stderrIsJournal() {
  const char* js = std::getenv("JOURNAL_STREAM");
  if (!js) return false;
  unsigned long long dev = 0, ino = 0;
  if (std::sscanf(js, "%llu:%llu", &dev, &ino) != 2) return false;
  struct stat st {};
  if (fstat(2, &st) != 0) return false;
  return static_cast<unsigned long long>(st.st_dev) == dev && static_cast<unsigned long long>(st.st_ino) == ino;
}

}  // namespace

Service::Service() {
  const bool journalStderr = stderrIsJournal();
  toStderr_ = !journalStderr;
#ifdef ERIFACE_HAVE_SYSTEMD
  toJournal_ = journalStderr || std::getenv("INVOCATION_ID") != nullptr;
  uint64_t us = 0;
  if (sd_watchdog_enabled(0, &us) > 0) watchdogUs_ = us;
#endif
}

void Service::ready(const std::string& s) {
#ifdef ERIFACE_HAVE_SYSTEMD
  sd_notifyf(0, "READY=1\nSTATUS=%s", s.c_str());
#else
  (void)s;
#endif
}

void Service::status(const std::string& s) {
#ifdef ERIFACE_HAVE_SYSTEMD
  sd_notifyf(0, "STATUS=%s", s.c_str());
#else
  (void)s;
#endif
}

void Service::watchdog() {
#ifdef ERIFACE_HAVE_SYSTEMD
  sd_notify(0, "WATCHDOG=1");
#endif
}

void Service::stopping() {
#ifdef ERIFACE_HAVE_SYSTEMD
  sd_notify(0, "STOPPING=1");
#endif
}

void Service::log(int priority, const std::string& m) {
  if (toStderr_) std::fprintf(stderr, "eriface: %s\n", m.c_str());
#ifdef ERIFACE_HAVE_SYSTEMD
  if (toJournal_)
    sd_journal_send("MESSAGE=%s", m.c_str(), "PRIORITY=%i", priority, "SYSLOG_IDENTIFIER=eriface", nullptr);
#else
  (void)priority;
#endif
}

void Service::logStats(const char* m, const JournalFields& f) {
  if (toStderr_) std::fprintf(stderr, "eriface: %s\n", m);
#ifdef ERIFACE_HAVE_SYSTEMD
  if (toJournal_)
    sd_journal_send("MESSAGE=%s", m, "PRIORITY=6", "SYSLOG_IDENTIFIER=eriface", "ERIFACE_FPS=%.1f", f.fps,
                    "ERIFACE_FACE=%s", f.face, "ERIFACE_CAMERA=%s", f.camera, "ERIFACE_CALIBRATED=%d",
                    f.calibrated ? 1 : 0, "ERIFACE_LATENCY_P50_MS=%.1f", f.latencyP50Ms, "ERIFACE_LATENCY_P99_MS=%.1f",
                    f.latencyP99Ms, "ERIFACE_DROPS=%llu", static_cast<unsigned long long>(f.drops), nullptr);
#else
  (void)f;
#endif
}

}  // namespace eriface

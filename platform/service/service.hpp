// systemd integration: sd_notify (READY, STATUS, WATCHDOG, STOPPING) and structured
// journal lines (sd_journal_send). Without a NOTIFY_SOCKET or a journal these do nothing;
// built without libsystemd they are no-ops too (the configure summary says so).
#pragma once

#include <cstdint>
#include <string>

namespace eriface {

struct JournalFields {
  double fps = 0;
  const char* face = "";
  const char* camera = "ok";  // ok or lost
  bool calibrated = false;
  double latencyP50Ms = 0, latencyP99Ms = 0;
  uint64_t drops = 0;
};

class Service {
 public:
  Service();
  bool watchdogEnabled() const { return watchdogUs_ > 0; }
  uint64_t watchdogUs() const { return watchdogUs_; }
  void ready(const std::string& status);
  void status(const std::string& status);
  void watchdog();
  void stopping();
  // One journal entry; `priority` as syslog (3 error, 4 warning, 5 notice, 6 info).
  void log(int priority, const std::string& message);
  void logStats(const char* message, const JournalFields& f);  // allocates nothing (a C string)

 private:
  uint64_t watchdogUs_ = 0;
  bool toStderr_ = true;    // not when stderr is the journal itself (JOURNAL_STREAM)
  bool toJournal_ = false;  // under systemd: structured entries through sd_journal_send
};

}  // namespace eriface

// The system calls the V4L2 capture makes, behind an interface so that tests drive the
// whole sequence (open, ioctls, mmap, poll, unplug) against a fake driver.
#pragma once

#include <sys/types.h>

#include <cstddef>

namespace eriface {

// Each call behaves as the system call of the same name: -1 (MAP_FAILED for mmap) with
// errno set on failure.
class V4l2Io {
 public:
  virtual ~V4l2Io() = default;
  virtual int open(const char* path, int flags) = 0;
  virtual int close(int fd) = 0;
  virtual int ioctl(int fd, unsigned long request, void* arg) = 0;
  virtual void* mmap(size_t length, int fd, off_t offset) = 0;  // PROT_READ|PROT_WRITE, MAP_SHARED
  virtual int munmap(void* addr, size_t length) = 0;
  virtual int poll(int fd, short events, int timeoutMs, short& revents) = 0;
  virtual void sleepMs(int ms) = 0;  // the reconnect back-off
};

// The kernel's.
V4l2Io& systemV4l2Io();

}  // namespace eriface

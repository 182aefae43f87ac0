// V4l2Io over the real system calls.
#include "camera/v4l2_io.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <chrono>
#include <thread>

namespace eriface {
namespace {

class SystemIo final : public V4l2Io {
 public:
  int open(const char* path, int flags) override { return ::open(path, flags | O_CLOEXEC); }
  int close(int fd) override { return ::close(fd); }
  int ioctl(int fd, unsigned long request, void* arg) override { return ::ioctl(fd, request, arg); }
  void* mmap(size_t length, int fd, off_t offset) override {
    return ::mmap(nullptr, length, PROT_READ | PROT_WRITE, MAP_SHARED, fd, offset);
  }
  int munmap(void* addr, size_t length) override { return ::munmap(addr, length); }
  int poll(int fd, short events, int timeoutMs, short& revents) override {
    pollfd p{fd, events, 0};
    const int r = ::poll(&p, 1, timeoutMs);
    revents = p.revents;
    return r;
  }
  void sleepMs(int ms) override { std::this_thread::sleep_for(std::chrono::milliseconds(ms)); }
};

}  // namespace

V4l2Io& systemV4l2Io() {
  static SystemIo io;
  return io;
}

}  // namespace eriface

// Camera-side interface of the pipeline: a source delivers 8-bit grey frames of a fixed
// size into buffers the pipeline allocated at start-up, each stamped with its capture
// time (CLOCK_MONOTONIC). Only the capture thread calls read(); it may block there.
#pragma once

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "fap/fap_frame.hpp"
#include "util/clock.hpp"

namespace eriface {

struct GreyFrame {
  std::vector<uint8_t> pixels;  // width * height, sized once
  int width = 0, height = 0;
  uint64_t sequence = 0;  // 0, 1, 2, ... as captured
  int64_t captureNs = 0;  // CLOCK_MONOTONIC (the latency is measured from it)
  // The frame's own time, which the smoothing and the hold run on: a file's frame time
  // (so a file gives the same FAPs however fast it is read), a camera's capture time.
  int64_t timeNs = 0;
  int truthIndex = -1;  // synthetic sources: the frame of the performance (for accuracy)
};

enum class ReadStatus { Frame, End, Lost };

class SourceError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual int width() const = 0;
  virtual int height() const = 0;
  virtual double fps() const = 0;
  virtual std::string describe() const = 0;
  // Fills `out` (sized width x height); waits until the next frame is due.
  virtual ReadStatus read(GreyFrame& out) = 0;
  // After Lost: why, in a few words (a string literal; no allocation).
  virtual const char* lostReason() const { return ""; }
  // The known FAPs of frame `truthIndex` (synthetic sources), else null.
  virtual const FapFrame* truth(int /*truthIndex*/) const { return nullptr; }
};

struct SourceOptions {
  bool freeRun = false;  // file: deliver as fast as possible instead of at the file's rate
  int frames = 0;        // synth: length of the performance (0: 1200)
};

// "file:PATH" (a video file OpenCV reads) or "synth:seed=N" (a synthetic person).
// Throws SourceError with what is wrong.
std::unique_ptr<FrameSource> openFileSource(const std::string& path, const SourceOptions& o);

}  // namespace eriface

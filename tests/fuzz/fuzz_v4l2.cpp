// libFuzzer: the V4L2 frame path against a driver the bytes describe (tests/support's fake,
// which behaves as vb2 does): the formats it offers, its frame sizes and row padding (also
// rows shorter than the picture), the frame interval it reports, buffer counts, per frame a
// fault (error flag, burst, EINTR, silent poll, spurious wake, unplug, a bad buffer index),
// a bytesused of any value (0, truncated, past the buffer), timestamps from other clocks,
// malformed or in the future, and for MJPEG either raw bytes or a real JPEG of the
// negotiated size cut short and with bytes changed. What V4l2Source accepts must deliver
// frames of its stated size, with capture times that never decrease, without reading
// outside a buffer or undefined behaviour; what it refuses is a SourceError.
#include <turbojpeg.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <vector>

#include "camera/v4l2_source.hpp"
#include "fake_v4l2.hpp"
#include "fuzz_bytes.hpp"

namespace {

// A JPEG of w x h (a gradient the bytes shade), TurboJPEG's encoder at the bytes' quality
// and chroma subsampling, then cut and changed where the bytes say.
std::vector<uint8_t> jpegFrom(eriface::fuzz::Bytes& b, int w, int h) {
  std::vector<uint8_t> rgb(static_cast<size_t>(w) * static_cast<size_t>(h) * 3);
  const uint8_t shade = b.u8();
  for (size_t i = 0; i < rgb.size(); ++i) rgb[i] = static_cast<uint8_t>(i * 7 / 3 + shade);
  tjhandle enc = tjInitCompress();
  if (!enc) abort();
  unsigned char* out = nullptr;
  unsigned long size = 0;
  const int subs[] = {TJSAMP_444, TJSAMP_422, TJSAMP_420, TJSAMP_GRAY};
  std::vector<uint8_t> jpg;
  if (tjCompress2(enc, rgb.data(), w, 0, h, TJPF_RGB, &out, &size, subs[b.u8() % 4], 10 + b.u8() % 90, 0) == 0)
    jpg.assign(out, out + size);
  tjFree(out);
  tjDestroy(enc);
  if (jpg.empty()) return jpg;
  const int edits = b.u8() % 8;
  for (int e = 0; e < edits; ++e) jpg[b.u16() % jpg.size()] = b.u8();
  if (b.u8() & 1) jpg.resize(b.u32() % (jpg.size() + 1));
  return jpg;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace eriface;
  fuzz::Bytes b{data, size};
  test::FakeV4l2 drv;
  const uint32_t all[] = {V4L2_PIX_FMT_GREY, V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_NV12, V4L2_PIX_FMT_MJPEG,
                          V4L2_PIX_FMT_RGB24};
  drv.formats.clear();
  const uint8_t offered = b.u8();
  for (int i = 0; i < 5; ++i)
    if (offered >> i & 1) drv.formats.push_back(all[i]);
  if (drv.formats.empty()) drv.formats.push_back(all[offered % 5]);
  drv.sizes.clear();
  const int nSizes = 1 + b.u8() % 3;
  for (int i = 0; i < nSizes; ++i) drv.sizes.push_back({b.u8() % 256, b.u8() % 192});  // small: many runs a second
  drv.padding = static_cast<int8_t>(b.u8());
  drv.blankFrames = true;  // the pixels' values do not matter here, their bounds do
  drv.failedOpensAfterUnplug = b.u8() % 4;
  if (b.u8() & 1) drv.reportedInterval = {b.u32() % 3, b.u32()};
  const uint8_t stamps = b.u8();
  if ((stamps & 7) == 0) drv.timestampFlags = V4L2_BUF_FLAG_TIMESTAMP_COPY;
  V4l2Options o;
  o.width = b.u16() % 600;
  o.height = b.u16() % 400;
  o.buffers = 1 + b.u8() % 9;
  o.unusableWakes = 1 + b.u8() % 6;  // the default's 48 only makes each input slower
  const int reads = b.u8() % 40;
  for (uint64_t n = 0; n < 64; ++n) {
    const uint8_t k = b.u8();
    if (k >= 1 && k <= 8) drv.faults[n] = static_cast<test::Fault>(k - 1);
    if ((k & 0xF0) == 0x80) drv.bytesusedOf[n] = b.u32();
    if ((k & 0xF0) == 0x90)
      drv.timestampOf[n] = {static_cast<time_t>(static_cast<int64_t>(b.u32()) << (b.u8() % 32)),
                            static_cast<suseconds_t>(static_cast<int32_t>(b.u32()))};
  }
  try {
    V4l2Source cam(o, drv);
    if (drv.format().pixelformat == V4L2_PIX_FMT_MJPEG) {
      const int jpegs = 1 + b.u8() % 3;
      for (int j = 0; j < jpegs; ++j) {
        if (b.u8() & 1) {
          drv.jpegs.push_back(jpegFrom(b, cam.cameraWidth(), cam.cameraHeight()));
        } else {
          std::vector<uint8_t> raw(b.u16() % 4096);
          for (auto& c : raw) c = b.u8();
          drv.jpegs.push_back(raw);
        }
      }
    }
    GreyFrame f;
    f.pixels.assign(static_cast<size_t>(cam.width()) * static_cast<size_t>(cam.height()), 0);
    const size_t pixels = f.pixels.size();
    int64_t last = 0;
    for (int r = 0; r < reads; ++r) {
      if (cam.read(f) != ReadStatus::Frame) continue;
      if (f.width != cam.width() || f.height != cam.height() || f.pixels.size() != pixels) abort();
      if (f.captureNs < last) abort();  // capture times never decrease
      last = f.captureNs;
    }
    if (cam.fps() < 0.5 || cam.fps() > 1000) abort();
  } catch (const SourceError&) {
  }
  return 0;
}

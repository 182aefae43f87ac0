// Luma extraction and MJPEG decoding for the V4L2 capture path.
#include "camera/pixel_convert.hpp"

#include <turbojpeg.h>

#include <cstring>
#include <stdexcept>

namespace eriface {

const char* cameraFormatName(CameraFormat f) {
  switch (f) {
    case CameraFormat::Grey:
      return "GREY";
    case CameraFormat::Yuyv:
      return "YUYV";
    case CameraFormat::Nv12:
      return "NV12";
    case CameraFormat::Mjpeg:
      return "MJPG";
  }
  return "?";
}

namespace {
bool fits(size_t bytes, int h, int stride, int rowBytes) {
  return stride >= rowBytes && h > 0 &&
         bytes >= static_cast<size_t>(stride) * static_cast<size_t>(h - 1) + static_cast<size_t>(rowBytes);
}
}  // namespace

bool greyToGrey(const uint8_t* src, size_t bytes, int w, int h, int stride, uint8_t* grey) {
  if (!fits(bytes, h, stride, w)) return false;
  for (int y = 0; y < h; ++y)
    std::memcpy(grey + static_cast<size_t>(y) * w, src + static_cast<size_t>(y) * stride, static_cast<size_t>(w));
  return true;
}

bool yuyvToGrey(const uint8_t* src, size_t bytes, int w, int h, int stride, uint8_t* grey) {
  if (!fits(bytes, h, stride, 2 * w)) return false;
  for (int y = 0; y < h; ++y) {
    const uint8_t* s = src + static_cast<size_t>(y) * stride;
    uint8_t* d = grey + static_cast<size_t>(y) * w;
    for (int x = 0; x < w; ++x) d[x] = s[2 * x];  // Y0 U Y1 V
  }
  return true;
}

bool nv12ToGrey(const uint8_t* src, size_t bytes, int w, int h, int stride, uint8_t* grey) {
  // The luma plane comes first; the interleaved chroma plane (h / 2 rows) must be there too.
  if (!fits(bytes, h + h / 2, stride, w)) return false;
  return greyToGrey(src, bytes, w, h, stride, grey);
}

MjpegDecoder::MjpegDecoder() : handle_(tjInitDecompress()) {
  if (!handle_) throw std::runtime_error(std::string("TurboJPEG: cannot create a decoder: ") + tjGetErrorStr());
}

MjpegDecoder::~MjpegDecoder() {
  if (handle_) tjDestroy(static_cast<tjhandle>(handle_));
}

bool MjpegDecoder::decode(const uint8_t* src, size_t bytes, int w, int h, uint8_t* grey) {
  int jw = 0, jh = 0, sub = 0, space = 0;
  auto* hd = static_cast<tjhandle>(handle_);
  // TurboJPEG 2.1 takes non-const source pointers; it does not write through them.
  auto* in = const_cast<unsigned char*>(src);
  if (bytes < 4 || tjDecompressHeader3(hd, in, static_cast<unsigned long>(bytes), &jw, &jh, &sub, &space) != 0) {
    error_ = "not a JPEG image";
    return false;
  }
  if (jw != w || jh != h) {
    error_ = "JPEG size differs from the negotiated format";
    return false;
  }
  if (tjDecompress2(hd, in, static_cast<unsigned long>(bytes), grey, w, w, h, TJPF_GRAY, 0) != 0) {
    // A warning (e.g. a truncated scan) still gives a picture; an error does not.
    if (tjGetErrorCode(hd) != TJERR_WARNING) {
      error_ = "corrupt JPEG data";
      return false;
    }
  }
  return true;
}

void boxDownscale(const uint8_t* src, int w, int h, int k, uint8_t* dst) {
  const int ow = w / k, oh = h / k, half = k * k / 2;
  for (int y = 0; y < oh; ++y)
    for (int x = 0; x < ow; ++x) {
      int sum = 0;
      for (int j = 0; j < k; ++j) {
        const uint8_t* s = src + static_cast<size_t>(y * k + j) * w + static_cast<size_t>(x) * k;
        for (int i = 0; i < k; ++i) sum += s[i];
      }
      dst[static_cast<size_t>(y) * ow + x] = static_cast<uint8_t>((sum + half) / (k * k));
    }
}

}  // namespace eriface

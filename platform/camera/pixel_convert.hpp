// Camera pixel formats to the pipeline's 8-bit grey: the luma plane of GREY, YUYV and NV12
// buffers, MJPEG decoded by libjpeg-turbo, and an integer box down-scale for cameras whose
// nearest size is a multiple of the wanted one. All work in buffers the caller allocated.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace eriface {

enum class CameraFormat { Grey, Yuyv, Nv12, Mjpeg };
const char* cameraFormatName(CameraFormat f);

// `bytes` is what the driver filled (bytesused); `stride` its bytesperline. Each returns
// false when the buffer is too short for a w x h frame (a truncated or broken buffer).
bool greyToGrey(const uint8_t* src, size_t bytes, int w, int h, int stride, uint8_t* grey);
bool yuyvToGrey(const uint8_t* src, size_t bytes, int w, int h, int stride, uint8_t* grey);
bool nv12ToGrey(const uint8_t* src, size_t bytes, int w, int h, int stride, uint8_t* grey);

// MJPEG frames through TurboJPEG's grey output (the decoder skips the chroma planes).
// libjpeg allocates its working memory per image with malloc; MJPEG is therefore only the
// fallback for cameras that offer nothing else.
class MjpegDecoder {
 public:
  MjpegDecoder();
  ~MjpegDecoder();
  MjpegDecoder(const MjpegDecoder&) = delete;
  MjpegDecoder& operator=(const MjpegDecoder&) = delete;
  // False (with lastError()) when the bytes are not a w x h JPEG.
  bool decode(const uint8_t* src, size_t bytes, int w, int h, uint8_t* grey);
  const char* lastError() const { return error_; }

 private:
  void* handle_ = nullptr;
  const char* error_ = "";
};

// dst ((w / k) x (h / k)) = the rounded mean of each k x k block of src (w x h, packed).
void boxDownscale(const uint8_t* src, int w, int h, int k, uint8_t* dst);

}  // namespace eriface

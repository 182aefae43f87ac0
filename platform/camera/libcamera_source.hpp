// A libcamera camera as a FrameSource (Debian 12's libcamera 0.0.3; newer releases are
// guarded with <libcamera/version.h>): the Viewfinder stream in NV12 or YUV420, whose first
// plane is the luma the pipeline wants; requests recycled as they complete.
#pragma once

#include <memory>
#include <string>

#include "source/frame_source.hpp"

namespace eriface {

struct LibcameraOptions {
  std::string id;  // empty: the first camera libcamera lists
  int width = 320, height = 240;
  double fps = 24;
};

// Throws SourceError when libcamera finds no camera (listing what it found) or the camera
// cannot be configured.
std::unique_ptr<FrameSource> openLibcameraSource(const LibcameraOptions& o);

}  // namespace eriface

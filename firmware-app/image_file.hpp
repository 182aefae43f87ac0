// A picture the tools write (PNG frames, the training report's plots): encoded by OpenCV,
// written through the one durable atomic write (storage/storage.hpp).
#pragma once

#include <opencv2/imgcodecs.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "storage/storage.hpp"

namespace eriface {

inline void writeImageFile(const std::string& path, const cv::Mat& img) {
  std::vector<uchar> bytes;
  const size_t dot = path.rfind('.');
  if (dot == std::string::npos || !cv::imencode(path.substr(dot), img, bytes))
    throw StorageError(path + ": cannot encode the picture (give a .png or .jpg name)");
  writeFileAtomically(path, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

}  // namespace eriface

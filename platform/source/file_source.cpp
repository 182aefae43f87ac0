#include <chrono>
#include <filesystem>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <thread>

#include "source/frame_source.hpp"

namespace eriface {

namespace {

// A recorded clip, paced to its own frame rate (or free-running).
class FileSource final : public FrameSource {
 public:
  FileSource(const std::string& path, const SourceOptions& o) : path_(path), freeRun_(o.freeRun) {
    if (!std::filesystem::exists(path)) throw SourceError("file:" + path + ": no such file");
    if (!cap_.open(path)) throw SourceError("file:" + path + ": cannot be opened as a video");
    w_ = static_cast<int>(cap_.get(cv::CAP_PROP_FRAME_WIDTH));
    h_ = static_cast<int>(cap_.get(cv::CAP_PROP_FRAME_HEIGHT));
    fps_ = cap_.get(cv::CAP_PROP_FPS);
    if (!(fps_ > 1 && fps_ < 1000)) fps_ = 24;
    if (w_ <= 0 || h_ <= 0) throw SourceError("file:" + path + ": no video stream");
  }
  int width() const override { return w_; }
  int height() const override { return h_; }
  double fps() const override { return fps_; }
  std::string describe() const override {
    return "file:" + path_ + " (" + std::to_string(w_) + "x" + std::to_string(h_) + ", " +
           std::to_string(static_cast<int>(fps_ + 0.5)) + " fps" + (freeRun_ ? ", free-running" : "") + ")";
  }
  ReadStatus read(GreyFrame& out) override {
    if (!cap_.read(bgr_)) return ReadStatus::End;
    if (bgr_.cols != w_ || bgr_.rows != h_) throw SourceError("file:" + path_ + ": the frame size changed mid-file");
    if (!freeRun_) {
      const int64_t due = start_ + static_cast<int64_t>(static_cast<double>(n_) * 1e9 / fps_);
      if (n_ == 0)
        start_ = monotonicNs();
      else if (due > monotonicNs())
        std::this_thread::sleep_for(std::chrono::nanoseconds(due - monotonicNs()));
    }
    cv::Mat dst(h_, w_, CV_8UC1, out.pixels.data());
    if (bgr_.channels() == 3)
      cv::cvtColor(bgr_, dst, cv::COLOR_BGR2GRAY);
    else
      bgr_.copyTo(dst);
    out.width = w_;
    out.height = h_;
    out.sequence = static_cast<uint64_t>(n_++);
    out.captureNs = monotonicNs();
    out.timeNs = static_cast<int64_t>(static_cast<double>(out.sequence) * 1e9 / fps_);  // the frame's place in the file
    out.truthIndex = -1;
    return ReadStatus::Frame;
  }

 private:
  std::string path_;
  bool freeRun_;
  cv::VideoCapture cap_;
  cv::Mat bgr_;
  int w_ = 0, h_ = 0;
  double fps_ = 24;
  int64_t start_ = 0, n_ = 0;
};

}  // namespace

std::unique_ptr<FrameSource> openFileSource(const std::string& path, const SourceOptions& o) {
  return std::make_unique<FileSource>(path, o);
}

}  // namespace eriface

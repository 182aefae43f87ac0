#include "detect/lbp_detector.hpp"

#include <algorithm>
#include <cmath>

namespace eriface {

namespace {

// OpenCV's cvRound: round half to even (the default FP rounding mode).
int roundEven(double v) { return static_cast<int>(std::lrint(v)); }
int roundEven(float v) { return static_cast<int>(std::lrintf(v)); }

constexpr int kFirstStageRejected = 0;
constexpr int kAccepted = 1;

// The largest |stage sum| a stage can reach: |threshold| plus each weak's larger leaf.
double stageMagnitude(const LbpCascade& c, const LbpCascade::Stage& s) {
  double m = std::abs(static_cast<double>(s.threshold));
  for (int k = 0; k < s.weakCount; ++k) {
    const auto& w = c.weaks[static_cast<size_t>(s.firstWeak + k)];
    m += std::max(std::abs(static_cast<double>(w.left)), std::abs(static_cast<double>(w.right)));
  }
  return m;
}

}  // namespace

void validateCascade(const LbpCascade& c) {
  if (c.windowWidth < 3 || c.windowHeight < 3 || c.windowWidth > 256 || c.windowHeight > 256)
    throw CascadeError("window size " + std::to_string(c.windowWidth) + "x" + std::to_string(c.windowHeight) +
                       " is not a plausible cascade window");
  if (c.stages.empty()) throw CascadeError("the cascade has no stages");
  int expected = 0;
  for (size_t i = 0; i < c.stages.size(); ++i) {
    const auto& s = c.stages[i];
    if (s.firstWeak != expected || s.weakCount <= 0)
      throw CascadeError("stage " + std::to_string(i) + " has no weak classifiers or they are out of order");
    if (!std::isfinite(s.threshold)) throw CascadeError("stage " + std::to_string(i) + " has a non-finite threshold");
    expected += s.weakCount;
  }
  if (static_cast<size_t>(expected) != c.weaks.size())
    throw CascadeError("the stages count " + std::to_string(expected) + " weak classifiers, the cascade has " +
                       std::to_string(c.weaks.size()));
  for (size_t i = 0; i < c.weaks.size(); ++i) {
    const auto& w = c.weaks[i];
    if (w.feature < 0 || static_cast<size_t>(w.feature) >= c.features.size())
      throw CascadeError("weak classifier " + std::to_string(i) + " refers to feature " + std::to_string(w.feature) +
                         " of " + std::to_string(c.features.size()));
    if (!std::isfinite(w.left) || !std::isfinite(w.right))
      throw CascadeError("weak classifier " + std::to_string(i) + " has a non-finite leaf");
  }
  // The detector sums a stage in int32 with at least 8 fractional bits: |threshold| plus the
  // largest leaves must stay below 2^22 (OpenCV's cascades: leaves near 1, sums below 100).
  for (size_t i = 0; i < c.stages.size(); ++i) {
    const double m = stageMagnitude(c, c.stages[i]);
    if (m >= std::ldexp(1.0, 22))
      throw CascadeError("stage " + std::to_string(i) + "'s threshold and leaves are too large (" + std::to_string(m) +
                         "): not a trained cascade");
  }
  for (size_t i = 0; i < c.features.size(); ++i) {
    const auto& r = c.features[i];
    if (r.x < 0 || r.y < 0 || r.width <= 0 || r.height <= 0 || r.x + 3 * r.width > c.windowWidth ||
        r.y + 3 * r.height > c.windowHeight)
      throw CascadeError("feature " + std::to_string(i) + " (" + std::to_string(r.x) + "," + std::to_string(r.y) + " " +
                         std::to_string(r.width) + "x" + std::to_string(r.height) +
                         ") does not fit its 3x3 grid in the window");
  }
}

float iou(const Box& a, const Box& b) {
  const int x0 = std::max(a.x, b.x), y0 = std::max(a.y, b.y);
  const int x1 = std::min(a.x + a.width, b.x + b.width), y1 = std::min(a.y + a.height, b.y + b.height);
  if (x1 <= x0 || y1 <= y0) return 0.f;
  const float inter = static_cast<float>(x1 - x0) * static_cast<float>(y1 - y0);
  const float uni = static_cast<float>(a.width) * a.height + static_cast<float>(b.width) * b.height - inter;
  return inter / uni;
}

LbpDetector::LbpDetector(const LbpCascade& cascade, int frameWidth, int frameHeight, const DetectParams& params)
    : frameW_(frameWidth), frameH_(frameHeight), params_(params) {
  validateCascade(cascade);
  if (frameWidth < cascade.windowWidth || frameHeight < cascade.windowHeight || frameWidth > 4096 || frameHeight > 4096)
    throw CascadeError("frame size " + std::to_string(frameWidth) + "x" + std::to_string(frameHeight) +
                       " does not fit the cascade window or exceeds 4096");
  if (!(params.scaleFactor > 1.0) || params.scaleFactor > 4.0) throw CascadeError("scale factor must be in (1, 4]");
  winW_ = cascade.windowWidth;
  winH_ = cascade.windowHeight;

  // Quantise the leaves: the largest |stage sum| must stay below 2^30.
  double maxStage = 0;
  for (const auto& s : cascade.stages) maxStage = std::max(maxStage, stageMagnitude(cascade, s));
  int shift = 24;
  while (shift > 8 && maxStage * std::ldexp(1.0, shift) >= std::ldexp(1.0, 30)) --shift;
  const double q = std::ldexp(1.0, shift);
  for (const auto& s : cascade.stages) {
    // OpenCV subtracts its THRESHOLD_EPS (1e-5, in float) from every stage threshold.
    const float thr = s.threshold - 1e-5f;
    stages_.push_back({s.firstWeak, s.weakCount, static_cast<int32_t>(std::llround(static_cast<double>(thr) * q))});
  }
  for (const auto& w : cascade.weaks) {
    WeakQ k{};
    k.feature = w.feature;
    for (int i = 0; i < 8; ++i)
      k.subset[static_cast<size_t>(i)] = static_cast<uint32_t>(w.subset[static_cast<size_t>(i)]);
    k.left = static_cast<int32_t>(std::llround(static_cast<double>(w.left) * q));
    k.right = static_cast<int32_t>(std::llround(static_cast<double>(w.right) * q));
    weaks_.push_back(k);
  }

  iStride_ = frameW_ + 1;
  for (const auto& r : cascade.features) {
    std::array<int, 16> o{};
    for (int j = 0; j < 4; ++j)
      for (int i = 0; i < 4; ++i)
        o[static_cast<size_t>(j * 4 + i)] = (r.y + j * r.height) * iStride_ + r.x + i * r.width;
    featureOffsets_.push_back(o);
  }

  // The scale ladder of detectMultiScale: every factor whose window fits the frame, then
  // those within [min, max] object size.
  std::vector<float> all;
  for (double f = 1;; f *= params.scaleFactor) {
    const int ww = roundEven(winW_ * f), wh = roundEven(winH_ * f);
    if (ww > frameW_ || wh > frameH_) break;
    all.push_back(static_cast<float>(f));
  }
  const int maxW = params.maxWidth > 0 ? params.maxWidth : frameW_;
  const int maxH = params.maxHeight > 0 ? params.maxHeight : frameH_;
  for (float f : all) {
    const int ww = roundEven(static_cast<float>(winW_) * f), wh = roundEven(static_cast<float>(winH_) * f);
    if (ww > maxW || wh > maxH) break;
    if (ww < params.minWidth || wh < params.minHeight) continue;
    if (static_cast<int>(scales_.size()) == kMaxScales) break;
    Scale s;
    s.factor = f;
    s.width = roundEven(static_cast<float>(frameW_) / f);
    s.height = roundEven(static_cast<float>(frameH_) / f);
    s.step = f >= 2.f ? 1 : 2;
    s.windowW = ww;
    s.windowH = wh;
    scales_.push_back(s);
  }

  // INTER_LINEAR_EXACT coefficient tables: source position scale*(d+0.5)-0.5 in double,
  // the second tap's weight rounded to 1/256; outside [0, n-1) the edge pixel repeats.
  auto table = [](int srcN, int dstN, std::vector<int32_t>& idx, std::vector<int16_t>& wt) {
    const double inv = static_cast<double>(dstN) / srcN;
    const double scale = 1.0 / inv;
    for (int d = 0; d < dstN; ++d) {
      const double pos = scale * (static_cast<double>(d) + 0.5);  // -ffp-contract=off keeps these two roundings
      const double fval = pos - 0.5;
      const int iv = static_cast<int>(std::floor(fval));
      if (iv >= 0 && srcN > 1) {
        if (iv < srcN - 1) {
          idx.push_back(iv);
          wt.push_back(static_cast<int16_t>(roundEven((fval - iv) * 256.0)));
        } else {
          idx.push_back(srcN - 1);
          wt.push_back(-1);
        }
      } else {
        idx.push_back(0);
        wt.push_back(-1);
      }
    }
  };
  for (auto& s : scales_) {
    s.xTab = static_cast<int>(xIndex_.size());
    s.yTab = static_cast<int>(yIndex_.size());
    table(frameW_, s.width, xIndex_, xWeight_);
    table(frameH_, s.height, yIndex_, yWeight_);
  }
  rowA_.resize(static_cast<size_t>(frameW_));
  rowB_.resize(static_cast<size_t>(frameW_));
  scaled_.resize(static_cast<size_t>(frameW_) * static_cast<size_t>(frameH_));
  integral_.resize(static_cast<size_t>(iStride_) * static_cast<size_t>(frameH_ + 1));
  candidates_.resize(kMaxCandidates);
  parent_.resize(kMaxCandidates);
  label_.resize(kMaxCandidates);
  counts_.resize(kMaxCandidates);
  sums_.resize(static_cast<size_t>(kMaxCandidates) * 4);
  means_.resize(kMaxCandidates);
}

// Scaled pixels [x0,x1) x [y0,y1) of scale s into scaled_ (origin at x0,y0, stride frameW_).
void LbpDetector::resizeRegion(const GreyView& f, const Scale& s, int x0, int y0, int x1, int y1) {
  const int w = x1 - x0;
  uint8_t* out = scaled_.data();
  if (s.width == frameW_ && s.height == frameH_) {  // factor 1: a copy
    for (int y = y0; y < y1; ++y)
      std::copy_n(f.data + static_cast<ptrdiff_t>(y) * f.stride + x0, w,
                  out + static_cast<ptrdiff_t>(y - y0) * frameW_);
    return;
  }
  if (frameW_ == 2 * s.width && frameH_ == 2 * s.height) {  // OpenCV takes its 2x2 area path here
    for (int y = y0; y < y1; ++y) {
      const uint8_t* r0 = f.data + static_cast<ptrdiff_t>(2 * y) * f.stride;
      const uint8_t* r1 = r0 + f.stride;
      uint8_t* o = out + static_cast<ptrdiff_t>(y - y0) * frameW_;
      for (int x = x0; x < x1; ++x)
        o[x - x0] = static_cast<uint8_t>((r0[2 * x] + r0[2 * x + 1] + r1[2 * x] + r1[2 * x + 1] + 2) >> 2);
    }
    return;
  }
  const int32_t* xi = xIndex_.data() + s.xTab;
  const int16_t* xw = xWeight_.data() + s.xTab;
  const int32_t* yi = yIndex_.data() + s.yTab;
  const int16_t* yw = yWeight_.data() + s.yTab;
  auto hline = [&](int srcRow, uint16_t* dst) {
    const uint8_t* p = f.data + static_cast<ptrdiff_t>(srcRow) * f.stride;
    for (int x = x0; x < x1; ++x) {
      const int i = xi[x], c1 = xw[x];
      dst[x - x0] =
          c1 < 0 ? static_cast<uint16_t>(p[i] << 8) : static_cast<uint16_t>((256 - c1) * p[i] + c1 * p[i + 1]);
    }
  };
  for (int y = y0; y < y1; ++y) {
    uint8_t* o = out + static_cast<ptrdiff_t>(y - y0) * frameW_;
    const int c1 = yw[y];
    if (c1 < 0) {  // border row: the edge row, rounded from Q8
      hline(yi[y], rowA_.data());
      for (int x = 0; x < w; ++x)
        o[x] = static_cast<uint8_t>(std::min(255, (rowA_[static_cast<size_t>(x)] + 128) >> 8));
      continue;
    }
    hline(yi[y], rowA_.data());
    hline(yi[y] + 1, rowB_.data());
    const uint32_t c0 = static_cast<uint32_t>(256 - c1);
    for (int x = 0; x < w; ++x) {
      const uint32_t v = rowA_[static_cast<size_t>(x)] * c0 + rowB_[static_cast<size_t>(x)] * static_cast<uint32_t>(c1);
      o[x] = static_cast<uint8_t>(std::min<uint32_t>(255u, (v + 32768u) >> 16));
    }
  }
}

void LbpDetector::integralRegion(int w, int h) {
  // Unsigned, so that it wraps (defined) past 2^32 on a large bright frame (4096 x 4096 x
  // 255 is 4.3e9): a cell's sum, a difference of four of them, is still exact modulo 2^32,
  // and a cell holds at most 85 x 85 x 255 < 2^31.
  uint32_t* I = integral_.data();
  std::fill_n(I, w + 1, 0u);
  for (int y = 0; y < h; ++y) {
    const uint8_t* row = scaled_.data() + static_cast<ptrdiff_t>(y) * frameW_;
    uint32_t* above = I + static_cast<ptrdiff_t>(y) * iStride_;
    uint32_t* cur = above + iStride_;
    cur[0] = 0;
    uint32_t acc = 0;
    for (int x = 0; x < w; ++x) {
      acc += row[x];
      cur[x + 1] = above[x + 1] + acc;
    }
  }
}

// 1: accepted; 0: rejected by the first stage; -k: rejected by stage k (OpenCV's codes).
int LbpDetector::evaluate(const uint32_t* p) const {
  const WeakQ* weak = weaks_.data();
  for (size_t si = 0; si < stages_.size(); ++si) {
    const StageQ& st = stages_[si];
    int32_t sum = 0;
    for (int k = 0; k < st.count; ++k, ++weak) {
      const int* o = featureOffsets_[static_cast<size_t>(weak->feature)].data();
      auto cell = [&](int a) { return static_cast<int32_t>(p[o[a]] - p[o[a + 1]] - p[o[a + 4]] + p[o[a + 5]]); };
      const int32_t c = cell(5);
      const int code = (cell(0) >= c ? 128 : 0) | (cell(1) >= c ? 64 : 0) | (cell(2) >= c ? 32 : 0) |
                       (cell(6) >= c ? 16 : 0) | (cell(10) >= c ? 8 : 0) | (cell(9) >= c ? 4 : 0) |
                       (cell(8) >= c ? 2 : 0) | (cell(4) >= c ? 1 : 0);
      sum += (weak->subset[static_cast<size_t>(code >> 5)] >> (code & 31)) & 1u ? weak->left : weak->right;
    }
    if (sum < st.threshold) return -static_cast<int>(si);
  }
  return kAccepted;
}

// Windows of scale s with top-left in scaled [x0, x1 - win] x [y0, y1 - win].
void LbpDetector::scanScale(const GreyView& f, const Scale& s, int x0, int y0, int x1, int y1) {
  if (x1 - x0 < winW_ || y1 - y0 < winH_) return;
  resizeRegion(f, s, x0, y0, x1, y1);
  integralRegion(x1 - x0, y1 - y0);
  const int step = s.step;
  // Windows on the global step grid, as a full-frame scan places them.
  const int ys = (y0 + step - 1) / step * step, xs = (x0 + step - 1) / step * step;
  for (int y = ys; y + winH_ <= y1; y += step) {
    const uint32_t* rowp = integral_.data() + static_cast<ptrdiff_t>(y - y0) * iStride_ - x0;
    for (int x = xs; x + winW_ <= x1; x += step) {
      ++windows_;
      const int r = evaluate(rowp + x);
      if (r == kAccepted) {
        if (candidateCount_ < kMaxCandidates)
          candidates_[static_cast<size_t>(candidateCount_++)] = {roundEven(static_cast<float>(x) * s.factor),
                                                                 roundEven(static_cast<float>(y) * s.factor), s.windowW,
                                                                 s.windowH};
        else
          overflow_ = true;
      }
      if (r == kFirstStageRejected) x += step;
    }
  }
}

std::span<const Detection> LbpDetector::detect(const GreyView& frame) {
  if (frame.width != frameW_ || frame.height != frameH_ || frame.data == nullptr)
    throw CascadeError("frame size " + std::to_string(frame.width) + "x" + std::to_string(frame.height) +
                       " differs from the detector's " + std::to_string(frameW_) + "x" + std::to_string(frameH_));
  candidateCount_ = 0;
  overflow_ = false;
  windows_ = 0;
  for (const auto& s : scales_) scanScale(frame, s, 0, 0, s.width, s.height);
  return group(params_.minNeighbors);
}

std::span<const Detection> LbpDetector::detectIn(const GreyView& frame, const Box& roi, int minNeighbors, int minSide,
                                                 int maxSide) {
  if (frame.width != frameW_ || frame.height != frameH_ || frame.data == nullptr)
    throw CascadeError("frame size differs from the detector's");
  candidateCount_ = 0;
  overflow_ = false;
  windows_ = 0;
  for (const auto& s : scales_) {
    if (s.windowW < minSide || s.windowW > maxSide) continue;
    const float f = s.factor;
    const int x0 = std::clamp(static_cast<int>(std::ceil(static_cast<float>(roi.x) / f)), 0, s.width);
    const int y0 = std::clamp(static_cast<int>(std::ceil(static_cast<float>(roi.y) / f)), 0, s.height);
    const int x1 = std::clamp(static_cast<int>(std::floor(static_cast<float>(roi.x + roi.width) / f)), 0, s.width);
    const int y1 = std::clamp(static_cast<int>(std::floor(static_cast<float>(roi.y + roi.height) / f)), 0, s.height);
    scanScale(frame, s, x0, y0, x1, y1);
  }
  return group(minNeighbors);
}

// groupRectangles(eps = 0.2): connected components of "similar" boxes, their mean, then
// groups with more than minNeighbors members that are not nested in a stronger group.
// detectMultiScale clips what it returns to the frame (clipObjects); so do we.
Box clipToFrame(const Box& b, int w, int h) {
  const int x0 = std::max(b.x, 0), y0 = std::max(b.y, 0);
  const int x1 = std::min(b.x + b.width, w), y1 = std::min(b.y + b.height, h);
  return {x0, y0, std::max(0, x1 - x0), std::max(0, y1 - y0)};
}

std::span<const Detection> LbpDetector::group(int minNeighbors) {
  detectionCount_ = 0;
  const int n = candidateCount_;
  const int thr = minNeighbors;
  if (thr <= 0) {
    for (int i = 0; i < n && detectionCount_ < kMaxDetections; ++i)
      detections_[static_cast<size_t>(detectionCount_++)] = {
          clipToFrame(candidates_[static_cast<size_t>(i)], frameW_, frameH_), 1};
    return {detections_.data(), static_cast<size_t>(detectionCount_)};
  }
  constexpr double eps = 0.2;
  auto similar = [&](const Box& a, const Box& b) {
    const double delta = eps * (std::min(a.width, b.width) + std::min(a.height, b.height)) * 0.5;
    return std::abs(a.x - b.x) <= delta && std::abs(a.y - b.y) <= delta &&
           std::abs(a.x + a.width - b.x - b.width) <= delta && std::abs(a.y + a.height - b.y - b.height) <= delta;
  };
  auto find = [&](int i) {
    while (parent_[static_cast<size_t>(i)] != i) {
      parent_[static_cast<size_t>(i)] = parent_[static_cast<size_t>(parent_[static_cast<size_t>(i)])];
      i = parent_[static_cast<size_t>(i)];
    }
    return i;
  };
  for (int i = 0; i < n; ++i) parent_[static_cast<size_t>(i)] = i;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < i; ++j)
      if (similar(candidates_[static_cast<size_t>(i)], candidates_[static_cast<size_t>(j)])) {
        const int a = find(i), b = find(j);
        if (a != b) parent_[static_cast<size_t>(std::max(a, b))] = std::min(a, b);
      }
  int classes = 0;
  for (int i = 0; i < n; ++i) {
    const int r = find(i);
    if (r == i) label_[static_cast<size_t>(i)] = classes++;
  }
  std::fill_n(counts_.begin(), classes, 0);
  std::fill_n(sums_.begin(), classes * 4, 0);
  for (int i = 0; i < n; ++i) {
    const int c = label_[static_cast<size_t>(find(i))];
    const Box& b = candidates_[static_cast<size_t>(i)];
    int64_t* s = &sums_[static_cast<size_t>(c) * 4];
    s[0] += b.x;
    s[1] += b.y;
    s[2] += b.width;
    s[3] += b.height;
    ++counts_[static_cast<size_t>(c)];
  }
  for (int c = 0; c < classes; ++c) {
    const float inv = 1.f / static_cast<float>(counts_[static_cast<size_t>(c)]);
    const int64_t* s = &sums_[static_cast<size_t>(c) * 4];
    means_[static_cast<size_t>(c)] = {
        roundEven(static_cast<float>(s[0]) * inv), roundEven(static_cast<float>(s[1]) * inv),
        roundEven(static_cast<float>(s[2]) * inv), roundEven(static_cast<float>(s[3]) * inv)};
  }
  for (int i = 0; i < classes; ++i) {
    const Box r1 = means_[static_cast<size_t>(i)];
    const int n1 = counts_[static_cast<size_t>(i)];
    if (n1 <= thr) continue;
    bool nested = false;
    for (int j = 0; j < classes && !nested; ++j) {
      const int n2 = counts_[static_cast<size_t>(j)];
      if (j == i || n2 <= thr) continue;
      const Box r2 = means_[static_cast<size_t>(j)];
      const int dx = roundEven(static_cast<double>(r2.width) * eps),
                dy = roundEven(static_cast<double>(r2.height) * eps);
      nested = r1.x >= r2.x - dx && r1.y >= r2.y - dy && r1.x + r1.width <= r2.x + r2.width + dx &&
               r1.y + r1.height <= r2.y + r2.height + dy && (n2 > std::max(3, n1) || n1 < 3);
    }
    const Box clipped = clipToFrame(r1, frameW_, frameH_);
    if (!nested && clipped.width > 0 && clipped.height > 0 && detectionCount_ < kMaxDetections)
      detections_[static_cast<size_t>(detectionCount_++)] = {clipped, n1};
  }
  return {detections_.data(), static_cast<size_t>(detectionCount_)};
}

}  // namespace eriface

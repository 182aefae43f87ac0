#include "detect/face_tracker.hpp"

#include <algorithm>
#include <cmath>

namespace eriface {

const char* faceStateName(FaceState s) {
  switch (s) {
    case FaceState::Searching:
      return "searching";
    case FaceState::Tracking:
      return "tracking";
    case FaceState::Lost:
      return "lost";
  }
  return "?";
}

const char* faceProblemName(FaceProblem p) {
  switch (p) {
    case FaceProblem::None:
      return "none";
    case FaceProblem::NoFace:
      return "no face";
    case FaceProblem::TooDark:
      return "too dark";
    case FaceProblem::TooBright:
      return "too bright";
    case FaceProblem::AtEdge:
      return "face at the edge of the picture";
  }
  return "?";
}

FaceTracker::FaceTracker(const LbpCascade& cascade, int frameWidth, int frameHeight, const TrackerParams& p,
                         const DetectParams& d)
    : p_(p), detector_(cascade, frameWidth, frameHeight, d) {}

void FaceTracker::reset() {
  obs_ = {};
  haveLast_ = false;
  misses_ = 0;
  sinceFull_ = 0;
  scoreAvg_[0] = scoreAvg_[1] = 0;
}

// The face to follow: near the last one when tracking, else the largest and most central.
int FaceTracker::pick(std::span<const Detection> dets, bool nearLast) const {
  int best = -1;
  float bestScore = -1e30f;
  const float cx = 0.5f * static_cast<float>(detector_.frameWidth()),
              cy = 0.5f * static_cast<float>(detector_.frameHeight());
  const float diag = std::hypot(cx, cy);
  for (size_t i = 0; i < dets.size(); ++i) {
    const Box& b = dets[i].box;
    float score;
    if (nearLast) {
      score = iou(b, lastBox_);
    } else {
      const float bx = static_cast<float>(b.x) + 0.5f * static_cast<float>(b.width);
      const float by = static_cast<float>(b.y) + 0.5f * static_cast<float>(b.height);
      score = static_cast<float>(b.width) * (1.f - 0.5f * std::hypot(bx - cx, by - cy) / diag);
    }
    if (score > bestScore) bestScore = score, best = static_cast<int>(i);
  }
  return best;
}

// Frame level from a sparse grid (enough to tell a covered lens from a lamp).
float FaceTracker::frameLevel(const GreyView& frame) {
  long sum = 0;
  int cnt = 0;
  for (int y = 2; y < frame.height; y += 8)
    for (int x = 2; x < frame.width; x += 8) sum += frame.data[static_cast<ptrdiff_t>(y) * frame.stride + x], ++cnt;
  return cnt ? static_cast<float>(sum) / static_cast<float>(cnt) : 0.f;
}

void FaceTracker::judge(const GreyView& frame, const Box& box, FaceObservation& o) const {
  const float W = static_cast<float>(detector_.frameWidth()), H = static_cast<float>(detector_.frameHeight());
  const float mx = p_.edgeMargin * W, my = p_.edgeMargin * H;
  const bool atEdge = static_cast<float>(box.x) < mx || static_cast<float>(box.y) < my ||
                      static_cast<float>(box.x + box.width) > W - mx || static_cast<float>(box.y + box.height) > H - my;
  // A face found in a nearly black or washed-out picture still has no usable shading.
  long fs = 0;
  int fc = 0;
  const int step = std::max(2, box.width / 16);
  for (int y = std::max(box.y, 0); y < std::min(box.y + box.height, frame.height); y += step)
    for (int x = std::max(box.x, 0); x < std::min(box.x + box.width, frame.width); x += step)
      fs += frame.data[static_cast<ptrdiff_t>(y) * frame.stride + x], ++fc;
  o.faceLevel = fc ? static_cast<float>(fs) / static_cast<float>(fc) : 0.f;
  o.problem = o.faceLevel < p_.darkLevel     ? FaceProblem::TooDark
              : o.faceLevel > p_.brightLevel ? FaceProblem::TooBright
              : atEdge                       ? FaceProblem::AtEdge
                                             : FaceProblem::None;
  o.fresh = o.problem == FaceProblem::None;
}

const FaceObservation& FaceTracker::updateAt(const GreyView& frame, const Box& box) {
  FaceObservation o;
  o.frame = frame_++;
  o.frameLevel = frameLevel(frame);
  o.facesInFrame = std::max(obs_.facesInFrame, 1);
  return observe(frame, box, obs_.neighbors, o);
}

const FaceObservation& FaceTracker::update(const GreyView& frame) {
  FaceObservation o;
  o.frame = frame_++;
  o.frameLevel = frameLevel(frame);

  std::span<const Detection> dets;
  int chosen = -1;
  const bool tracking = haveLast_ && misses_ < p_.lostAfter;
  if (tracking && sinceFull_ + 1 < static_cast<uint32_t>(p_.fullSearchEvery)) {
    const int m = static_cast<int>(p_.searchMargin * static_cast<float>(lastBox_.width));
    const Box roi{lastBox_.x - m, lastBox_.y - m, lastBox_.width + 2 * m, lastBox_.height + 2 * m};
    dets = detector_.detectIn(frame, roi, p_.trackMinNeighbors,
                              static_cast<int>(static_cast<float>(lastBox_.width) / p_.scaleRange),
                              static_cast<int>(std::ceil(static_cast<float>(lastBox_.width) * p_.scaleRange)));
    chosen = pick(dets, true);
    ++sinceFull_;
  }
  if (chosen < 0) {  // not tracking, time for a full search, or the face left the window
    dets = detector_.detect(frame);
    o.fullSearch = true;
    sinceFull_ = 0;
    chosen = pick(dets, false);
  }
  o.facesInFrame = static_cast<int>(dets.size());

  if (chosen < 0) {
    ++misses_;
    o.state = haveLast_ && misses_ < p_.lostAfter ? FaceState::Lost : FaceState::Searching;
    o.problem = o.frameLevel < p_.darkLevel     ? FaceProblem::TooDark
                : o.frameLevel > p_.brightLevel ? FaceProblem::TooBright
                                                : FaceProblem::NoFace;
    if (o.state == FaceState::Searching) haveLast_ = false;
    o.box = lastBox_;
    o.eyes = lastEyes_;
    obs_ = o;
    return obs_;
  }

  const Detection& d = dets[static_cast<size_t>(chosen)];
  return observe(frame, d.box, d.neighbors, o);
}

// The face is at `box`: its eyes (measured, or carried along with the box), its light and
// edge checks; the next frame's search starts from it.
const FaceObservation& FaceTracker::observe(const GreyView& frame, const Box& box, int neighbors, FaceObservation& o) {
  const Detection d{box, neighbors};
  const Box prev = lastBox_;
  const bool hadPrev = haveLast_;
  o.box = d.box;
  o.neighbors = d.neighbors;
  o.state = FaceState::Tracking;
  misses_ = 0;

  const EyeEstimate e = eyes_.locate(frame, d.box);
  const float side = static_cast<float>(d.box.width);
  const float dx = e.eyes.leftX - e.eyes.rightX, dy = e.eyes.leftY - e.eyes.rightY;
  const float dist = std::hypot(dx, dy) / side;
  const bool shapeOk = dist > 0.45f && dist < 0.85f && std::abs(dy) < 0.5f * std::abs(dx) && dx > 0;
  // A closed or occluded eye scores far below its running average.
  const bool scoreOk = scoreAvg_[0] <= 0 || (e.leftScore > 0.6f * scoreAvg_[0] && e.rightScore > 0.6f * scoreAvg_[1]);
  // While tracking, an eye that jumps against the box's motion is a brow or a lid line.
  bool steady = true;
  if (hadPrev && obs_.state == FaceState::Tracking) {
    const float k = side / static_cast<float>(std::max(prev.width, 1));
    auto jump = [&](float x, float y, float px, float py) {
      const float ex = static_cast<float>(d.box.x) + (px - static_cast<float>(prev.x)) * k;
      const float ey = static_cast<float>(d.box.y) + (py - static_cast<float>(prev.y)) * k;
      return std::hypot(x - ex, y - ey) / side;
    };
    steady = jump(e.eyes.leftX, e.eyes.leftY, lastEyes_.leftX, lastEyes_.leftY) < p_.maxEyeJump &&
             jump(e.eyes.rightX, e.eyes.rightY, lastEyes_.rightX, lastEyes_.rightY) < p_.maxEyeJump;
    if (!steady && ++unsteady_ > 3) steady = true, unsteady_ = 0;  // the face really moved: follow it
  }
  if (steady) unsteady_ = 0;
  if (shapeOk && scoreOk && steady) {
    o.eyes = e.eyes;
    o.eyesMeasured = true;
    const float a = scoreAvg_[0] <= 0 ? 1.f : 0.1f;
    scoreAvg_[0] += a * (e.leftScore - scoreAvg_[0]);
    scoreAvg_[1] += a * (e.rightScore - scoreAvg_[1]);
  } else if (hadPrev) {
    // Carry the last eyes along with the box (its shift and scale).
    const float k = side / static_cast<float>(std::max(prev.width, 1));
    auto mv = [&](float x, float y, float& ox, float& oy) {
      ox = static_cast<float>(d.box.x) + (x - static_cast<float>(prev.x)) * k;
      oy = static_cast<float>(d.box.y) + (y - static_cast<float>(prev.y)) * k;
    };
    mv(lastEyes_.leftX, lastEyes_.leftY, o.eyes.leftX, o.eyes.leftY);
    mv(lastEyes_.rightX, lastEyes_.rightY, o.eyes.rightX, o.eyes.rightY);
  } else {
    const EyeLayout l;
    o.eyes = {static_cast<float>(d.box.x) + l.leftX * side, static_cast<float>(d.box.y) + l.y * side,
              static_cast<float>(d.box.x) + l.rightX * side, static_cast<float>(d.box.y) + l.y * side};
  }
  judge(frame, d.box, o);
  lastBox_ = d.box;
  lastEyes_ = o.eyes;
  haveLast_ = true;
  obs_ = o;
  return obs_;
}

}  // namespace eriface

// Finding and following one face: full LBP search when there is no face (and every K
// frames), a search near the last face at nearby scales otherwise; eye centres in the
// box; a state the pipeline and its statistics read. Fixed memory, no allocation per frame.
#pragma once

#include <cstdint>

#include "detect/eyes.hpp"
#include "detect/lbp_detector.hpp"

namespace eriface {

enum class FaceState : uint8_t {
  Searching,  // no face for a while: full search every frame
  Tracking,   // a face was measured in this frame
  Lost,       // the face was missed in the last few frames; still looking near it
};
const char* faceStateName(FaceState s);

enum class FaceProblem : uint8_t { None, NoFace, TooDark, TooBright, AtEdge };
const char* faceProblemName(FaceProblem p);

struct FaceObservation {
  FaceState state = FaceState::Searching;
  FaceProblem problem = FaceProblem::NoFace;
  bool fresh = false;         // this frame measured a usable face: FAPs from it are fresh
  bool fullSearch = false;    // this frame ran the full-frame search
  bool eyesMeasured = false;  // false: the eyes were carried over (e.g. a blink)
  Box box;
  EyePair eyes;
  int neighbors = 0;     // the cascade's confidence (windows in the group)
  int facesInFrame = 0;  // when several: the largest, most central one wins
  float frameLevel = 0;  // mean grey level of the frame
  float faceLevel = 0;   // mean grey level of the face box
  uint32_t frame = 0;
};

struct TrackerParams {
  int fullSearchEvery = 24;                 // frames between full searches while tracking
  int lostAfter = 12;                       // missed frames before Lost becomes Searching
  float searchMargin = 0.45f;               // the tracking window: the last box grown by this on each side
  float scaleRange = 1.3f;                  // tracking scales: last side / range .. last side * range
  float darkLevel = 30, brightLevel = 215;  // frame or face mean outside these: too dark / bright
  float edgeMargin = 0.02f;
  int trackMinNeighbors = 1;  // near the last face, one window group is evidence enough
  float maxEyeJump = 0.06f;   // eye motion against the box, fraction of the side, per frame   // a box closer than this
                              // (fraction of the frame) to an edge is "at edge"
};

class FaceTracker {
 public:
  FaceTracker(const LbpCascade& cascade, int frameWidth, int frameHeight, const TrackerParams& p = {},
              const DetectParams& d = {});
  const FaceObservation& update(const GreyView& frame);
  // A frame where the face's box is known by other means (the aligner's registration to
  // the neutral face): no cascade, the rest as update() does it (the eyes, the light and
  // edge checks, the next search's start). The full-search schedule counts update() only.
  const FaceObservation& updateAt(const GreyView& frame, const Box& box);
  const FaceObservation& last() const { return obs_; }
  void reset();
  const LbpDetector& detector() const { return detector_; }

 private:
  int pick(std::span<const Detection> dets, bool nearLast) const;
  static float frameLevel(const GreyView& frame);
  const FaceObservation& observe(const GreyView& frame, const Box& box, int neighbors, FaceObservation& o);
  // The light and edge checks of a face at `box`; sets o.faceLevel, o.problem, o.fresh.
  void judge(const GreyView& frame, const Box& box, FaceObservation& o) const;

  TrackerParams p_;
  LbpDetector detector_;
  EyeLocator eyes_;
  FaceObservation obs_;
  Box lastBox_{};
  EyePair lastEyes_{};
  bool haveLast_ = false;
  int misses_ = 0;
  int unsteady_ = 0;
  uint32_t sinceFull_ = 0;
  float scoreAvg_[2] = {0, 0};
  uint32_t frame_ = 0;
};

}  // namespace eriface

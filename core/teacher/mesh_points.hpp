// The 478 points of MediaPipe's Face Mesh V2 and the ones the labels use. "Image-left" is
// the face's own right side in an unmirrored camera image (MPEG-4 names sides from the face).
#pragma once

#include <array>

namespace eriface {

struct Pt2 {
  float x = 0, y = 0;
};

constexpr int kMeshPoints = 478;      // 468 face points, then 5 + 5 iris points
constexpr int kMeshFacePoints = 468;  // the points MediaPipe's ROI rule boxes
using MeshLandmarks = std::array<Pt2, kMeshPoints>;

namespace mesh {
// Eyes: outer and inner corners, the lids' centres, the iris centres.
constexpr int kRightEyeOuter = 33, kRightEyeInner = 133;  // image-left eye (the face's right)
constexpr int kLeftEyeOuter = 263, kLeftEyeInner = 362;   // image-right eye (the face's left)
constexpr int kRightUpperLid = 159, kRightLowerLid = 145;
constexpr int kLeftUpperLid = 386, kLeftLowerLid = 374;
constexpr int kRightIris = 468, kLeftIris = 473;
// Brows (upper and lower contour): inner, middle, outer.
constexpr int kRightBrowInner[2] = {107, 55}, kRightBrowMid[2] = {105, 52}, kRightBrowOuter[2] = {70, 46};
constexpr int kLeftBrowInner[2] = {336, 285}, kLeftBrowMid[2] = {334, 282}, kLeftBrowOuter[2] = {300, 276};
// Mouth: inner lip centres, inner and outer corners; the chin; the bottom of the nose.
constexpr int kInnerUpperLip = 13, kInnerLowerLip = 14;
constexpr int kOuterUpperLip = 0, kOuterLowerLip = 17;
constexpr int kRightInnerCorner = 78, kLeftInnerCorner = 308;
constexpr int kRightOuterCorner = 61, kLeftOuterCorner = 291;
constexpr int kChin = 152;
constexpr int kNoseBottom = 2;
// Cheeks, below the eyes.
constexpr int kRightCheek = 50, kLeftCheek = 280;
// Points that do not move with the expression (eye corners, the nose's bridge and tip, the
// forehead's middle, the temples): head motion is the similarity that maps them onto the
// neutral face's.
constexpr std::array<int, 14> kRigid = {33, 133, 362, 263, 168, 6, 197, 195, 5, 4, 151, 9, 234, 454};
}  // namespace mesh

}  // namespace eriface

// The steps buildAvatar() takes, one seam each: the analytic face (landmarks and the skin's
// depth at any point of the front), the head's latitude/longitude grid with the eye and mouth
// slits, the other parts (eyeballs, teeth, mouth cavity, tongue, ears, neck, shoulders), the
// feature points, and the FaceDefTables. Internal to core/face: only avatar*.cpp include it.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "face/avatar.hpp"

namespace eriface::avatar_build {

constexpr float kPi = 3.14159265358979f;

inline float smoothstep(float e0, float e1, float x) {
  float t = std::clamp((x - e0) / (e1 - e0), 0.0f, 1.0f);
  return t * t * (3 - 2 * t);
}
inline float gauss(float dx, float sx, float dy, float sy) {
  return std::exp(-0.5f * ((dx * dx) / (sx * sx) + (dy * dy) / (sy * sy)));
}
// Smooth maximum (polynomial, width k).
inline float smax(float a, float b, float k) {
  float h = std::clamp(0.5f + 0.5f * (a - b) / k, 0.0f, 1.0f);
  return b + (a - b) * h + k * h * (1 - h);
}
inline Rgba8 toRgba(Rgb c, float spec) {
  auto q = [](float v) { return static_cast<uint8_t>(std::lround(std::clamp(v, 0.0f, 1.0f) * 255)); };
  return {q(c.r), q(c.g), q(c.b), q(spec)};
}
inline Rgb mix(Rgb a, Rgb b, float t) { return {a.r + (b.r - a.r) * t, a.g + (b.g - a.g) * t, a.b + (b.b - a.b) * t}; }
inline Rgb scale(Rgb a, float s) { return {a.r * s, a.g * s, a.b * s}; }
// Deterministic hash noise in [-1, 1] (the skin texture must not depend on the platform).
float hashNoise(uint32_t seed, uint32_t i);

// Which side of a slit a head vertex is on (the slit rows have an upper and a lower copy).
enum class Side : int8_t { Shared = 0, Upper = 1, Lower = -1 };

// The analytic face, y up, x toward the face's left: its landmarks from the parameters and
// the skin's depth at a front point. The eye corners are where the head grid's slit columns
// fall, so HeadGrid::build sets them.
struct FaceShape {
  explicit FaceShape(const AvatarParams& params);
  const AvatarParams& p;
  float eyeY = 0, slitY = 0, noseBottomY = 0, mouthY = 0, chinY = 0;
  float hu0 = 0, hl0 = 0;  // neutral upper / lower lid opening at the pupil column
  float eyeCz = 0, eyeR = 1.2f;
  std::array<Vec3, 2> eyeCentre{};           // [0] = left (+x)
  std::array<float, 2> eyeInX{}, eyeOutX{};  // actual corner x per eye

  float widthScale(float y) const { return 1.0f - (1.0f - p.jawWidth) * smoothstep(-1.0f, -9.0f, y); }
  // Unit-sphere depth of a front point (x, y), before the front is flattened.
  float unitDz(float x, float y) const;
  float frontWeight(float dz) const { return smoothstep(0.25f, 0.7f, dz); }
  // Lip opening profile across the mouth, 1 at the middle, 0 at and beyond the corners.
  float lipProfile(float x) const;
  // Sum of the feature offsets along +z at (x, y) (without the eye hug).
  float featureZ(float x, float y) const;
  float eyeHugZ(float x, float y, int eye) const;
  // The skin surface depth of a front point, including the lids hugging the eyeballs.
  float surfaceZ(float x, float y) const;
  // Neutral lid heights above (upper) or below (lower) the slit at x for eye e.
  float lidOpening(float x, int e, bool upper) const;
  // Hair covers the skull above a hairline that runs from the forehead over the temples
  // (above the ears) down to the nape; `theta` is the azimuth around the head (0 = front).
  float hairMask(float theta, float y, float soft = 0.6f) const;
};

// The head: a (latitude, longitude) grid whose eye and mouth rows are split into an upper
// and a lower copy, and what each head vertex is (which side of the slits, which eye).
struct HeadGrid {
  int rows = 0, cols = 0, eyeRow = 0, mouthRow = 0;
  std::vector<int> grid;                 // (rows+1) * cols, index of the upper / only copy
  std::vector<int> lowerCopy;            // (rows+1) * cols, lower copy on slit rows, else -1
  std::vector<float> baseZ0;             // per head vertex: the base ellipsoid dz (for front weight)
  std::vector<Side> mouthSide, eyeSide;  // per vertex
  std::vector<int8_t> eyeOf;             // per vertex: 0 left eye region, 1 right, -1 none
  float mouthCornerX = 0;                // actual |x| of the slit corners
  uint32_t first = 0;                    // the head's first vertex in the mesh
  int headEnd = 0;                       // one past its last

  int gid(int r, int c) const { return grid[static_cast<size_t>(r * cols + c)]; }
  int lid(int r, int c) const {
    int l = lowerCopy[static_cast<size_t>(r * cols + c)];
    return l >= 0 ? l : gid(r, c);
  }
  // Adds the head to av's mesh (and sets the shape's eye corners).
  void build(FaceShape& shape, Avatar& av);
  // Skin, lips, brows, lash lines and hair on the head's vertices.
  void colour(const FaceShape& shape, Avatar& av) const;

 private:
  std::vector<float> rowAngles(const FaceShape& shape);
  std::vector<float> colAngles(const FaceShape& shape);
};

// What the other parts leave for the feature points and the tables.
struct InnerParts {
  float pupilAngle = 0, irisAngle = 0;  // on the eyeball, from its front pole
  float teethFrontZ = 0;
  uint32_t lowerTeethFirst = 0, lowerTeethCount = 0;
};
// Eyeballs, teeth, mouth cavity, tongue, ears, neck and shoulders.
InnerParts buildParts(const FaceShape& shape, Avatar& av);

// Every feature point on its vertex (or, for 7.1 and 11.4, at its point).
void placeFdps(const FaceShape& shape, const HeadGrid& head, const InnerParts& parts, Avatar& av);
// A feature point's neutral position.
Vec3 fdpAt(const Avatar& av, int group, int index);

// The FaceDefTables of every FAP.
void buildTables(const FaceShape& shape, const HeadGrid& head, const InnerParts& parts, Avatar& av);

}  // namespace eriface::avatar_build

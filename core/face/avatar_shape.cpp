// The analytic face: landmarks from the parameters, the skin's depth over the front (the
// base ellipsoid, the sockets, brow ridge, cheekbones, nose, lips and chin), the eyelids'
// neutral opening and the hairline.
#include "face/avatar_build.hpp"

namespace eriface::avatar_build {

float hashNoise(uint32_t seed, uint32_t i) {
  uint32_t h = seed * 0x9E3779B1u ^ (i + 0x7F4A7C15u) * 0x85EBCA77u;
  h ^= h >> 15;
  h *= 0x2C1B3C6Du;
  h ^= h >> 12;
  h *= 0x297A2D39u;
  h ^= h >> 15;
  return static_cast<float>(h & 0xFFFFFF) / static_cast<float>(0xFFFFFF) * 2.0f - 1.0f;
}

FaceShape::FaceShape(const AvatarParams& params) : p(params) {
  eyeY = 0;
  noseBottomY = eyeY - p.eyeNose;
  mouthY = noseBottomY - p.mouthNose;
  chinY = mouthY - p.chinLength;
  hu0 = 0.6f * p.irisDiameter;
  hl0 = 0.4f * p.irisDiameter;
  slitY = eyeY - 0.5f * (hu0 - hl0);
  eyeR = 1.2f * (p.irisDiameter / 1.15f);
  const float ex = 0.5f * p.eyeSeparation;
  // The eyeball front sits a little in front of the socket floor.
  float dz = unitDz(ex, eyeY);
  float socket = p.headHalfDepth * std::pow(dz, 0.72f) + featureZ(ex, eyeY) * frontWeight(dz);
  eyeCz = socket + 0.3f - eyeR;
  eyeCentre[0] = {ex, eyeY, eyeCz};
  eyeCentre[1] = {-ex, eyeY, eyeCz};
}

float FaceShape::unitDz(float x, float y) const {
  float ux = x / (p.headHalfWidth * widthScale(y)), uy = y / p.headHalfHeight;
  return std::sqrt(std::max(0.0f, 1.0f - ux * ux - uy * uy));
}

float FaceShape::lipProfile(float x) const {
  float t = x / (0.5f * p.mouthWidth);
  return std::max(0.0f, 1.0f - t * t);
}

float FaceShape::featureZ(float x, float y) const {
  const float ex = 0.5f * p.eyeSeparation;
  float z = 0;
  // Eye sockets and the brow ridge over them.
  z -= 1.05f * gauss(std::fabs(x) - ex, 1.55f, y - eyeY + 0.05f, 1.15f);
  z += 0.55f * gauss(std::fabs(x) - ex * 0.8f, 2.4f, y - (eyeY + p.browHeight + 0.35f), 0.8f);
  // Nasion dip and temples.
  z -= 0.25f * gauss(x, 0.9f, y - (eyeY + 0.9f), 0.6f);
  z -= 0.45f * gauss(std::fabs(x) - 5.9f, 1.1f, y - (eyeY + 1.3f), 1.6f);
  // Cheekbones.
  z += 0.75f * gauss(std::fabs(x) - 3.7f, 1.6f, y - (eyeY - 2.0f), 1.2f);
  // Nose.
  const float yTop = eyeY + 0.6f, yTip = noseBottomY + 0.55f;
  if (y < yTop + 1.0f && y > noseBottomY - 1.0f) {
    float t = std::clamp((yTop - y) / (yTop - yTip), 0.0f, 1.0f);
    float h;
    if (y >= yTip)
      h = 0.35f + (2.35f * p.noseHeight - 0.35f) * std::pow(t, 1.4f);
    else {
      float u = (yTip - y) / (yTip - noseBottomY + 0.12f);
      h = 2.35f * p.noseHeight * std::max(0.0f, 1.0f - u * u);
    }
    if (y > yTop) h *= std::max(0.0f, 1.0f - (y - yTop));
    float w = (0.55f + 0.85f * t * t) * p.noseWidth;
    z += h * std::exp(-1.6f * (x / w) * (x / w));
  }
  // Nose wings.
  z += 0.75f * p.noseHeight * gauss(std::fabs(x) - 1.3f * p.noseWidth, 0.45f, y - (noseBottomY + 0.35f), 0.45f);
  // Muzzle, lips, chin.
  z += 0.6f * gauss(x, 3.0f, y - (mouthY + 0.2f), 2.2f);
  const float lipW = 0.5f * p.mouthWidth * 1.08f;
  float lp = std::max(0.0f, 1.0f - (x / lipW) * (x / lipW));
  z += 0.30f * p.lipFullness * std::sqrt(lp) * gauss(0, 1, y - (mouthY + 0.42f), 0.32f);
  z += 0.36f * p.lipFullness * std::sqrt(lp) * gauss(0, 1, y - (mouthY - 0.5f), 0.36f);
  z -= 0.22f * lipProfile(x * 0.9f) * gauss(0, 1, y - mouthY, 0.07f);  // the lip line
  z -= 0.25f * gauss(x, 1.6f, y - (mouthY - 1.35f), 0.35f);            // mentolabial sulcus
  z += 0.65f * gauss(x, 1.9f, y - (chinY + 0.9f), 0.9f);               // chin
  // Philtrum columns.
  z += 0.08f * gauss(std::fabs(x) - 0.4f, 0.12f, y - (mouthY + 1.1f), 0.45f);
  return z;
}

float FaceShape::eyeHugZ(float x, float y, int eye) const {
  const Vec3 c = eyeCentre[static_cast<size_t>(eye)];
  float rr = eyeR + 0.07f;
  float d2 = (x - c.x) * (x - c.x) + (y - c.y) * (y - c.y);
  if (d2 >= rr * rr) return -1e9f;
  return c.z + std::sqrt(rr * rr - d2);
}

float FaceShape::surfaceZ(float x, float y) const {
  float dz = unitDz(x, y);
  float z = p.headHalfDepth * std::pow(dz, 0.72f) + featureZ(x, y) * frontWeight(dz);
  for (int e = 0; e < 2; ++e) {
    float hz = eyeHugZ(x, y, e);
    if (hz > -1e8f) z = smax(z, hz, 0.25f);
  }
  return z;
}

float FaceShape::lidOpening(float x, int e, bool upper) const {
  float xin = eyeInX[static_cast<size_t>(e)], xout = eyeOutX[static_cast<size_t>(e)];
  float t = (x - xin) / (xout - xin);
  if (t <= 0 || t >= 1) return 0;
  // The pupil sits at t = 0.5; the upper lid peaks slightly toward the inner corner.
  float s = std::sin(kPi * t);
  float peak = upper ? std::pow(s, 0.75f) * (1.0f + 0.08f * std::sin(2 * kPi * (0.5f - t))) : std::pow(s, 1.1f);
  return (upper ? hu0 : hl0) * peak;
}

float FaceShape::hairMask(float theta, float y, float soft) const {
  const float a = std::fabs(theta);
  const float front = eyeY + p.hairline, side = eyeY + 0.6f, back = eyeY - 5.5f;
  float line = front + (side - front) * smoothstep(0.45f, 1.3f, a) + (back - side) * smoothstep(1.9f, 2.9f, a);
  return smoothstep(line - 0.15f, line + soft, y);
}

}  // namespace eriface::avatar_build

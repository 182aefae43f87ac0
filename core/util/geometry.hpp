// The base types every part shares: a 3-vector for the avatar, and a borrowed grey image,
// eye centres and the maps between the canonical face and a camera frame for vision.
#pragma once

#include <cstdint>

namespace eriface {

// A 3-vector in model units (the avatar uses centimetres; +x is the face's own left,
// +y up, +z out of the face toward the viewer).
struct Vec3 {
  float x = 0, y = 0, z = 0;
  constexpr Vec3 operator+(Vec3 o) const { return {x + o.x, y + o.y, z + o.z}; }
  constexpr Vec3 operator-(Vec3 o) const { return {x - o.x, y - o.y, z - o.z}; }
  constexpr Vec3 operator*(float s) const { return {x * s, y * s, z * s}; }
  constexpr Vec3& operator+=(Vec3 o) {
    x += o.x;
    y += o.y;
    z += o.z;
    return *this;
  }
  constexpr Vec3& operator-=(Vec3 o) {
    x -= o.x;
    y -= o.y;
    z -= o.z;
    return *this;
  }
};
constexpr float dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
constexpr Vec3 cross(Vec3 a, Vec3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }

// Eye centres in a camera frame, pixels.
struct EyePair {
  float leftX = 0, leftY = 0, rightX = 0, rightY = 0;
};

// A borrowed 8-bit grey image.
struct GreyView {
  const uint8_t* data = nullptr;
  int width = 0, height = 0, stride = 0;
};

// A similarity as the map canonical (u, v) -> camera (x, y): x = a*u - b*v + tx,
// y = b*u + a*v + ty.
struct Similarity {
  float a = 1, b = 0, tx = 0, ty = 0;
};
// The map canonical (u, v) -> camera (x, y) of a face: x = xu*u + xv*v + xz*z + tx,
// y = yu*u + yv*v + yz*z + ty, where z = z(u, v) is a generic face's depth at the canonical
// point (canonicalDepth()). Under scaled orthographic projection a head turned by a small
// yaw (pitch) moves each point sideways (up) in proportion to its depth: that is the
// column (xz, yz). The eyes' similarity has none; registration fits it.
struct Affine {
  float xu = 1, xv = 0, tx = 0, yu = 0, yv = 1, ty = 0;
  float xz = 0, yz = 0;  // the depth column
  Affine() = default;
  Affine(float xu_, float xv_, float tx_, float yu_, float yv_, float ty_)
      : xu(xu_), xv(xv_), tx(tx_), yu(yu_), yv(yv_), ty(ty_) {}
  Affine(const Similarity& s)
      : xu(s.a), xv(-s.b), tx(s.tx), yu(s.b), yv(s.a), ty(s.ty) {}  // NOLINT: implicit on purpose
  bool hasDepth() const { return xz != 0 || yz != 0; }
};

}  // namespace eriface

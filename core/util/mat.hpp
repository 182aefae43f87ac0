// Small 3x3 / 4x4 float matrices for rigid transforms and projections (column-major, as GL).
#pragma once

#include <array>
#include <cmath>

#include "util/geometry.hpp"

namespace eriface {

struct Mat3 {
  std::array<float, 9> m{1, 0, 0, 0, 1, 0, 0, 0, 1};  // column-major
  constexpr float operator()(int r, int c) const { return m[static_cast<size_t>(c * 3 + r)]; }
  constexpr float& operator()(int r, int c) { return m[static_cast<size_t>(c * 3 + r)]; }
  constexpr Vec3 operator*(Vec3 v) const {
    return {m[0] * v.x + m[3] * v.y + m[6] * v.z, m[1] * v.x + m[4] * v.y + m[7] * v.z,
            m[2] * v.x + m[5] * v.y + m[8] * v.z};
  }
  constexpr Mat3 operator*(const Mat3& o) const {
    Mat3 r;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        float s = 0;
        for (int k = 0; k < 3; ++k) s += (*this)(i, k) * o(k, j);
        r(i, j) = s;
      }
    return r;
  }
};

inline Mat3 rotX(float a) {
  Mat3 r;
  float c = std::cos(a), s = std::sin(a);
  r(1, 1) = c;
  r(1, 2) = -s;
  r(2, 1) = s;
  r(2, 2) = c;
  return r;
}
inline Mat3 rotY(float a) {
  Mat3 r;
  float c = std::cos(a), s = std::sin(a);
  r(0, 0) = c;
  r(0, 2) = s;
  r(2, 0) = -s;
  r(2, 2) = c;
  return r;
}
inline Mat3 rotZ(float a) {
  Mat3 r;
  float c = std::cos(a), s = std::sin(a);
  r(0, 0) = c;
  r(0, 1) = -s;
  r(1, 0) = s;
  r(1, 1) = c;
  return r;
}

struct Mat4 {
  std::array<float, 16> m{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};  // column-major
  constexpr float operator()(int r, int c) const { return m[static_cast<size_t>(c * 4 + r)]; }
  constexpr float& operator()(int r, int c) { return m[static_cast<size_t>(c * 4 + r)]; }
  constexpr Mat4 operator*(const Mat4& o) const {
    Mat4 r;
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) {
        float s = 0;
        for (int k = 0; k < 4; ++k) s += (*this)(i, k) * o(k, j);
        r(i, j) = s;
      }
    return r;
  }
  // Transforms a point; returns clip coordinates (x, y, z) and w in `w`.
  constexpr Vec3 transform(Vec3 p, float& w) const {
    w = m[3] * p.x + m[7] * p.y + m[11] * p.z + m[15];
    return {m[0] * p.x + m[4] * p.y + m[8] * p.z + m[12], m[1] * p.x + m[5] * p.y + m[9] * p.z + m[13],
            m[2] * p.x + m[6] * p.y + m[10] * p.z + m[14]};
  }
  static Mat4 fromRigid(const Mat3& r, Vec3 t) {
    Mat4 o;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) o(i, j) = r(i, j);
    o(0, 3) = t.x;
    o(1, 3) = t.y;
    o(2, 3) = t.z;
    return o;
  }
  static Mat4 perspective(float fovYRad, float aspect, float zNear, float zFar) {
    Mat4 o;
    float f = 1.0f / std::tan(fovYRad / 2);
    o.m = {};
    o(0, 0) = f / aspect;
    o(1, 1) = f;
    o(2, 2) = (zFar + zNear) / (zNear - zFar);
    o(2, 3) = 2 * zFar * zNear / (zNear - zFar);
    o(3, 2) = -1;
    return o;
  }
  // A camera at `eye` looking at `target`, y up.
  static Mat4 lookAt(Vec3 eye, Vec3 target) {
    Vec3 f = target - eye;
    f = f * (1.0f / std::sqrt(dot(f, f)));
    Vec3 s = cross(f, {0, 1, 0});
    s = s * (1.0f / std::sqrt(dot(s, s)));
    Vec3 u = cross(s, f);
    Mat4 o;
    o(0, 0) = s.x;
    o(0, 1) = s.y;
    o(0, 2) = s.z;
    o(1, 0) = u.x;
    o(1, 1) = u.y;
    o(1, 2) = u.z;
    o(2, 0) = -f.x;
    o(2, 1) = -f.y;
    o(2, 2) = -f.z;
    o(0, 3) = -dot(s, eye);
    o(1, 3) = -dot(u, eye);
    o(2, 3) = dot(f, eye);
    return o;
  }
};

inline Vec3 normalize(Vec3 v) {
  float l = std::sqrt(dot(v, v));
  return l > 0 ? v * (1.0f / l) : Vec3{0, 0, 1};
}

}  // namespace eriface

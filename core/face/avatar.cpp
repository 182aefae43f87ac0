// Procedural avatar: a head surface on a (latitude, longitude) grid with slits for the eyes
// and the mouth, eyeballs, teeth, a mouth cavity, tongue, ears and neck; feature points
// placed on it and FaceDefTables generated from the feature geometry and region masks.
#include "face/avatar.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <vector>

namespace eriface {
namespace {

constexpr float kPi = 3.14159265358979f;

float smoothstep(float e0, float e1, float x) {
  float t = std::clamp((x - e0) / (e1 - e0), 0.0f, 1.0f);
  return t * t * (3 - 2 * t);
}
float gauss(float dx, float sx, float dy, float sy) {
  return std::exp(-0.5f * ((dx * dx) / (sx * sx) + (dy * dy) / (sy * sy)));
}
// Smooth maximum (polynomial, width k).
float smax(float a, float b, float k) {
  float h = std::clamp(0.5f + 0.5f * (a - b) / k, 0.0f, 1.0f);
  return b + (a - b) * h + k * h * (1 - h);
}
Rgba8 toRgba(Rgb c, float spec) {
  auto q = [](float v) { return static_cast<uint8_t>(std::lround(std::clamp(v, 0.0f, 1.0f) * 255)); };
  return {q(c.r), q(c.g), q(c.b), q(spec)};
}
Rgb mix(Rgb a, Rgb b, float t) { return {a.r + (b.r - a.r) * t, a.g + (b.g - a.g) * t, a.b + (b.b - a.b) * t}; }
Rgb scale(Rgb a, float s) { return {a.r * s, a.g * s, a.b * s}; }

// Deterministic hash noise in [-1, 1] (the skin texture must not depend on the platform).
float hashNoise(uint32_t seed, uint32_t i) {
  uint32_t h = seed * 0x9E3779B1u ^ (i + 0x7F4A7C15u) * 0x85EBCA77u;
  h ^= h >> 15;
  h *= 0x2C1B3C6Du;
  h ^= h >> 12;
  h *= 0x297A2D39u;
  h ^= h >> 15;
  return static_cast<float>(h & 0xFFFFFF) / static_cast<float>(0xFFFFFF) * 2.0f - 1.0f;
}

enum class Side : int8_t { Shared = 0, Upper = 1, Lower = -1 };

struct Builder {
  Builder(const AvatarParams& params, Avatar& avatar) : p(params), av(avatar), mesh(avatar.mesh) {}
  const AvatarParams& p;
  Avatar& av;
  Mesh& mesh;

  // Face landmarks (y up, x = the face's left).
  float eyeY = 0, slitY = 0, noseBottomY = 0, mouthY = 0, chinY = 0;
  float hu0 = 0, hl0 = 0;  // neutral upper / lower lid opening at the pupil column
  float eyeCz = 0, eyeR = 1.2f;

  // Head grid.
  int rows = 0, cols = 0, eyeRow = 0, mouthRow = 0;
  std::vector<int> grid;                     // (rows+1) * cols, index of the upper / only copy
  std::vector<int> lowerCopy;                // (rows+1) * cols, lower copy on slit rows, else -1
  std::vector<float> baseZ0;                 // per head vertex: the base ellipsoid dz (for front weight)
  std::vector<Side> mouthSide, eyeSide;      // per vertex
  std::vector<int8_t> eyeOf;                 // per vertex: 0 left eye region, 1 right, -1 none
  float mouthCornerX = 0;                    // actual |x| of the slit corners
  std::array<float, 2> eyeInX{}, eyeOutX{};  // actual corner x per eye
  int headEnd = 0;

  int gid(int r, int c) const { return grid[static_cast<size_t>(r * cols + c)]; }
  int lid(int r, int c) const {
    int l = lowerCopy[static_cast<size_t>(r * cols + c)];
    return l >= 0 ? l : gid(r, c);
  }

  // ---- the analytic face surface -------------------------------------------------------
  float widthScale(float y) const { return 1.0f - (1.0f - p.jawWidth) * smoothstep(-1.0f, -9.0f, y); }

  // Unit-sphere depth of a front point (x, y), before the front is flattened.
  float unitDz(float x, float y) const {
    float ux = x / (p.headHalfWidth * widthScale(y)), uy = y / p.headHalfHeight;
    return std::sqrt(std::max(0.0f, 1.0f - ux * ux - uy * uy));
  }
  float frontWeight(float dz) const { return smoothstep(0.25f, 0.7f, dz); }

  // Lip opening profile across the mouth, 1 at the middle, 0 at and beyond the corners.
  float lipProfile(float x) const {
    float t = x / (0.5f * p.mouthWidth);
    return std::max(0.0f, 1.0f - t * t);
  }

  // Sum of the feature offsets along +z at (x, y) (without the eye hug).
  float featureZ(float x, float y) const {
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

  float eyeHugZ(float x, float y, int eye) const {
    const Vec3 c = av.eyeCentre[eye];
    float rr = eyeR + 0.07f;
    float d2 = (x - c.x) * (x - c.x) + (y - c.y) * (y - c.y);
    if (d2 >= rr * rr) return -1e9f;
    return c.z + std::sqrt(rr * rr - d2);
  }

  // The skin surface depth of a front point, including the lids hugging the eyeballs.
  float surfaceZ(float x, float y) const {
    float dz = unitDz(x, y);
    float z = p.headHalfDepth * std::pow(dz, 0.72f) + featureZ(x, y) * frontWeight(dz);
    for (int e = 0; e < 2; ++e) {
      float hz = eyeHugZ(x, y, e);
      if (hz > -1e8f) z = smax(z, hz, 0.25f);
    }
    return z;
  }

  // ---- eye opening ----------------------------------------------------------------------
  // Neutral lid heights above (upper) or below (lower) the slit at x for eye e.
  float lidOpening(float x, int e, bool upper) const {
    float xin = eyeInX[static_cast<size_t>(e)], xout = eyeOutX[static_cast<size_t>(e)];
    float t = (x - xin) / (xout - xin);
    if (t <= 0 || t >= 1) return 0;
    // The pupil sits at t = 0.5; the upper lid peaks slightly toward the inner corner.
    float s = std::sin(kPi * t);
    float peak = upper ? std::pow(s, 0.75f) * (1.0f + 0.08f * std::sin(2 * kPi * (0.5f - t))) : std::pow(s, 1.1f);
    return (upper ? hu0 : hl0) * peak;
  }

  // ---- construction --------------------------------------------------------------------
  void landmarks() {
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
    av.eyeCentre[0] = {ex, eyeY, eyeCz};
    av.eyeCentre[1] = {-ex, eyeY, eyeCz};
    av.eyeballRadius = eyeR;
  }

  // Angles of the rows, with rows exactly at the eye slit and the lip line.
  std::vector<float> rowAngles() {
    rows = std::clamp(p.headRows, 40, 400);
    std::vector<float> g(static_cast<size_t>(rows + 1));
    const float k = 0.62f;  // rows denser near the middle (s = 0.5, the face)
    for (int r = 0; r <= rows; ++r) {
      float s = static_cast<float>(r) / rows;
      g[static_cast<size_t>(r)] = kPi * (s + k * std::sin(2 * kPi * s) / (2 * kPi));
    }
    auto phiOf = [&](float y) { return std::acos(std::clamp(y / p.headHalfHeight, -1.0f, 1.0f)); };
    float pe = phiOf(slitY), pm = phiOf(mouthY);
    auto nearest = [&](float a) {
      int best = 0;
      for (int r = 0; r <= rows; ++r)
        if (std::fabs(g[static_cast<size_t>(r)] - a) < std::fabs(g[static_cast<size_t>(best)] - a)) best = r;
      return best;
    };
    eyeRow = nearest(pe);
    mouthRow = nearest(pm);
    // Piecewise-linear remap so that those rows land exactly on the slits.
    const float ge = g[static_cast<size_t>(eyeRow)], gm = g[static_cast<size_t>(mouthRow)];
    for (auto& a : g) {
      if (a <= ge)
        a = a / ge * pe;
      else if (a <= gm)
        a = pe + (a - ge) / (gm - ge) * (pm - pe);
      else
        a = pm + (a - gm) / (kPi - gm) * (kPi - pm);
    }
    return g;
  }

  std::vector<float> colAngles() {
    cols = std::clamp(p.headCols, 48, 480) / 4 * 4;
    std::vector<float> t(static_cast<size_t>(cols));
    const float k = 0.62f;
    for (int c = 0; c < cols; ++c) {
      float s = -1.0f + 2.0f * static_cast<float>(c) / cols;  // [-1, 1)
      t[static_cast<size_t>(c)] = kPi * (s - k * std::sin(kPi * s) / kPi);
    }
    return t;
  }

  void buildHead() {
    auto phis = rowAngles();
    auto thetas = colAngles();
    const size_t n = static_cast<size_t>((rows + 1) * cols);
    grid.assign(n, -1);
    lowerCopy.assign(n, -1);
    av.head.firstVertex = static_cast<uint32_t>(mesh.vertexCount());

    // Actual slit corners: the columns whose base x lie inside the eye / mouth widths.
    const float ex = 0.5f * p.eyeSeparation;
    auto baseX = [&](int r, int c) {
      float ph = phis[static_cast<size_t>(r)], th = thetas[static_cast<size_t>(c)];
      float y = p.headHalfHeight * std::cos(ph);
      return p.headHalfWidth * widthScale(y) * std::sin(ph) * std::sin(th);
    };
    auto frontCol = [&](int c) { return std::cos(thetas[static_cast<size_t>(c)]) > 0.3f; };
    // Columns inside the eye slit and inside the mouth slit.
    std::vector<uint8_t> inEye(static_cast<size_t>(cols), 0), inMouth(static_cast<size_t>(cols), 0);
    std::array<float, 2> minX{1e9f, 1e9f}, maxX{-1e9f, -1e9f};
    for (int c = 0; c < cols; ++c) {
      if (!frontCol(c)) continue;
      float x = baseX(eyeRow, c);
      for (int e = 0; e < 2; ++e) {
        float cx = e == 0 ? ex : -ex;
        if (std::fabs(x - cx) <= 0.5f * p.eyeWidth) {
          minX[static_cast<size_t>(e)] = std::min(minX[static_cast<size_t>(e)], x);
          maxX[static_cast<size_t>(e)] = std::max(maxX[static_cast<size_t>(e)], x);
        }
      }
    }
    // Corner columns are the outermost inside columns; interior columns get lower copies.
    eyeInX[0] = minX[0];
    eyeOutX[0] = maxX[0];
    eyeInX[1] = maxX[1];
    eyeOutX[1] = minX[1];
    float mMax = 0;
    for (int c = 0; c < cols; ++c) {
      if (!frontCol(c)) continue;
      float xe = baseX(eyeRow, c);
      for (int e = 0; e < 2; ++e) {
        float lo = std::min(eyeInX[static_cast<size_t>(e)], eyeOutX[static_cast<size_t>(e)]);
        float hi = std::max(eyeInX[static_cast<size_t>(e)], eyeOutX[static_cast<size_t>(e)]);
        if (xe > lo + 1e-4f && xe < hi - 1e-4f) inEye[static_cast<size_t>(c)] = static_cast<uint8_t>(e + 1);
      }
      float xm = baseX(mouthRow, c);
      if (std::fabs(xm) <= 0.5f * p.mouthWidth) mMax = std::max(mMax, std::fabs(xm));
    }
    for (int c = 0; c < cols; ++c)
      if (frontCol(c) && std::fabs(baseX(mouthRow, c)) < mMax - 1e-4f) inMouth[static_cast<size_t>(c)] = 1;
    mouthCornerX = mMax;

    for (int r = 0; r <= rows; ++r) {
      for (int c = 0; c < cols; ++c) {
        const float ph = phis[static_cast<size_t>(r)], th = thetas[static_cast<size_t>(c)];
        const float dx = std::sin(ph) * std::sin(th), dy = std::cos(ph), dz = std::sin(ph) * std::cos(th);
        const float y0 = p.headHalfHeight * dy;
        const float x0 = p.headHalfWidth * widthScale(y0) * dx;
        const bool eyeSlit = (r == eyeRow && inEye[static_cast<size_t>(c)]);
        const bool mouthSlit = (r == mouthRow && inMouth[static_cast<size_t>(c)]);
        const int copies = (eyeSlit || mouthSlit) ? 2 : 1;
        for (int copy = 0; copy < copies; ++copy) {
          float x = x0, y = y0;
          Side ms = r < mouthRow ? Side::Upper : r > mouthRow ? Side::Lower : Side::Shared;
          if (mouthSlit) ms = copy == 0 ? Side::Upper : Side::Lower;
          Side es = r < eyeRow ? Side::Upper : r > eyeRow ? Side::Lower : Side::Shared;
          if (eyeSlit) es = copy == 0 ? Side::Upper : Side::Lower;
          int8_t whichEye = -1;
          if (dz > 0.3f) {
            for (int e = 0; e < 2; ++e) {
              float cx = e == 0 ? ex : -ex;
              if (std::fabs(x0 - cx) < 0.5f * p.eyeWidth + 1.2f && std::fabs(y0 - eyeY) < 2.2f)
                whichEye = static_cast<int8_t>(e);
            }
            // Open the eyes: lift the upper lid, lower the lower lid, fading away from the slit.
            if (whichEye >= 0) {
              float d = r == eyeRow ? 0.0f : y0 - slitY;
              if (es == Side::Upper && d >= 0) {
                float f = std::max(0.0f, 1.0f - d / 1.8f);
                y += lidOpening(x0, whichEye, true) * f * f;
              } else if (es == Side::Lower && d <= 0) {
                float f = std::max(0.0f, 1.0f + d / 1.2f);
                y -= lidOpening(x0, whichEye, false) * f * f;
              }
            }
          }
          float z;
          if (dz > 0) {
            z = surfaceZ(x, y);
          } else {
            z = p.headHalfDepth * dz;
          }
          Vec3 pos{x, y, z};
          // Hair: a layer over the skull above the hairline and at the back.
          float hm = hairMask(th, y0, 2.2f);
          if (hm > 0) {
            Vec3 nrm = normalize(Vec3{dx / p.headHalfWidth, dy / p.headHalfHeight, dz / p.headHalfDepth});
            pos += nrm * (p.hairVolume * hm);
          }
          Index id = mesh.addVertex(pos, {th / (2 * kPi) + 0.5f, ph / kPi}, {});
          baseZ0.push_back(dz);
          mouthSide.push_back(ms);
          eyeSide.push_back(es);
          eyeOf.push_back(whichEye);
          if (copy == 0)
            grid[static_cast<size_t>(r * cols + c)] = id;
          else
            lowerCopy[static_cast<size_t>(r * cols + c)] = id;
        }
      }
    }
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c) {
        int c1 = (c + 1) % cols;
        auto v00 = static_cast<Index>(lid(r, c)), v01 = static_cast<Index>(lid(r, c1));
        auto v10 = static_cast<Index>(gid(r + 1, c)), v11 = static_cast<Index>(gid(r + 1, c1));
        mesh.addTriangle(v00, v10, v11);
        mesh.addTriangle(v00, v11, v01);
      }
    headEnd = static_cast<int>(mesh.vertexCount());
    av.head.vertexCount = static_cast<uint32_t>(headEnd) - av.head.firstVertex;
  }

  // Hair covers the skull above a hairline that runs from the forehead over the temples
  // (above the ears) down to the nape; `theta` is the azimuth around the head (0 = front).
  float hairMask(float theta, float y, float soft = 0.6f) const {
    const float a = std::fabs(theta);
    const float front = eyeY + p.hairline, side = eyeY + 0.6f, back = eyeY - 5.5f;
    float line = front + (side - front) * smoothstep(0.45f, 1.3f, a) + (back - side) * smoothstep(1.9f, 2.9f, a);
    return smoothstep(line - 0.15f, line + soft, y);
  }

  // ---- colours -------------------------------------------------------------------------
  void colourHead() {
    auto pos = mesh.positions();
    auto col = mesh.colors();
    const float ex = 0.5f * p.eyeSeparation;
    for (int v = static_cast<int>(av.head.firstVertex); v < headEnd; ++v) {
      const Vec3 q = pos[static_cast<size_t>(v)];
      const size_t i = static_cast<size_t>(v) - av.head.firstVertex;
      const float dz = baseZ0[i];
      float noise = p.skinNoise * (0.6f * hashNoise(p.textureSeed, static_cast<uint32_t>(v)) +
                                   0.4f * hashNoise(p.textureSeed + 7, static_cast<uint32_t>(v / 3)));
      Rgb c = scale(p.skin, 1.0f + noise);
      // Darker skin reads with stronger highlights (forehead, nose, cheekbones).
      const float skinLum = 0.299f * p.skin.r + 0.587f * p.skin.g + 0.114f * p.skin.b;
      float spec = 0.22f + 0.25f * std::clamp(1.0f - skinLum / 0.6f, 0.0f, 1.0f);
      float fw = frontWeight(dz);
      // Rosy cheeks, darker eye surroundings, shadowed nostrils.
      float blush = p.cheekBlush * gauss(std::fabs(q.x) - 3.6f, 1.3f, q.y - (eyeY - 2.6f), 1.1f) * fw;
      c = mix(c, Rgb{0.80f, 0.40f, 0.38f}, blush);
      float socket = gauss(std::fabs(q.x) - ex, 1.5f, q.y - eyeY, 1.0f) * fw;
      c = scale(c, 1.0f - 0.25f * socket);
      float nostril = gauss(std::fabs(q.x) - 0.55f * p.noseWidth, 0.28f, q.y - (noseBottomY + 0.12f), 0.16f) * fw;
      c = scale(c, 1.0f - 0.75f * nostril);
      // Lips.
      if (fw > 0.5f) {
        float half = 0.5f * p.mouthWidth * 1.02f;
        float t = q.x / half;
        float across = std::max(0.0f, 1.0f - t * t);
        float bow = 0.06f * gauss(std::fabs(q.x) - 0.5f, 0.3f, 0, 1);  // cupid's bow
        float up = (0.62f * p.lipFullness) * std::sqrt(across) + bow;
        float down = (0.78f * p.lipFullness) * std::sqrt(across);
        float dy = q.y - mouthY;
        float inLip = 0;
        if (mouthSide[i] != Side::Lower && dy >= -0.02f) inLip = 1.0f - smoothstep(up - 0.08f, up + 0.08f, dy);
        if (mouthSide[i] != Side::Upper && dy <= 0.02f)
          inLip = std::max(inLip, 1.0f - smoothstep(down - 0.1f, down + 0.1f, -dy));
        inLip *= smoothstep(1.02f, 0.9f, std::fabs(t));
        if (inLip > 0) {
          c = mix(c, scale(p.lip, 1.0f + 0.5f * noise), inLip);
          spec = 0.22f + 0.3f * inLip;
        }
      }
      // Eyebrows: an arch from the inner to the outer end.
      if (fw > 0.3f) {
        float ax = std::fabs(q.x);
        float t = (ax - (ex - 0.5f * p.eyeWidth - 0.25f)) / (p.eyeWidth + 1.2f);
        if (t > -0.15f && t < 1.15f) {
          float tc = std::clamp(t, 0.0f, 1.0f);
          float archY = eyeY + p.browHeight + 0.35f * std::sin(kPi * std::min(1.0f, tc * 1.3f)) - 0.35f * tc;
          float thick = p.browThickness * (1.15f - 0.55f * tc);
          float d = std::fabs(q.y - archY) / (0.5f * thick);
          float along = smoothstep(-0.15f, 0.05f, t) * (1.0f - smoothstep(0.95f, 1.15f, t));
          float b = (1.0f - smoothstep(0.6f, 1.2f, d)) * along;
          b *= 0.75f + 0.25f * hashNoise(p.textureSeed + 3, static_cast<uint32_t>(v));
          if (b > 0) {
            c = mix(c, p.brow, std::clamp(b, 0.0f, 1.0f) * 0.92f);
            spec *= 1.0f - 0.5f * b;
          }
        }
      }
      // Lash line: a dark margin on the upper lid edge, lighter on the lower.
      if (eyeOf[i] >= 0) {
        int e = eyeOf[i];
        float xin = eyeInX[static_cast<size_t>(e)], xout = eyeOutX[static_cast<size_t>(e)];
        float tt = (q.x - xin) / (xout - xin);
        if (tt > -0.08f && tt < 1.12f) {
          float ttc = std::clamp(tt, 0.0f, 1.0f);
          float upperEdge = slitY + lidOpening(xin + ttc * (xout - xin), e, true);
          float lowerEdge = slitY - lidOpening(xin + ttc * (xout - xin), e, false);
          float outer = 1.0f - smoothstep(0.9f, 1.12f, tt);
          if (eyeSide[i] != Side::Lower) {
            float d = q.y - upperEdge;
            if (d > -0.02f) c = scale(c, 1.0f - 0.82f * (1.0f - smoothstep(0.0f, 0.16f, d)) * outer);
            // Crease shadow.
            c = scale(c, 1.0f - 0.12f * gauss(0, 1, d - 0.45f, 0.15f) * outer);
          }
          if (eyeSide[i] != Side::Upper) {
            float d = lowerEdge - q.y;
            if (d > -0.02f) c = scale(c, 1.0f - 0.35f * (1.0f - smoothstep(0.0f, 0.1f, d)) * outer);
          }
        }
      }
      // Hair.
      float hm = hairMask((mesh.uvs()[static_cast<size_t>(v)].u - 0.5f) * 2 * kPi, q.y);
      if (hm > 0) {
        float strand = 0.85f + 0.3f * hashNoise(p.textureSeed + 11, static_cast<uint32_t>(v));
        c = mix(c, scale(p.hair, strand), std::clamp(hm * 1.2f, 0.0f, 1.0f));
        spec = 0.22f * (1 - hm) + 0.12f * hm;
      }
      col[static_cast<size_t>(v)] = toRgba(c, spec);
    }
  }

  // ---- other parts ---------------------------------------------------------------------
  // Triangles of a (rows+1) x (cols+1) vertex grid starting at `first`, row-major, facing
  // the side from which rows run down and columns run right (or the other side).
  void triangulateGrid(uint32_t first, int rows, int cols, bool inward = false) {
    for (int i = 0; i < rows; ++i)
      for (int j = 0; j < cols; ++j) {
        auto v00 = static_cast<Index>(first + static_cast<uint32_t>(i * (cols + 1) + j));
        auto v01 = static_cast<Index>(v00 + 1);
        auto v10 = static_cast<Index>(v00 + cols + 1);
        auto v11 = static_cast<Index>(v10 + 1);
        if (!inward) {
          mesh.addTriangle(v00, v10, v11);
          mesh.addTriangle(v00, v11, v01);
        } else {
          mesh.addTriangle(v00, v11, v10);
          mesh.addTriangle(v00, v01, v11);
        }
      }
  }

  // An ellipsoid (or any star-shaped body) given by a function of the unit direction; the
  // pole faces `axis`. Returns the first vertex index.
  uint32_t addSphere(int rings, int segs, const std::vector<float>& ringAngles,
                     const std::function<Vec3(float a, float b)>& place,
                     const std::function<Rgba8(float a, float b)>& colour, bool inward) {
    uint32_t first = static_cast<uint32_t>(mesh.vertexCount());
    for (int i = 0; i <= rings; ++i) {
      float a = ringAngles.empty() ? kPi * i / rings : ringAngles[static_cast<size_t>(i)];
      for (int j = 0; j <= segs; ++j) {
        float b = 2 * kPi * j / segs;
        mesh.addVertex(place(a, b), {static_cast<float>(j) / segs, a / kPi}, colour(a, b));
      }
    }
    triangulateGrid(first, rings, segs, inward);
    return first;
  }

  float pupilAngle = 0, irisAngle = 0;

  void buildEyes() {
    irisAngle = std::asin(std::min(0.99f, 0.5f * p.irisDiameter / eyeR));
    pupilAngle = std::asin(std::min(0.99f, 0.5f * p.irisDiameter / 3.0f / eyeR));
    const float e = 0.012f;
    std::vector<float> ring = {0.0f,
                               pupilAngle * 0.5f,
                               pupilAngle - e,
                               pupilAngle + e,
                               pupilAngle + (irisAngle - pupilAngle) * 0.45f,
                               irisAngle - 0.06f,
                               irisAngle - e,
                               irisAngle + e};
    const int extra = 18;
    for (int i = 1; i <= extra; ++i) ring.push_back(irisAngle + e + (kPi - irisAngle - e) * i / extra);
    const int rings = static_cast<int>(ring.size()) - 1;
    for (int k = 0; k < 2; ++k) {
      const Vec3 c = av.eyeCentre[k];
      const float R = eyeR;
      auto place = [c, R](float a, float b) {
        // Pole toward +z.
        return c + Vec3{R * std::sin(a) * std::cos(b), R * std::sin(a) * std::sin(b), R * std::cos(a)};
      };
      const float pa = pupilAngle, ia = irisAngle;
      const Rgb iris = p.iris;
      const uint32_t seed = p.textureSeed;
      auto colour = [pa, ia, iris, seed, e](float a, float b) {
        if (a < pa + 0.5f * e) return Rgba8{8, 8, 10, 230};
        if (a < ia) {
          float t = (a - pa) / (ia - pa);
          float fleck = 0.9f + 0.15f * hashNoise(seed + 5, static_cast<uint32_t>(b * 40));
          Rgb c = scale(iris, (0.75f + 0.45f * t) * fleck);
          if (t > 0.8f) c = scale(c, 0.55f);  // limbal ring
          return toRgba(c, 0.9f);
        }
        float back = smoothstep(0.8f, 2.0f, a);
        return toRgba(mix(Rgb{0.76f, 0.73f, 0.69f}, Rgb{0.72f, 0.52f, 0.50f}, back * 0.5f), 0.8f);
      };
      uint32_t first = addSphere(rings, 36, ring, place, colour, false);
      av.eyes[k].firstVertex = first;
      av.eyes[k].vertexCount = static_cast<uint32_t>(mesh.vertexCount()) - first;
    }
  }

  float teethFrontZ = 0;
  void buildMouthParts() {
    // Front of the teeth: behind the lip line.
    const float lipZ = surfaceZ(0, mouthY);
    teethFrontZ = lipZ - 0.45f;
    const float halfW = 0.5f * p.mouthWidth * 0.82f;
    const int n = 48;
    auto arcZ = [&](float x) { return teethFrontZ - 1.25f * (x / halfW) * (x / halfW); };
    auto addStrip = [&](float yTop, float yBot, float zShift, uint32_t& first) {
      first = static_cast<uint32_t>(mesh.vertexCount());
      const int vr = 4;
      for (int i = 0; i <= vr; ++i) {
        float y = yTop + (yBot - yTop) * i / vr;
        for (int j = 0; j <= n; ++j) {
          float x = -halfW + 2 * halfW * j / n;
          float toothPos = (x + halfW) / 0.42f;
          float gap = std::fabs(toothPos - std::round(toothPos));
          float edge = (i == 0 || i == vr) ? 0.85f : 1.0f;
          Rgb c = scale(Rgb{0.82f, 0.79f, 0.70f}, (gap < 0.08f ? 0.75f : 1.0f) * edge);
          mesh.addVertex({x, y, arcZ(x) + zShift}, {}, toRgba(c, 0.5f));
        }
      }
      triangulateGrid(first, vr, n);
    };
    uint32_t upperFirst = 0, lowerFirst = 0;
    addStrip(mouthY + 0.95f, mouthY - 0.08f, 0.0f, upperFirst);
    addStrip(mouthY - 0.02f, mouthY - 0.95f, -0.12f, lowerFirst);
    av.teeth.firstVertex = upperFirst;
    av.teeth.vertexCount = static_cast<uint32_t>(mesh.vertexCount()) - upperFirst;
    lowerTeethFirst = lowerFirst;
    lowerTeethCount = static_cast<uint32_t>(mesh.vertexCount()) - lowerFirst;

    // Mouth cavity: an inward-facing dark ellipsoid behind the lips.
    const Vec3 cc{0, mouthY - 0.6f, teethFrontZ - 1.7f};
    const Vec3 rad{0.5f * p.mouthWidth * 0.9f, 2.1f, 1.5f};
    auto place = [cc, rad](float a, float b) {
      return cc + Vec3{rad.x * std::sin(a) * std::cos(b), rad.y * std::sin(a) * std::sin(b), rad.z * std::cos(a)};
    };
    auto dark = [](float a, float) {
      float t = smoothstep(0.0f, 1.6f, a);
      return toRgba(mix(Rgb{0.30f, 0.08f, 0.08f}, Rgb{0.10f, 0.03f, 0.03f}, t), 0.05f);
    };
    av.mouth.firstVertex = addSphere(16, 32, {}, place, dark, true);
    av.mouth.vertexCount = static_cast<uint32_t>(mesh.vertexCount()) - av.mouth.firstVertex;

    // Tongue: a flattened ellipsoid on the floor of the mouth.
    const Vec3 tc{0, mouthY - 1.25f, teethFrontZ - 1.35f};
    const Vec3 tr{0.5f * p.mouthWidth * 0.62f, 0.45f, 1.2f};
    auto tplace = [tc, tr](float a, float b) {
      return tc + Vec3{tr.x * std::sin(a) * std::cos(b), tr.y * std::sin(a) * std::sin(b), tr.z * std::cos(a)};
    };
    auto tcol = [](float, float) { return toRgba(Rgb{0.62f, 0.26f, 0.27f}, 0.4f); };
    av.tongue.firstVertex = addSphere(12, 24, {}, tplace, tcol, false);
    av.tongue.vertexCount = static_cast<uint32_t>(mesh.vertexCount()) - av.tongue.firstVertex;
  }
  uint32_t lowerTeethFirst = 0, lowerTeethCount = 0;

  void buildEarsNeck() {
    av.ears.firstVertex = static_cast<uint32_t>(mesh.vertexCount());
    for (int s = 0; s < 2; ++s) {
      const float sx = s == 0 ? 1.0f : -1.0f;
      const float w = p.headHalfWidth * widthScale(eyeY - 1.5f);
      const Vec3 c{sx * (w - 0.1f), eyeY - 1.6f, -0.9f};
      auto place = [c, sx](float a, float b) {
        // Flattened shell: thin along x, tall along y, leaning back.
        float rx = 0.55f, ry = 3.0f, rz = 1.6f;
        Vec3 d{std::cos(a), std::sin(a) * std::sin(b), std::sin(a) * std::cos(b)};
        float cup = 1.0f - 0.5f * std::exp(-4.0f * (d.y * d.y + d.z * d.z)) * (d.x > 0 ? 1.0f : 0.0f);
        Vec3 q{sx * rx * d.x * cup + sx * 0.55f, ry * d.y, rz * d.z - 0.25f * d.y};
        return c + q;
      };
      const Rgb ear = mix(p.skin, Rgb{0.80f, 0.45f, 0.42f}, 0.12f);
      auto col = [ear](float a, float) { return toRgba(scale(ear, 0.92f + 0.08f * std::cos(a)), 0.15f); };
      // The (z, y, x) parameterisation flips the winding once, the mirror (right ear) again.
      addSphere(14, 24, {}, place, col, s == 0);
    }
    av.ears.vertexCount = static_cast<uint32_t>(mesh.vertexCount()) - av.ears.firstVertex;

    // Neck: a tapered cylinder from inside the head down out of frame.
    av.neck.firstVertex = static_cast<uint32_t>(mesh.vertexCount());
    const int seg = 40, ring = 8;
    for (int i = 0; i <= ring; ++i) {
      float y = chinY + 2.5f - (18.0f * i) / ring;
      float r = 5.0f + 1.6f * smoothstep(chinY - 4.0f, chinY - 14.0f, y);
      for (int j = 0; j <= seg; ++j) {
        float b = 2 * kPi * j / seg;
        Vec3 q{r * std::sin(b) * 1.05f, y, -1.4f + r * std::cos(b) * 0.9f};
        mesh.addVertex(q, {}, toRgba(scale(p.skin, 0.80f), 0.12f));
      }
    }
    triangulateGrid(av.neck.firstVertex, ring, seg);
    av.neck.vertexCount = static_cast<uint32_t>(mesh.vertexCount()) - av.neck.firstVertex;

    // Shoulders and chest: a wide flattened ellipsoid in a shirt colour.
    const Vec3 sc{0, chinY - 12.5f, -2.5f};
    const Vec3 sr{18.0f, 7.5f, 9.0f};
    auto splace = [sc, sr](float a, float b) {
      return sc + Vec3{sr.x * std::sin(a) * std::sin(b), sr.y * std::cos(a), sr.z * std::sin(a) * std::cos(b)};
    };
    const Rgb shirt = p.shirt;
    auto scol = [shirt](float a, float) { return toRgba(scale(shirt, 0.9f + 0.1f * std::cos(a)), 0.08f); };
    av.shoulders.firstVertex = addSphere(20, 40, {}, splace, scol, false);
    av.shoulders.vertexCount = static_cast<uint32_t>(mesh.vertexCount()) - av.shoulders.firstVertex;
  }

  // ---- feature points ------------------------------------------------------------------
  int nearestHead(float x, float y, Side mouth = Side::Shared, Side eye = Side::Shared) const {
    auto pos = mesh.positions();
    int best = -1;
    float bd = 1e30f;
    for (int v = static_cast<int>(av.head.firstVertex); v < headEnd; ++v) {
      size_t i = static_cast<size_t>(v) - av.head.firstVertex;
      if (baseZ0[i] < 0.3f) continue;
      if (mouth != Side::Shared && mouthSide[i] != mouth) continue;
      if (eye != Side::Shared && eyeSide[i] != eye) continue;
      Vec3 q = pos[static_cast<size_t>(v)];
      float d = (q.x - x) * (q.x - x) + (q.y - y) * (q.y - y);
      if (d < bd) {
        bd = d;
        best = v;
      }
    }
    return best;
  }
  // The upper or lower copy of the slit vertex on `row` nearest to x.
  int slitVertex(int row, float x, bool upper) const {
    auto pos = mesh.positions();
    int best = -1;
    float bd = 1e30f;
    for (int c = 0; c < cols; ++c) {
      int v = gid(row, c);
      if (baseZ0[static_cast<size_t>(v) - av.head.firstVertex] < 0.3f) continue;
      float d = std::fabs(pos[static_cast<size_t>(v)].x - x);
      if (d < bd) {
        bd = d;
        best = c;
      }
    }
    return upper ? gid(row, best) : lid(row, best);
  }
  int nearestIn(MeshPart part, Vec3 target) const {
    auto pos = mesh.positions();
    int best = -1;
    float bd = 1e30f;
    for (uint32_t v = part.firstVertex; v < part.firstVertex + part.vertexCount; ++v) {
      Vec3 d = pos[v] - target;
      if (dot(d, d) < bd) {
        bd = dot(d, d);
        best = static_cast<int>(v);
      }
    }
    return best;
  }
  void setFdp(int g, int i, int vertex) {
    size_t k = static_cast<size_t>(fdpDenseIndex({static_cast<uint8_t>(g), static_cast<uint8_t>(i)}));
    av.fdpVertex[k] = vertex;
    av.fdpNeutral[k] = vertex >= 0 ? mesh.positions()[static_cast<size_t>(vertex)] : Vec3{};
  }
  void setFdpPoint(int g, int i, Vec3 q) {
    size_t k = static_cast<size_t>(fdpDenseIndex({static_cast<uint8_t>(g), static_cast<uint8_t>(i)}));
    av.fdpVertex[k] = -1;
    av.fdpNeutral[k] = q;
  }

  void placeFdps() {
    av.fdpVertex.fill(-1);
    const float ex = 0.5f * p.eyeSeparation;
    const float mc = mouthCornerX, mw4 = 0.5f * mouthCornerX;
    // Group 2: chin, jaw and the inner lip contour.
    setFdp(2, 1, nearestHead(0, chinY));
    setFdp(2, 2, slitVertex(mouthRow, 0, true));
    setFdp(2, 3, slitVertex(mouthRow, 0, false));
    setFdp(2, 4, nearestHead(mc, mouthY));
    setFdp(2, 5, nearestHead(-mc, mouthY));
    setFdp(2, 6, slitVertex(mouthRow, mw4, true));
    setFdp(2, 7, slitVertex(mouthRow, -mw4, true));
    setFdp(2, 8, slitVertex(mouthRow, mw4, false));
    setFdp(2, 9, slitVertex(mouthRow, -mw4, false));
    setFdp(2, 10, nearestHead(0, chinY + 1.2f));
    setFdp(2, 11, nearestHead(1.8f, chinY + 0.5f));
    setFdp(2, 12, nearestHead(-1.8f, chinY + 0.5f));
    setFdp(2, 13, nearestHead(4.6f, mouthY - 1.0f));
    setFdp(2, 14, nearestHead(-4.6f, mouthY - 1.0f));
    // Group 3: eyes. Odd = left (+x), even = right.
    for (int e = 0; e < 2; ++e) {
      const float cx = e == 0 ? ex : -ex;
      const float xin = eyeInX[static_cast<size_t>(e)], xout = eyeOutX[static_cast<size_t>(e)];
      setFdp(3, 1 + e, slitVertex(eyeRow, cx, true));
      setFdp(3, 3 + e, slitVertex(eyeRow, cx, false));
      setFdp(3, 5 + e, nearestIn(av.eyes[e], av.eyeCentre[e] + Vec3{0, 0, eyeR}));
      setFdp(3, 7 + e, nearestHead(xout, slitY));
      setFdp(3, 9 + e, nearestHead(xin + 0.75f * (xout - xin), slitY - 0.6f * hl0, Side::Shared, Side::Lower));
      setFdp(3, 11 + e, nearestHead(xin, slitY));
      setFdp(3, 13 + e, nearestHead(cx, slitY + hu0 + 0.5f, Side::Shared, Side::Upper));
    }
    // Group 4: eyebrows (inner, middle, outer).
    for (int e = 0; e < 2; ++e) {
      const float s = e == 0 ? 1.0f : -1.0f;
      const float bx0 = ex - 0.5f * p.eyeWidth - 0.25f;
      setFdp(4, 1 + e, nearestHead(s * (bx0 + 0.2f), eyeY + p.browHeight + 0.05f));
      setFdp(4, 3 + e, nearestHead(s * (bx0 + 0.5f * (p.eyeWidth + 1.2f)), eyeY + p.browHeight + 0.2f));
      setFdp(4, 5 + e, nearestHead(s * (bx0 + 0.97f * (p.eyeWidth + 1.2f)), eyeY + p.browHeight - 0.3f));
    }
    // Group 5: cheeks and cheekbones.
    setFdp(5, 1, nearestHead(3.9f, mouthY + 0.6f));
    setFdp(5, 2, nearestHead(-3.9f, mouthY + 0.6f));
    setFdp(5, 3, nearestHead(3.5f, eyeY - 2.0f));
    setFdp(5, 4, nearestHead(-3.5f, eyeY - 2.0f));
    // Group 6: tongue.
    const MeshPart tg = av.tongue;
    float tzMax = -1e9f, txMax = -1e9f, txMin = 1e9f;
    int tip = -1, left = -1, right = -1;
    for (uint32_t v = tg.firstVertex; v < tg.firstVertex + tg.vertexCount; ++v) {
      Vec3 q = mesh.positions()[v];
      if (q.z > tzMax) {
        tzMax = q.z;
        tip = static_cast<int>(v);
      }
      if (q.x > txMax) {
        txMax = q.x;
        left = static_cast<int>(v);
      }
      if (q.x < txMin) {
        txMin = q.x;
        right = static_cast<int>(v);
      }
    }
    setFdp(6, 1, tip);
    setFdp(6, 2, nearestIn(tg, Vec3{0, mouthY - 0.8f, teethFrontZ - 1.35f}));
    setFdp(6, 3, left);
    setFdp(6, 4, right);
    // Group 7: head rotation centre (top of the spine), not a vertex.
    av.tables.headPivot = {0, chinY - 0.5f, -2.0f};
    setFdpPoint(7, 1, av.tables.headPivot);
    // Group 8: outer lip contour.
    const float upH = 0.62f * p.lipFullness, loH = 0.78f * p.lipFullness;
    setFdp(8, 1, nearestHead(0, mouthY + upH - 0.05f, Side::Upper));
    setFdp(8, 2, nearestHead(0, mouthY - loH, Side::Lower));
    // Outer corners: the first shared vertex beyond the slit corners.
    setFdp(8, 3, nearestHead(mc + 0.12f, mouthY));
    setFdp(8, 4, nearestHead(-mc - 0.12f, mouthY));
    setFdp(8, 5, nearestHead(mw4, mouthY + upH * 0.85f, Side::Upper));
    setFdp(8, 6, nearestHead(-mw4, mouthY + upH * 0.85f, Side::Upper));
    setFdp(8, 7, nearestHead(mw4, mouthY - loH * 0.85f, Side::Lower));
    setFdp(8, 8, nearestHead(-mw4, mouthY - loH * 0.85f, Side::Lower));
    setFdp(8, 9, nearestHead(0.5f, mouthY + upH + 0.02f, Side::Upper));
    setFdp(8, 10, nearestHead(-0.5f, mouthY + upH + 0.02f, Side::Upper));
    // Group 9: nose.
    const float nw = p.noseWidth;
    setFdp(9, 1, nearestHead(1.3f * nw, noseBottomY + 0.35f));
    setFdp(9, 2, nearestHead(-1.3f * nw, noseBottomY + 0.35f));
    setFdp(9, 3, nearestHead(0, noseBottomY + 0.55f));
    setFdp(9, 4, nearestHead(0.6f * nw, noseBottomY + 0.1f));
    setFdp(9, 5, nearestHead(-0.6f * nw, noseBottomY + 0.1f));
    setFdp(9, 6, nearestHead(0.5f * nw, eyeY - 0.5f));
    setFdp(9, 7, nearestHead(-0.5f * nw, eyeY - 0.5f));
    setFdp(9, 8, nearestHead(0, noseBottomY + 1.5f));
    setFdp(9, 9, nearestHead(0.25f, noseBottomY + 0.05f));
    setFdp(9, 10, nearestHead(-0.25f, noseBottomY + 0.05f));
    setFdp(9, 11, nearestHead(0, eyeY - 1.5f));
    setFdp(9, 12, nearestHead(0, eyeY + 0.6f));
    setFdp(9, 13, nearestHead(0.8f, eyeY - 2.2f));
    setFdp(9, 14, nearestHead(-0.8f, eyeY - 2.2f));
    setFdp(9, 15, nearestHead(0, noseBottomY));
    // Group 10: ears and the face contour.
    const MeshPart earL{av.ears.firstVertex, av.ears.vertexCount / 2};
    const MeshPart earR{av.ears.firstVertex + av.ears.vertexCount / 2, av.ears.vertexCount / 2};
    const float w = p.headHalfWidth * widthScale(eyeY - 1.5f);
    setFdp(10, 1, nearestIn(earL, {w + 0.5f, eyeY + 1.4f, -0.9f}));
    setFdp(10, 2, nearestIn(earR, {-w - 0.5f, eyeY + 1.4f, -0.9f}));
    setFdp(10, 3, nearestIn(earL, {w + 1.0f, eyeY - 1.6f, -1.5f}));
    setFdp(10, 4, nearestIn(earR, {-w - 1.0f, eyeY - 1.6f, -1.5f}));
    setFdp(10, 5, nearestIn(earL, {w + 0.5f, eyeY - 4.4f, -0.9f}));
    setFdp(10, 6, nearestIn(earR, {-w - 0.5f, eyeY - 4.4f, -0.9f}));
    setFdp(10, 7, nearestHead(w - 0.6f, eyeY));
    setFdp(10, 8, nearestHead(-w + 0.6f, eyeY));
    setFdp(10, 9, nearestHead(0.8f * w, mouthY));
    setFdp(10, 10, nearestHead(-0.8f * w, mouthY));
    // Group 11: hairline and head top.
    setFdp(11, 1, nearestHead(0, eyeY + p.hairline));
    setFdp(11, 2, nearestHead(2.5f, eyeY + p.hairline - 0.15f));
    setFdp(11, 3, nearestHead(-2.5f, eyeY + p.hairline - 0.15f));
    setFdpPoint(11, 4, {0, p.headHalfHeight + p.hairVolume, 0});
    setFdp(11, 5, nearestHead(w * 0.75f, eyeY + 3.5f));
    setFdp(11, 6, nearestHead(-w * 0.75f, eyeY + 3.5f));
  }

  Vec3 fdp(int g, int i) const {
    return av.fdpNeutral[static_cast<size_t>(fdpDenseIndex({static_cast<uint8_t>(g), static_cast<uint8_t>(i)}))];
  }

  // ---- FaceDefTables -------------------------------------------------------------------
  // Builds a linear FaceDefMesh from a weight field over the head vertices (and optionally
  // other parts), normalised so that the FAP's own feature point has weight 1.
  void linearTable(int fap, const std::function<float(int v, Vec3 q, size_t i)>& weight, Vec3 dir,
                   std::vector<MeshPart> parts = {}, float partWeight = 1.0f) {
    FaceDefTable& t = av.tables.byFap[static_cast<size_t>(fap)];
    t.fap = fap;
    const FapInfo& info = fapInfo(fap);
    const int fv = av.fdpVertexOf(info.fdp);
    auto pos = mesh.positions();
    float norm = 1.0f;
    if (fv >= 0 && fv >= static_cast<int>(av.head.firstVertex) && fv < headEnd) {
      float wf = weight(fv, pos[static_cast<size_t>(fv)], static_cast<size_t>(fv) - av.head.firstVertex);
      if (wf > 1e-4f) norm = 1.0f / wf;
    }
    FaceDefMesh m;
    m.borders = {-2000.0f, 0.0f, 2000.0f};
    for (int v = static_cast<int>(av.head.firstVertex); v < headEnd; ++v) {
      size_t i = static_cast<size_t>(v) - av.head.firstVertex;
      float w = weight(v, pos[static_cast<size_t>(v)], i) * norm;
      if (w < 0.004f) continue;
      m.vertices.push_back(static_cast<Index>(v));
      m.displacements.push_back(dir * w);
      m.displacements.push_back(dir * w);
    }
    for (const MeshPart& part : parts)
      for (uint32_t v = part.firstVertex; v < part.firstVertex + part.vertexCount; ++v) {
        m.vertices.push_back(static_cast<Index>(v));
        m.displacements.push_back(dir * partWeight);
        m.displacements.push_back(dir * partWeight);
      }
    t.meshes.push_back(std::move(m));
  }

  // Adds a depth component to FAP `fap`'s table: the skin around `centre` moves toward the
  // viewer by `amount` per unit of the FAP (a bulge for + values, a hollow for - values).
  // The FAP's own feature point keeps its pure + direction.
  void addBulge(int fap, Vec3 centre, float sigma, float amount) {
    FaceDefMesh& m = av.tables.byFap[static_cast<size_t>(fap)].meshes.front();
    const size_t nI = m.intervals();
    const int fv = av.fdpVertexOf(fapInfo(fap).fdp);
    auto pos = mesh.positions();
    std::vector<int> entry(static_cast<size_t>(headEnd), -1);
    for (size_t e = 0; e < m.vertices.size(); ++e)
      if (m.vertices[e] < headEnd) entry[m.vertices[e]] = static_cast<int>(e);
    for (int v = static_cast<int>(av.head.firstVertex); v < headEnd; ++v) {
      if (v == fv) continue;
      const size_t i = static_cast<size_t>(v) - av.head.firstVertex;
      const Vec3 q = pos[static_cast<size_t>(v)];
      const float w = amount * gauss(q.x - centre.x, sigma, q.y - centre.y, sigma) * frontWeight(baseZ0[i]);
      if (w < 0.004f) continue;
      if (entry[static_cast<size_t>(v)] < 0) {
        entry[static_cast<size_t>(v)] = static_cast<int>(m.vertices.size());
        m.vertices.push_back(static_cast<Index>(v));
        for (size_t k = 0; k < nI; ++k) m.displacements.push_back({});
      }
      for (size_t k = 0; k < nI; ++k)
        m.displacements[static_cast<size_t>(entry[static_cast<size_t>(v)]) * nI + k].z += w;
    }
  }

  std::function<float(int, Vec3, size_t)> blob(Vec3 c, float sx, float syUp, float syDown, Side mouth = Side::Shared,
                                               Side eye = Side::Shared, int eyeIdx = -1) {
    return [=, this](int, Vec3 q, size_t i) {
      if (mouth != Side::Shared && mouthSide[i] != mouth && mouthSide[i] != Side::Shared) return 0.0f;
      if (eye != Side::Shared) {
        if (eyeIdx >= 0 && eyeOf[i] != eyeIdx) return 0.0f;
        if (eyeSide[i] != eye && eyeSide[i] != Side::Shared) return 0.0f;
      }
      float dy = q.y - c.y;
      return gauss(q.x - c.x, sx, dy, dy > 0 ? syUp : syDown) * frontWeight(baseZ0[i]);
    };
  }

  // The jaw region: everything below the lip line, inside the jaw, fading to the neck.
  float jawWeight(Vec3 q, size_t i) const {
    if (mouthSide[i] == Side::Upper) return 0.0f;
    float below = mouthY - q.y;
    if (below < -0.01f) return 0.0f;
    float across = 1.0f - smoothstep(3.2f, 6.2f, std::fabs(q.x));
    float jaw = across * (1.0f - smoothstep(chinY - 0.5f, chinY - 3.5f, q.y));
    float lip = lipProfile(q.x);
    float ramp = smoothstep(0.0f, 1.6f, below);
    float w = lip * (1 - ramp) + jaw * ramp;
    if (mouthSide[i] == Side::Shared && below < 0.01f) w = lip;  // slit corners and beyond: 0
    // Side of the face behind the cheeks stays put.
    return w * smoothstep(0.2f, 0.6f, baseZ0[i]);
  }

  // Eyelid FAPs follow the eyeball: piecewise-linear over intervals, each vertex sliding on
  // the skin surface (which hugs the eyeball) as it moves vertically.
  void eyelidTable(int fap, int eye, bool upper) {
    FaceDefTable& t = av.tables.byFap[static_cast<size_t>(fap)];
    t.fap = fap;
    FaceDefMesh m;
    m.borders = {-600.0f, -300.0f, 0.0f, 256.0f, 512.0f, 768.0f, 1024.0f, 1280.0f};
    const size_t nI = m.borders.size() - 1;
    const float irisd = av.fapu.irisd;
    // The opening measured at the feature points: the lid edges meet at 1024 in every column.
    const float irisd0 = 1024.0f * irisd;
    auto pos = mesh.positions();
    const float dirY = upper ? -1.0f : 1.0f;
    for (int v = static_cast<int>(av.head.firstVertex); v < headEnd; ++v) {
      size_t i = static_cast<size_t>(v) - av.head.firstVertex;
      if (eyeOf[i] != eye) continue;
      Side want = upper ? Side::Upper : Side::Lower;
      if (eyeSide[i] != want) continue;
      Vec3 q = pos[static_cast<size_t>(v)];
      // Weight: the full opening at this column at the lid edge, fading toward the crease
      // (upper) or the cheek (lower).
      float open = lidOpening(q.x, eye, true) + lidOpening(q.x, eye, false);
      float edgeY = upper ? slitY + lidOpening(q.x, eye, true) : slitY - lidOpening(q.x, eye, false);
      float d = upper ? q.y - edgeY : edgeY - q.y;
      if (d < -0.01f) continue;
      float reach = upper ? 0.9f : 0.6f;
      float f = std::max(0.0f, 1.0f - d / reach);
      float w = (open / irisd0) * f * f;
      if (w < 0.004f) continue;
      m.vertices.push_back(static_cast<Index>(v));
      // Positions at each border, sliding on the surface; displacement per FAPU count.
      for (size_t k = 0; k < nI; ++k) {
        auto at = [&](float b) {
          float y = q.y + dirY * w * b * irisd;
          float z = surfaceZ(q.x, y) + (q.z - surfaceZ(q.x, q.y));
          return Vec3{q.x, y, z};
        };
        float b0 = m.borders[k], b1 = m.borders[k + 1];
        Vec3 dp = (at(b1) - at(b0)) * (1.0f / ((b1 - b0) * irisd));
        m.displacements.push_back(dp);
      }
    }
    t.meshes.push_back(std::move(m));
  }

  void buildTables() {
    auto dirOf = [](int fap) { return dirVector(fapInfo(fap).plusDir); };
    // 3 open_jaw, 14 thrust_jaw, 15 shift_jaw: the jaw region plus the lower teeth and tongue.
    auto jaw = [this](int, Vec3 q, size_t i) { return jawWeight(q, i); };
    const MeshPart lowerTeeth{lowerTeethFirst, lowerTeethCount};
    linearTable(3, jaw, dirOf(3), {lowerTeeth, av.tongue}, 0.95f);
    linearTable(14, jaw, dirOf(14), {lowerTeeth, av.tongue}, 0.95f);
    linearTable(15, jaw, dirOf(15), {lowerTeeth, av.tongue}, 0.95f);
    // Inner lip FAPs act near the lip line, on one lip.
    const float lipSx = 0.55f * mouthCornerX;
    linearTable(4, blob(fdp(2, 2), lipSx, 0.55f, 0.05f, Side::Upper), dirOf(4));
    linearTable(5, blob(fdp(2, 3), lipSx, 0.05f, 0.7f, Side::Lower), dirOf(5));
    linearTable(8, blob(fdp(2, 6), 0.45f * mouthCornerX, 0.55f, 0.05f, Side::Upper), dirOf(8));
    linearTable(9, blob(fdp(2, 7), 0.45f * mouthCornerX, 0.55f, 0.05f, Side::Upper), dirOf(9));
    linearTable(10, blob(fdp(2, 8), 0.45f * mouthCornerX, 0.05f, 0.7f, Side::Lower), dirOf(10));
    linearTable(11, blob(fdp(2, 9), 0.45f * mouthCornerX, 0.05f, 0.7f, Side::Lower), dirOf(11));
    // Lip corners: both lips and the cheek beside them.
    for (int f : {6, 12}) linearTable(f, blob(fdp(2, 4), 1.1f, 0.9f, 0.9f), dirOf(f));
    for (int f : {7, 13}) linearTable(f, blob(fdp(2, 5), 1.1f, 0.9f, 0.9f), dirOf(f));
    // Raising a lip corner (zygomaticus) bunches the cheek above and beside it and deepens
    // the nasolabial fold: the skin there comes forward.
    addBulge(12, fdp(2, 4) + Vec3{0.9f, 1.3f, 0}, 0.9f, 0.45f);
    addBulge(13, fdp(2, 5) + Vec3{-0.9f, 1.3f, 0}, 0.9f, 0.45f);
    linearTable(16, blob(fdp(2, 3), lipSx, 0.05f, 0.8f, Side::Lower), dirOf(16));
    linearTable(17, blob(fdp(2, 2), lipSx, 0.8f, 0.05f, Side::Upper), dirOf(17));
    linearTable(18, blob(fdp(2, 10), 1.4f, 0.8f, 0.9f, Side::Lower), dirOf(18));
    // Eyelids.
    eyelidTable(19, 0, true);
    eyelidTable(20, 1, true);
    eyelidTable(21, 0, false);
    eyelidTable(22, 1, false);
    // Eyeballs: yaw (+ = the face's left = +angle about y), pitch (+ = down = +angle about x).
    for (int e = 0; e < 2; ++e) {
      FaceDefTable& yaw = av.tables.byFap[static_cast<size_t>(23 + e)];
      yaw.fap = 23 + e;
      yaw.hasTransform = true;
      yaw.transform = {av.eyes[e].firstVertex, av.eyes[e].vertexCount, av.eyeCentre[e], {0, 1, 0}};
      FaceDefTable& pitch = av.tables.byFap[static_cast<size_t>(25 + e)];
      pitch.fap = 25 + e;
      pitch.hasTransform = true;
      pitch.transform = {av.eyes[e].firstVertex, av.eyes[e].vertexCount, av.eyeCentre[e], {1, 0, 0}};
      // Thrust: the whole eyeball forward.
      linearTable(27 + e, [](int, Vec3, size_t) { return 0.0f; }, dirOf(27 + e), {av.eyes[e]});
      // Pupil dilation: the pupil rim rings move outward on the eyeball (diameter grows by
      // value x IRISD, so each rim vertex moves half of it).
      FaceDefTable& dil = av.tables.byFap[static_cast<size_t>(29 + e)];
      dil.fap = 29 + e;
      FaceDefMesh m;
      m.borders = {-2000.0f, 0.0f, 2000.0f};
      auto pos = mesh.positions();
      for (uint32_t v = av.eyes[e].firstVertex; v < av.eyes[e].firstVertex + av.eyes[e].vertexCount; ++v) {
        Vec3 d = pos[v] - av.eyeCentre[e];
        float a = std::acos(std::clamp(d.z / eyeR, -1.0f, 1.0f));
        float w = 0;
        if (a > 1e-3f && a < irisAngle - 0.05f)
          w = (a <= pupilAngle + 0.02f) ? a / (pupilAngle + 0.02f)
                                        : (irisAngle - 0.05f - a) / (irisAngle - 0.05f - pupilAngle - 0.02f);
        if (w <= 0) continue;
        Vec3 radial = normalize(Vec3{d.x, d.y, 0});
        m.vertices.push_back(static_cast<Index>(v));
        m.displacements.push_back(radial * (0.5f * w));
        m.displacements.push_back(radial * (0.5f * w));
      }
      dil.meshes.push_back(std::move(m));
    }
    // Eyebrows: inner, middle, outer; squeeze moves the inner brow toward the nose.
    const int browFdp[6] = {1, 2, 3, 4, 5, 6};
    for (int k = 0; k < 6; ++k) {
      Vec3 c = fdp(4, browFdp[k]);
      linearTable(31 + k, blob(c, 0.9f, 1.6f, 0.55f, Side::Shared, Side::Upper), dirOf(31 + k));
    }
    linearTable(37, blob(fdp(4, 1), 1.1f, 1.4f, 0.6f, Side::Shared, Side::Upper), dirOf(37));
    linearTable(38, blob(fdp(4, 2), 1.1f, 1.4f, 0.6f, Side::Shared, Side::Upper), dirOf(38));
    // Cheeks.
    linearTable(39, blob(fdp(5, 1), 1.5f, 1.5f, 1.5f), dirOf(39));
    linearTable(40, blob(fdp(5, 2), 1.5f, 1.5f, 1.5f), dirOf(40));
    linearTable(41, blob(fdp(5, 3), 1.4f, 0.9f, 1.4f), dirOf(41));
    linearTable(42, blob(fdp(5, 4), 1.4f, 0.9f, 1.4f), dirOf(42));
    // Tongue: tip and body.
    auto tongueTable = [&](int fap, Vec3 centre, float radius, Vec3 dir) {
      FaceDefTable& t = av.tables.byFap[static_cast<size_t>(fap)];
      t.fap = fap;
      FaceDefMesh m;
      m.borders = {-2000.0f, 0.0f, 2000.0f};
      auto pos = mesh.positions();
      const int fv = av.fdpVertexOf(fapInfo(fap).fdp);
      for (uint32_t v = av.tongue.firstVertex; v < av.tongue.firstVertex + av.tongue.vertexCount; ++v) {
        Vec3 d = pos[v] - centre;
        float w = static_cast<int>(v) == fv ? 1.0f : std::exp(-dot(d, d) / (2 * radius * radius));
        if (w < 0.004f) continue;
        m.vertices.push_back(static_cast<Index>(v));
        m.displacements.push_back(dir * w);
        m.displacements.push_back(dir * w);
      }
      t.meshes.push_back(std::move(m));
    };
    tongueTable(43, fdp(6, 1), 0.8f, dirOf(43));
    tongueTable(44, fdp(6, 1), 0.8f, dirOf(44));
    tongueTable(45, fdp(6, 1), 0.8f, dirOf(45));
    tongueTable(46, fdp(6, 2), 1.2f, dirOf(46));
    {
      // 47 tongue_roll: the sides rise by |x| x angle (small-angle rotation about the midline).
      FaceDefTable& t = av.tables.byFap[47];
      t.fap = 47;
      FaceDefMesh m;
      m.borders = {-2000.0f, 0.0f, 2000.0f};
      auto pos = mesh.positions();
      for (uint32_t v = av.tongue.firstVertex; v < av.tongue.firstVertex + av.tongue.vertexCount; ++v) {
        float ax = std::fabs(pos[v].x);
        if (ax < 0.05f) continue;
        m.vertices.push_back(static_cast<Index>(v));
        m.displacements.push_back({0, ax, 0});
        m.displacements.push_back({0, ax, 0});
      }
      t.meshes.push_back(std::move(m));
    }
    // 48-50: head rotation, applied as the head transform (FaceDefTables::headPivot).
    for (int f = 48; f <= 50; ++f) av.tables.byFap[static_cast<size_t>(f)].fap = f;
    // Outer lip contour.
    linearTable(51, blob(fdp(8, 1), lipSx, 0.5f, 0.35f, Side::Upper), dirOf(51));
    linearTable(52, blob(fdp(8, 2), lipSx, 0.35f, 0.6f, Side::Lower), dirOf(52));
    for (int f : {53, 59}) linearTable(f, blob(fdp(8, 3), 1.0f, 0.8f, 0.8f), dirOf(f));
    for (int f : {54, 60}) linearTable(f, blob(fdp(8, 4), 1.0f, 0.8f, 0.8f), dirOf(f));
    linearTable(55, blob(fdp(8, 5), 0.45f * mouthCornerX, 0.5f, 0.35f, Side::Upper), dirOf(55));
    linearTable(56, blob(fdp(8, 6), 0.45f * mouthCornerX, 0.5f, 0.35f, Side::Upper), dirOf(56));
    linearTable(57, blob(fdp(8, 7), 0.45f * mouthCornerX, 0.35f, 0.6f, Side::Lower), dirOf(57));
    linearTable(58, blob(fdp(8, 8), 0.45f * mouthCornerX, 0.35f, 0.6f, Side::Lower), dirOf(58));
    // Nose.
    linearTable(61, blob(fdp(9, 1), 0.5f, 0.6f, 0.4f), dirOf(61));
    linearTable(62, blob(fdp(9, 2), 0.5f, 0.6f, 0.4f), dirOf(62));
    linearTable(63, blob(fdp(9, 3), 1.0f, 0.9f, 0.5f, Side::Upper), dirOf(63));
    linearTable(64, blob(fdp(9, 3), 0.8f, 1.2f, 0.5f, Side::Upper), dirOf(64));
    // Ears: each ear as a whole.
    const MeshPart earL{av.ears.firstVertex, av.ears.vertexCount / 2};
    const MeshPart earR{av.ears.firstVertex + av.ears.vertexCount / 2, av.ears.vertexCount / 2};
    auto none = [](int, Vec3, size_t) { return 0.0f; };
    linearTable(65, none, dirOf(65), {earL});
    linearTable(66, none, dirOf(66), {earR});
    linearTable(67, none, dirOf(67), {earL});
    linearTable(68, none, dirOf(68), {earR});
  }
};

}  // namespace

Vec3 Avatar::fdpPosition(FdpId id) const {
  const int k = fdpDenseIndex(id);
  if (k < 0) return {};
  const int v = fdpVertex[static_cast<size_t>(k)];
  return v >= 0 ? mesh.positions()[static_cast<size_t>(v)] : fdpNeutral[static_cast<size_t>(k)];
}

Avatar buildAvatar(const AvatarParams& p) {
  Avatar av;
  av.params = p;
  av.mesh = Mesh(60000, 360000);
  Builder b(p, av);
  b.landmarks();
  b.buildHead();
  b.buildEyes();
  b.buildMouthParts();
  b.buildEarsNeck();
  b.colourHead();
  b.placeFdps();
  for (int k = 0; k < kNumFdps; ++k)
    if (av.fdpVertex[static_cast<size_t>(k)] < 0 && !(allFdps()[static_cast<size_t>(k)] == FdpId{7, 1}) &&
        !(allFdps()[static_cast<size_t>(k)] == FdpId{11, 4}))
      throw std::logic_error("avatar: feature point without a vertex");
  FapuPoints fp{b.fdp(3, 1),  b.fdp(3, 3), b.fdp(3, 5), b.fdp(3, 6),
                b.fdp(9, 15), b.fdp(2, 2), b.fdp(8, 3), b.fdp(8, 4)};
  av.fapu = computeFapu(fp);
  b.buildTables();
  av.mesh.finish();
  return av;
}

}  // namespace eriface

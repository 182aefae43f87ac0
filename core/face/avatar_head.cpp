// The head: the (latitude, longitude) grid, rows denser over the face and exactly on the eye
// slit and the lip line, where the slit columns get a lower copy so the lids and lips can
// part; the hair layer over the skull; the skin's colours.
#include <array>

#include "face/avatar_build.hpp"

namespace eriface::avatar_build {

std::vector<float> HeadGrid::rowAngles(const FaceShape& shape) {
  const AvatarParams& p = shape.p;
  // At most 201 x 240 grid vertices: with the other parts the mesh stays within its 16-bit
  // indices and its capacity (Mesh(60000, ...)).
  rows = std::clamp(p.headRows, 40, 200);
  std::vector<float> g(static_cast<size_t>(rows + 1));
  const float k = 0.62f;  // rows denser near the middle (s = 0.5, the face)
  for (int r = 0; r <= rows; ++r) {
    float s = static_cast<float>(r) / rows;
    g[static_cast<size_t>(r)] = kPi * (s + k * std::sin(2 * kPi * s) / (2 * kPi));
  }
  auto phiOf = [&](float y) { return std::acos(std::clamp(y / p.headHalfHeight, -1.0f, 1.0f)); };
  float pe = phiOf(shape.slitY), pm = phiOf(shape.mouthY);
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

std::vector<float> HeadGrid::colAngles(const FaceShape& shape) {
  const AvatarParams& p = shape.p;
  cols = std::clamp(p.headCols, 48, 240) / 4 * 4;
  std::vector<float> t(static_cast<size_t>(cols));
  const float k = 0.62f;
  for (int c = 0; c < cols; ++c) {
    float s = -1.0f + 2.0f * static_cast<float>(c) / cols;  // [-1, 1)
    t[static_cast<size_t>(c)] = kPi * (s - k * std::sin(kPi * s) / kPi);
  }
  return t;
}

void HeadGrid::build(FaceShape& shape, Avatar& av) {
  const AvatarParams& p = shape.p;
  Mesh& mesh = av.mesh;
  auto phis = rowAngles(shape);
  auto thetas = colAngles(shape);
  const size_t n = static_cast<size_t>((rows + 1) * cols);
  grid.assign(n, -1);
  lowerCopy.assign(n, -1);
  av.head.firstVertex = static_cast<uint32_t>(mesh.vertexCount());
  first = av.head.firstVertex;

  // Actual slit corners: the columns whose base x lie inside the eye / mouth widths.
  const float ex = 0.5f * p.eyeSeparation;
  auto baseX = [&](int r, int c) {
    float ph = phis[static_cast<size_t>(r)], th = thetas[static_cast<size_t>(c)];
    float y = p.headHalfHeight * std::cos(ph);
    return p.headHalfWidth * shape.widthScale(y) * std::sin(ph) * std::sin(th);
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
  shape.eyeInX[0] = minX[0];
  shape.eyeOutX[0] = maxX[0];
  shape.eyeInX[1] = maxX[1];
  shape.eyeOutX[1] = minX[1];
  float mMax = 0;
  for (int c = 0; c < cols; ++c) {
    if (!frontCol(c)) continue;
    float xe = baseX(eyeRow, c);
    for (int e = 0; e < 2; ++e) {
      float lo = std::min(shape.eyeInX[static_cast<size_t>(e)], shape.eyeOutX[static_cast<size_t>(e)]);
      float hi = std::max(shape.eyeInX[static_cast<size_t>(e)], shape.eyeOutX[static_cast<size_t>(e)]);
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
      const float x0 = p.headHalfWidth * shape.widthScale(y0) * dx;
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
            if (std::fabs(x0 - cx) < 0.5f * p.eyeWidth + 1.2f && std::fabs(y0 - shape.eyeY) < 2.2f)
              whichEye = static_cast<int8_t>(e);
          }
          // Open the eyes: lift the upper lid, lower the lower lid, fading away from the slit.
          if (whichEye >= 0) {
            float d = r == eyeRow ? 0.0f : y0 - shape.slitY;
            if (es == Side::Upper && d >= 0) {
              float f = std::max(0.0f, 1.0f - d / 1.8f);
              y += shape.lidOpening(x0, whichEye, true) * f * f;
            } else if (es == Side::Lower && d <= 0) {
              float f = std::max(0.0f, 1.0f + d / 1.2f);
              y -= shape.lidOpening(x0, whichEye, false) * f * f;
            }
          }
        }
        float z;
        if (dz > 0) {
          z = shape.surfaceZ(x, y);
        } else {
          z = p.headHalfDepth * dz;
        }
        Vec3 pos{x, y, z};
        // Hair: a layer over the skull above the hairline and at the back.
        float hm = shape.hairMask(th, y0, 2.2f);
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

void HeadGrid::colour(const FaceShape& shape, Avatar& av) const {
  const AvatarParams& p = shape.p;
  Mesh& mesh = av.mesh;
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
    float fw = shape.frontWeight(dz);
    // Rosy cheeks, darker eye surroundings, shadowed nostrils.
    float blush = p.cheekBlush * gauss(std::fabs(q.x) - 3.6f, 1.3f, q.y - (shape.eyeY - 2.6f), 1.1f) * fw;
    c = mix(c, Rgb{0.80f, 0.40f, 0.38f}, blush);
    float socket = gauss(std::fabs(q.x) - ex, 1.5f, q.y - shape.eyeY, 1.0f) * fw;
    c = scale(c, 1.0f - 0.25f * socket);
    float nostril = gauss(std::fabs(q.x) - 0.55f * p.noseWidth, 0.28f, q.y - (shape.noseBottomY + 0.12f), 0.16f) * fw;
    c = scale(c, 1.0f - 0.75f * nostril);
    // Lips.
    if (fw > 0.5f) {
      float half = 0.5f * p.mouthWidth * 1.02f;
      float t = q.x / half;
      float across = std::max(0.0f, 1.0f - t * t);
      float bow = 0.06f * gauss(std::fabs(q.x) - 0.5f, 0.3f, 0, 1);  // cupid's bow
      float up = (0.62f * p.lipFullness) * std::sqrt(across) + bow;
      float down = (0.78f * p.lipFullness) * std::sqrt(across);
      float dy = q.y - shape.mouthY;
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
        float archY = shape.eyeY + p.browHeight + 0.35f * std::sin(kPi * std::min(1.0f, tc * 1.3f)) - 0.35f * tc;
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
      float xin = shape.eyeInX[static_cast<size_t>(e)], xout = shape.eyeOutX[static_cast<size_t>(e)];
      float tt = (q.x - xin) / (xout - xin);
      if (tt > -0.08f && tt < 1.12f) {
        float ttc = std::clamp(tt, 0.0f, 1.0f);
        float upperEdge = shape.slitY + shape.lidOpening(xin + ttc * (xout - xin), e, true);
        float lowerEdge = shape.slitY - shape.lidOpening(xin + ttc * (xout - xin), e, false);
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
    float hm = shape.hairMask((mesh.uvs()[static_cast<size_t>(v)].u - 0.5f) * 2 * kPi, q.y);
    if (hm > 0) {
      float strand = 0.85f + 0.3f * hashNoise(p.textureSeed + 11, static_cast<uint32_t>(v));
      c = mix(c, scale(p.hair, strand), std::clamp(hm * 1.2f, 0.0f, 1.0f));
      spec = 0.22f * (1 - hm) + 0.12f * hm;
    }
    col[static_cast<size_t>(v)] = toRgba(c, spec);
  }
}

}  // namespace eriface::avatar_build

// The parts beside the head: eyeballs (pupil, iris, limbal ring and sclera as rings of one
// sphere), the two rows of teeth, the dark mouth cavity and the tongue behind the lips, the
// ears, the neck and the shoulders.
#include <functional>

#include "face/avatar_build.hpp"

namespace eriface::avatar_build {
namespace {

class PartsBuilder {
 public:
  PartsBuilder(const FaceShape& s, Avatar& a) : shape(s), p(s.p), av(a), mesh(a.mesh) {}
  InnerParts build() {
    buildEyes();
    buildMouthParts();
    buildEarsNeck();
    return out;
  }

 private:
  const FaceShape& shape;
  const AvatarParams& p;
  Avatar& av;
  Mesh& mesh;
  InnerParts out;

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

  void buildEyes() {
    out.irisAngle = std::asin(std::min(0.99f, 0.5f * p.irisDiameter / shape.eyeR));
    out.pupilAngle = std::asin(std::min(0.99f, 0.5f * p.irisDiameter / 3.0f / shape.eyeR));
    const float e = 0.012f;
    std::vector<float> ring = {0.0f,
                               out.pupilAngle * 0.5f,
                               out.pupilAngle - e,
                               out.pupilAngle + e,
                               out.pupilAngle + (out.irisAngle - out.pupilAngle) * 0.45f,
                               out.irisAngle - 0.06f,
                               out.irisAngle - e,
                               out.irisAngle + e};
    const int extra = 18;
    for (int i = 1; i <= extra; ++i) ring.push_back(out.irisAngle + e + (kPi - out.irisAngle - e) * i / extra);
    const int rings = static_cast<int>(ring.size()) - 1;
    for (int k = 0; k < 2; ++k) {
      const Vec3 c = av.eyeCentre[k];
      const float R = shape.eyeR;
      auto place = [c, R](float a, float b) {
        // Pole toward +z.
        return c + Vec3{R * std::sin(a) * std::cos(b), R * std::sin(a) * std::sin(b), R * std::cos(a)};
      };
      const float pa = out.pupilAngle, ia = out.irisAngle;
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

  void buildMouthParts() {
    // Front of the teeth: behind the lip line.
    const float lipZ = shape.surfaceZ(0, shape.mouthY);
    out.teethFrontZ = lipZ - 0.45f;
    const float halfW = 0.5f * p.mouthWidth * 0.82f;
    const int n = 48;
    auto arcZ = [&](float x) { return out.teethFrontZ - 1.25f * (x / halfW) * (x / halfW); };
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
    addStrip(shape.mouthY + 0.95f, shape.mouthY - 0.08f, 0.0f, upperFirst);
    addStrip(shape.mouthY - 0.02f, shape.mouthY - 0.95f, -0.12f, lowerFirst);
    av.teeth.firstVertex = upperFirst;
    av.teeth.vertexCount = static_cast<uint32_t>(mesh.vertexCount()) - upperFirst;
    out.lowerTeethFirst = lowerFirst;
    out.lowerTeethCount = static_cast<uint32_t>(mesh.vertexCount()) - lowerFirst;

    // Mouth cavity: an inward-facing dark ellipsoid behind the lips.
    const Vec3 cc{0, shape.mouthY - 0.6f, out.teethFrontZ - 1.7f};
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
    const Vec3 tc{0, shape.mouthY - 1.25f, out.teethFrontZ - 1.35f};
    const Vec3 tr{0.5f * p.mouthWidth * 0.62f, 0.45f, 1.2f};
    auto tplace = [tc, tr](float a, float b) {
      return tc + Vec3{tr.x * std::sin(a) * std::cos(b), tr.y * std::sin(a) * std::sin(b), tr.z * std::cos(a)};
    };
    auto tcol = [](float, float) { return toRgba(Rgb{0.62f, 0.26f, 0.27f}, 0.4f); };
    av.tongue.firstVertex = addSphere(12, 24, {}, tplace, tcol, false);
    av.tongue.vertexCount = static_cast<uint32_t>(mesh.vertexCount()) - av.tongue.firstVertex;
  }

  void buildEarsNeck() {
    av.ears.firstVertex = static_cast<uint32_t>(mesh.vertexCount());
    for (int s = 0; s < 2; ++s) {
      const float sx = s == 0 ? 1.0f : -1.0f;
      const float w = p.headHalfWidth * shape.widthScale(shape.eyeY - 1.5f);
      const Vec3 c{sx * (w - 0.1f), shape.eyeY - 1.6f, -0.9f};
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
      float y = shape.chinY + 2.5f - (18.0f * i) / ring;
      float r = 5.0f + 1.6f * smoothstep(shape.chinY - 4.0f, shape.chinY - 14.0f, y);
      for (int j = 0; j <= seg; ++j) {
        float b = 2 * kPi * j / seg;
        Vec3 q{r * std::sin(b) * 1.05f, y, -1.4f + r * std::cos(b) * 0.9f};
        mesh.addVertex(q, {}, toRgba(scale(p.skin, 0.80f), 0.12f));
      }
    }
    triangulateGrid(av.neck.firstVertex, ring, seg);
    av.neck.vertexCount = static_cast<uint32_t>(mesh.vertexCount()) - av.neck.firstVertex;

    // Shoulders and chest: a wide flattened ellipsoid in a shirt colour.
    const Vec3 sc{0, shape.chinY - 12.5f, -2.5f};
    const Vec3 sr{18.0f, 7.5f, 9.0f};
    auto splace = [sc, sr](float a, float b) {
      return sc + Vec3{sr.x * std::sin(a) * std::sin(b), sr.y * std::cos(a), sr.z * std::sin(a) * std::cos(b)};
    };
    const Rgb shirt = p.shirt;
    auto scol = [shirt](float a, float) { return toRgba(scale(shirt, 0.9f + 0.1f * std::cos(a)), 0.08f); };
    av.shoulders.firstVertex = addSphere(20, 40, {}, splace, scol, false);
    av.shoulders.vertexCount = static_cast<uint32_t>(mesh.vertexCount()) - av.shoulders.firstVertex;
  }
};

}  // namespace

InnerParts buildParts(const FaceShape& shape, Avatar& av) { return PartsBuilder(shape, av).build(); }

}  // namespace eriface::avatar_build

// The feature-point rig: welding, geodesic fields, slit sides, eyeballs and the jaw's parts.
#include "face/point_rig.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <numeric>
#include <queue>
#include <tuple>
#include <unordered_map>

#include "fap/expressions.hpp"
#include "fap/fap_table.hpp"
#include "util/mat.hpp"

namespace eriface {
namespace {

float length(Vec3 v) { return std::sqrt(dot(v, v)); }

std::string name(FdpId id) { return std::to_string(id.group) + "." + std::to_string(id.index); }

// The given points by dense FDP index.
struct PointSet {
  std::array<bool, kNumFdps> has{};
  std::array<Vec3, kNumFdps> at{};
  explicit PointSet(std::span<const FeaturePoint> points) {
    for (const FeaturePoint& p : points) {
      const int d = fdpDenseIndex(p.id);
      if (d < 0) throw PointRigError("feature point " + name(p.id) + " is not an MPEG-4 feature point");
      has[static_cast<size_t>(d)] = true;
      at[static_cast<size_t>(d)] = p.position;
    }
  }
  bool given(int g, int i) const { return has[static_cast<size_t>(fdpDenseIndex({uint8_t(g), uint8_t(i)}))]; }
  Vec3 operator()(int g, int i) const { return at[static_cast<size_t>(fdpDenseIndex({uint8_t(g), uint8_t(i)}))]; }
};

// The vertices welded where they share a position (to a millionth of the mesh's size) and
// face the same way: the copies a texture seam makes are one vertex of the surface, the
// upper and the lower lip of a closed mouth that touch are not.
std::vector<uint32_t> weld(std::span<const Vec3> pos, std::span<const Vec3> nrm, uint32_t& count) {
  Vec3 lo = pos[0], hi = pos[0];
  for (const Vec3& p : pos) {
    lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
    hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
  }
  const float eps = std::max(length(hi - lo) * 1e-6f, 1e-9f);
  using Key = std::tuple<int64_t, int64_t, int64_t>;
  auto key = [&](uint32_t v) {
    const Vec3 p = pos[v];
    return Key{std::llround(p.x / eps), std::llround(p.y / eps), std::llround(p.z / eps)};
  };
  std::vector<uint32_t> order(pos.size());
  std::iota(order.begin(), order.end(), 0u);
  std::sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) { return key(a) < key(b); });
  std::vector<uint32_t> id(pos.size());
  count = 0;
  for (size_t first = 0; first < order.size();) {
    size_t end = first + 1;
    while (end < order.size() && key(order[end]) == key(order[first])) ++end;
    // Within one position: the same id as the first earlier copy facing within 60 degrees.
    for (size_t k = first; k < end; ++k) {
      size_t same = k;
      for (size_t j = first; j < k && same == k; ++j)
        if (dot(nrm[order[k]], nrm[order[j]]) > 0.5f) same = j;
      id[order[k]] = same == k ? count++ : id[order[same]];
    }
    first = end;
  }
  return id;
}

// The welded surface as a graph (compressed rows), its components, and bounded Dijkstra.
struct Surface {
  std::vector<uint32_t> weldOf, start, next;
  std::vector<float> len;
  std::vector<uint32_t> component;  // per welded vertex
  std::vector<uint32_t> componentSize;
  std::vector<Vec3> at;  // per welded vertex

  Surface(std::span<const Vec3> pos, std::span<const Vec3> nrm, std::span<const uint32_t> tri) {
    uint32_t n = 0;
    weldOf = weld(pos, nrm, n);
    at.resize(n);
    for (size_t v = 0; v < pos.size(); ++v) at[weldOf[v]] = pos[v];
    std::vector<std::pair<uint32_t, uint32_t>> edges;
    edges.reserve(tri.size() * 2);
    for (size_t t = 0; t + 2 < tri.size(); t += 3)
      for (int k = 0; k < 3; ++k) {
        const uint32_t a = weldOf[tri[t + static_cast<size_t>(k)]],
                       b = weldOf[tri[t + static_cast<size_t>((k + 1) % 3)]];
        if (a == b) continue;
        edges.emplace_back(a, b);
        edges.emplace_back(b, a);
      }
    std::sort(edges.begin(), edges.end());
    edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
    start.assign(n + 1, 0);
    for (const auto& e : edges) ++start[e.first + 1];
    for (uint32_t i = 0; i < n; ++i) start[i + 1] += start[i];
    next.resize(edges.size());
    len.resize(edges.size());
    for (size_t k = 0; k < edges.size(); ++k) {
      next[k] = edges[k].second;
      len[k] = length(at[edges[k].second] - at[edges[k].first]);
    }
    labelComponents(n);
  }

  void labelComponents(uint32_t n) {
    component.assign(n, UINT32_MAX);
    std::vector<uint32_t> stack;
    for (uint32_t s = 0; s < n; ++s) {
      if (component[s] != UINT32_MAX) continue;
      const auto c = static_cast<uint32_t>(componentSize.size());
      componentSize.push_back(0);
      stack.push_back(s);
      component[s] = c;
      while (!stack.empty()) {
        const uint32_t v = stack.back();
        stack.pop_back();
        ++componentSize[c];
        for (uint32_t k = start[v]; k < start[v + 1]; ++k)
          if (component[next[k]] == UINT32_MAX) {
            component[next[k]] = c;
            stack.push_back(next[k]);
          }
      }
    }
  }

  // Geodesic distance (along edges) from `from` to every welded vertex within `limit`;
  // the others are infinite.
  std::vector<float> distances(uint32_t from, float limit) const {
    std::vector<float> d(at.size(), std::numeric_limits<float>::infinity());
    using Item = std::pair<float, uint32_t>;
    std::priority_queue<Item, std::vector<Item>, std::greater<>> q;
    d[from] = 0;
    q.emplace(0.0f, from);
    while (!q.empty()) {
      const auto [dv, v] = q.top();
      q.pop();
      if (dv > d[v]) continue;
      for (uint32_t k = start[v]; k < start[v + 1]; ++k) {
        const float nd = dv + len[k];
        if (nd < d[next[k]] && nd <= limit) {
          d[next[k]] = nd;
          q.emplace(nd, next[k]);
        }
      }
    }
    return d;
  }
};

// Where to test a vertex's side of a slit: a quarter of the way to the middle of the
// triangles around it. Copies at one position on the two lips of a closed mouth (the slit
// drawn as a seam) then fall on their own lip's side, whichever way they face.
std::vector<Vec3> sideProbes(std::span<const Vec3> pos, std::span<const uint32_t> tri) {
  std::vector<Vec3> sum(pos.size());
  std::vector<uint32_t> count(pos.size(), 0);
  for (size_t t = 0; t + 2 < tri.size(); t += 3) {
    const Vec3 c = (pos[tri[t]] + pos[tri[t + 1]] + pos[tri[t + 2]]) * (1.0f / 3);
    for (size_t k = 0; k < 3; ++k) {
      sum[tri[t + k]] += c;
      ++count[tri[t + k]];
    }
  }
  std::vector<Vec3> probe(pos.begin(), pos.end());
  for (size_t v = 0; v < pos.size(); ++v)
    if (count[v]) probe[v] = pos[v] + (sum[v] * (1.0f / static_cast<float>(count[v])) - pos[v]) * 0.25f;
  return probe;
}

// Which side of a slit a position is on: above or below the polyline through the corners
// and the middle (constant beyond the corners).
struct Slit {
  Vec3 a, mid, b;  // a.x < b.x
  float yAt(float x) const {
    if (x <= a.x) return a.y;
    if (x >= b.x) return b.y;
    if (x <= mid.x) return a.y + (mid.y - a.y) * (x - a.x) / std::max(mid.x - a.x, 1e-9f);
    return mid.y + (b.y - mid.y) * (x - mid.x) / std::max(b.x - mid.x, 1e-9f);
  }
  // On the line itself (the touching lips of a closed mouth): above when facing down.
  bool above(Vec3 q, Vec3 n) const {
    const float line = yAt(q.x), tie = 1e-4f * (b.x - a.x);
    return q.y > line + tie || (q.y >= line - tie && n.y < 0);
  }
  // How much `q` is on the lower side: 0 or 1 between the corners; beyond them the skin is
  // one sheet, so the share goes smoothly from 1 below the line to 0 above it, over a band
  // that widens with the distance past the corner (no crease along the line's extension).
  // With the geodesic distances from the slit's upper and lower middle points (per welded
  // vertex): the side of a vertex is the point it is nearer to along the surface, smoothly
  // within `band`; the skin of the two lips (or lids) meets only around the corners, so
  // this holds where lips pressed together overlap in height. Elsewhere (no path within
  // reach), the height against the line, as lowerShare.
  const std::vector<float>* dUp = nullptr;
  const std::vector<float>* dLow = nullptr;
  const std::vector<uint32_t>* weldOf = nullptr;
  float band = 0;
  float lowerOf(uint32_t v, Vec3 probe, Vec3 n) const {
    if (dUp) {
      const uint32_t w = (*weldOf)[v];
      const float u = (*dUp)[w], l = (*dLow)[w];
      if (std::isfinite(u) && std::isfinite(l)) {
        const float t = std::clamp((u - l) / (2 * band) + 0.5f, 0.0f, 1.0f);
        return t * t * (3 - 2 * t);
      }
    }
    return lowerShare(probe, n);
  }
  bool aboveOf(uint32_t v, Vec3 probe, Vec3 n) const { return lowerOf(v, probe, n) < 0.5f; }
  float lowerShare(Vec3 q, Vec3 n) const {
    const float beyond = std::max(a.x - q.x, q.x - b.x);
    if (beyond <= 0) return above(q, n) ? 0.0f : 1.0f;
    const float band = 0.6f * beyond, t = std::clamp((yAt(q.x) - q.y + band) / (2 * band), 0.0f, 1.0f);
    return t * t * (3 - 2 * t);
  }
};

Slit slitThrough(Vec3 c1, Vec3 c2, Vec3 mid) {
  if (c1.x > c2.x) std::swap(c1, c2);
  return {c1, mid, c2};
}

enum class Side { Both, Upper, Lower };

// -1 for the points on the upper side of the lip and lid slits, +1 on the lower side, 0 else.
float slitSide(FdpId id) {
  if (id.group == 2 && (id.index == 2 || id.index == 6 || id.index == 7)) return -1;
  if (id.group == 2 && (id.index == 3 || id.index == 8 || id.index == 9)) return 1;
  if (id.group == 3 && (id.index == 1 || id.index == 2)) return -1;
  if (id.group == 3 && (id.index == 3 || id.index == 4)) return 1;
  return 0;
}

// The vertex feature point `p` lies on; PointRigError when none is within a fifth of ES0.
uint32_t snapPoint(std::span<const Vec3> positions, std::span<const Vec3> probes, const FeaturePoint& p, float es) {
  uint32_t best = 0;
  float bestD = std::numeric_limits<float>::infinity();
  for (uint32_t v = 0; v < positions.size(); ++v) {
    const float d = length(positions[v] - p.position);
    if (d < bestD) {
      bestD = d;
      best = v;
    }
  }
  if (bestD > 0.2f * es) {
    char buf[200];
    std::snprintf(buf, sizeof buf, "feature point %s at (%.4f, %.4f, %.4f) is %.1f mm from the nearest vertex",
                  name(p.id).c_str(), p.position.x, p.position.y, p.position.z, bestD * 1000);
    throw PointRigError(std::string(buf) + ": the points must lie on the mesh (glTF coordinates of the scene, metres)");
  }
  // Where copies share the position (a closed mouth, closed lids), a point on the upper
  // side of a slit takes the copy whose triangles lie highest, one on the lower side lowest.
  const float facing = slitSide(p.id);
  auto lean = [&](uint32_t v) { return (probes[v].y - positions[v].y) * -facing; };
  if (facing != 0)
    for (uint32_t v = 0; v < positions.size(); ++v)
      if (length(positions[v] - p.position) <= bestD + 1e-6f * es && lean(v) > lean(best)) best = v;
  return best;
}

// One FAP's field: a Gaussian blob around its point in the face's plane (x across, y up;
// the widths of the built-in head's blobs, in ES0 or MW0), reached along the surface within
// 3 of its widest sigma (so it stays on its own sheet of skin), on `side` of `slit`.
struct FieldSpec {
  float sx = 0, syUp = 0, syDown = 0;
  Side side = Side::Both;
  const Slit* slit = nullptr;
  float reach() const { return 3 * std::max({sx, syUp, syDown}); }
  // `g`: the geodesic distance; the weight tapers to nothing between 2 and 3 sigma of it, so
  // that skin close in the plane but far around a curve (the side of the face) has no edge.
  float weight(Vec3 q, Vec3 c, float g) const {
    const float dx = q.x - c.x, dy = q.y - c.y, sy = dy > 0 ? syUp : syDown, s = reach() / 3;
    float t = std::clamp((g - 2 * s) / s, 0.0f, 1.0f);
    t = 1 - t * t * (3 - 2 * t);
    return t * std::exp(-(dx * dx) / (2 * sx * sx) - (dy * dy) / (2 * sy * sy));
  }
};

constexpr float kJawGain = 2.2f;

float smooth01(float t) {
  t = std::clamp(t, 0.0f, 1.0f);
  return t * t * (3 - 2 * t);
}

}  // namespace

Fapu fapuFromPoints(std::span<const FeaturePoint> points) {
  const PointSet p(points);
  std::string missing;
  auto need = [&](int g, int i) {
    if (!p.given(g, i)) missing += (missing.empty() ? "" : ", ") + name({uint8_t(g), uint8_t(i)});
  };
  for (auto [g, i] : {std::pair{3, 5}, {3, 6}, {3, 1}, {3, 3}, {9, 15}, {2, 2}}) need(g, i);
  const bool outerCorners = p.given(8, 3) && p.given(8, 4);
  if (!outerCorners) {
    need(2, 4);
    need(2, 5);
  }
  if (!missing.empty())
    throw PointRigError("the FAPU need feature points " + missing +
                        " (MPEG-4: ES0 from 3.5/3.6, IRISD0 from 3.1/3.3, ENS0 and MNS0 from 9.15 and 2.2, MW0 "
                        "from 8.3/8.4 or 2.4/2.5)");
  // MPEG-4's definitions (computeFapu), both eyes' lids and pupils averaged where given.
  FapuPoints fp{p(3, 1),
                p(3, 3),
                p(3, 5),
                p(3, 6),
                p(9, 15),
                p(2, 2),
                outerCorners ? p(8, 3) : p(2, 4),
                outerCorners ? p(8, 4) : p(2, 5)};
  if (p.given(3, 2) && p.given(3, 4)) {
    fp.p3_1.y = (fp.p3_1.y + p(3, 2).y) / 2;
    fp.p3_3.y = (fp.p3_3.y + p(3, 4).y) / 2;
  }
  fp.p3_5.y = (p(3, 5).y + p(3, 6).y) / 2;
  try {
    return computeFapu(fp);
  } catch (const std::invalid_argument& e) {
    throw PointRigError(std::string(e.what()) +
                        ": the points must be in glTF's axes (+y up, the face toward +z, its left eye at +x)" +
                        (outerCorners ? "" : "; MW0 from 2.4 / 2.5 (no 8.3 / 8.4)"));
  }
}

namespace {

// The jaw (3 open, 14 thrust, 15 shift), as the built-in head's: below the lip line, the
// lower lip (its corners fixed) blending within a fifth of MW0 into the jaw, which fades
// toward the ears, below the chin and toward the back; and the loose parts in the mouth.
// Point 2.1, under the chin, moves value x MNS; the front of the jaw and the lower lip
// kJawGain times that, as on the built-in head, whose renders the engine learnt its FAPs
// from (its lower lip and chin front travel 2.2 times its point 2.1): the same FAP stream
// opens the mouth as wide on either avatar.
std::vector<float> jawWeights(const Surface& s, uint32_t chinWeld, Vec3 chin, const Slit& mouth, Vec3 mouthMid,
                              const std::vector<char>& jawPart, float es, float mw) {
  const float halfMouth = (mouth.b.x - mouth.a.x) / 2;
  const std::vector<float> d = s.distances(chinWeld, 2.5f * es);
  std::vector<float> w(s.at.size(), 0);
  for (uint32_t k = 0; k < s.at.size(); ++k) {
    if (jawPart[s.component[k]]) {
      w[k] = 1;  // as the built-in head's lower teeth and tongue (they stay inside the mouth)
      continue;
    }
    if (!std::isfinite(d[k])) continue;
    const Vec3 q = s.at[k];
    const float across = std::fabs(q.x - mouthMid.x);
    const float lip = std::max(0.0f, 1 - (across / halfMouth) * (across / halfMouth));
    const float jaw = (1 - smooth01((across - 0.5f * es) / (0.5f * es))) *
                      (1 - smooth01((chin.y - q.y - 0.08f * es) / (0.47f * es))) *
                      smooth01((q.z - (chin.z - 0.9f * es)) / (0.4f * es));
    const float ramp = smooth01((mouth.yAt(q.x) - q.y) / (0.2f * mw));
    const float gain = 1 + (kJawGain - 1) * smooth01((q.y - chin.y) / (0.15f * es));
    w[k] = gain * (lip * (1 - ramp) + jaw * ramp);  // times the vertex's share of the lower side
  }
  return w;
}

// Gives `slit` its sides along the surface: the distances from the welded vertices `up`
// and `low` (its two middle points), kept in `dUp` and `dLow`.
void sidesAlongSurface(Slit& slit, const Surface& s, uint32_t up, uint32_t low, std::vector<float>& dUp,
                       std::vector<float>& dLow, float reach, float band) {
  if (up == low) return;
  dUp = s.distances(up, reach);
  dLow = s.distances(low, reach);
  slit.dUp = &dUp;
  slit.dLow = &dLow;
  slit.weldOf = &s.weldOf;
  slit.band = band;
}

// Which components move with the jaw (see the constructor).
std::vector<char> jawParts(const Surface& s, uint32_t skin, const std::vector<char>& eyePart, const Slit& mouth,
                           Vec3 mouthMid, float mw, float chinY) {
  std::vector<char> jawPart(s.componentSize.size(), 0);
  std::vector<Vec3> sum(s.componentSize.size());
  for (uint32_t w = 0; w < s.at.size(); ++w) sum[s.component[w]] += s.at[w];
  for (size_t c = 0; c < sum.size(); ++c) {
    if (c == skin) continue;
    const Vec3 m = sum[c] * (1.0f / static_cast<float>(s.componentSize[c]));
    jawPart[c] = !eyePart[c] && m.y < mouth.yAt(m.x) && std::fabs(m.x - mouthMid.x) < 0.5f * mw && m.z < mouthMid.z &&
                 m.y > chinY;
  }
  return jawPart;
}

// The field's extent and side for FAP `n` (sx 0: not driven by a blob). The lids (19-22)
// are not blobs: see lidWeight.
FieldSpec specFor(int n, const Fapu& u, const Slit* mouth, const Slit* eyeL, const Slit* eyeR) {
  const float es = u.es * 1024, mw = u.mw * 1024;
  const bool left = fapInfo(n).name.find("_l_") != std::string_view::npos;
  switch (n) {
    case 4:
    case 17:
    case 51:
      return {0.275f * mw, 0.11f * mw, 0.01f * mw, Side::Upper, mouth};
    case 5:
    case 16:
    case 52:
      return {0.275f * mw, 0.01f * mw, 0.14f * mw, Side::Lower, mouth};
    case 8:
    case 9:
    case 55:
    case 56:
      return {0.22f * mw, 0.11f * mw, 0.01f * mw, Side::Upper, mouth};
    case 10:
    case 11:
    case 57:
    case 58:
      return {0.22f * mw, 0.01f * mw, 0.14f * mw, Side::Lower, mouth};
    case 6:
    case 7:
    case 12:
    case 13:
    case 53:
    case 54:
    case 59:
    case 60:
      return {0.22f * mw, 0.18f * mw, 0.18f * mw};
    case 18:
      return {0.28f * mw, 0.16f * mw, 0.18f * mw, Side::Lower, mouth};
    default:
      break;
  }
  if (n >= 31 && n <= 36) return {0.143f * es, 0.254f * es, 0.087f * es, Side::Upper, left ? eyeL : eyeR};
  if (n == 37 || n == 38) return {0.175f * es, 0.222f * es, 0.095f * es, Side::Upper, left ? eyeL : eyeR};
  if (n == 39 || n == 40) return {0.238f * es, 0.238f * es, 0.238f * es};
  if (n == 41 || n == 42) return {0.222f * es, 0.143f * es, 0.222f * es};
  if (n >= 61 && n <= 64) return {0.12f * es, 0.12f * es, 0.12f * es};
  if (n >= 65 && n <= 68) return {0.2f * es, 0.2f * es, 0.2f * es};
  return {};
}

// A lid (the upper when `upper`): each column of it by the share of the opening there (an
// ellipse between the eye's corners, whole at the middle, none at the corners), fading to
// nothing 0.14 ES0 above the lid's edge (upper) or 0.1 ES0 below it (lower), as the built-in
// head's lids.
float lidWeight(Vec3 q, const Slit& edge, bool upper, float es) {
  const float half = (edge.b.x - edge.a.x) / 2, dx = (q.x - (edge.a.x + edge.b.x) / 2) / half;
  if (std::fabs(dx) >= 1) return 0;
  const float column = std::sqrt(1 - dx * dx);
  const float d = upper ? q.y - edge.yAt(q.x) : edge.yAt(q.x) - q.y;
  const float reach = (upper ? 0.14f : 0.1f) * es;
  if (d < -0.02f * es) return 0;
  const float f = std::max(0.0f, 1 - std::max(d, 0.0f) / reach);
  return column * f * f;
}

}  // namespace

PointRig::PointRig(std::span<const Vec3> positions, std::span<const Vec3> normals, std::span<const uint32_t> triangles,
                   std::span<const FeaturePoint> points, const Fapu& fapu)
    : fapu_(fapu), pointVertex_(kNumFdps, -1), triangles_(triangles.begin(), triangles.end()) {
  if (positions.empty() || triangles.size() < 3) throw PointRigError("the mesh has no triangles to move");
  if (normals.size() != positions.size()) throw PointRigError("the mesh has no normal for every vertex");
  const PointSet ps(points);
  const Surface s(positions, normals, triangles);
  const std::vector<Vec3> probe = sideProbes(positions, triangles);
  const float es = fapu.es * 1024, mw = fapu.mw * 1024;
  // Each point on its nearest vertex.
  for (const FeaturePoint& p : points)
    pointVertex_[static_cast<size_t>(fdpDenseIndex(p.id))] = static_cast<int>(snapPoint(positions, probe, p, es));
  auto weldAt = [&](int g, int i) { return s.weldOf[static_cast<size_t>(vertexOf({uint8_t(g), uint8_t(i)}))]; };
  // The skin: the component most points are on.
  std::vector<uint32_t> votes(s.componentSize.size(), 0);
  for (const FeaturePoint& p : points) ++votes[s.component[weldAt(p.id.group, p.id.index)]];
  const auto skin = static_cast<uint32_t>(std::max_element(votes.begin(), votes.end()) - votes.begin());
  // The slits.
  const Vec3 mouthMid = ps.given(2, 3) ? (ps(2, 2) + ps(2, 3)) * 0.5f : ps(2, 2);
  const Vec3 cl = ps.given(2, 4) ? ps(2, 4) : ps(8, 3), cr = ps.given(2, 5) ? ps(2, 5) : ps(8, 4);
  Slit mouth = slitThrough(cl, cr, mouthMid);
  auto eyeSlit = [&](int e) {
    const Vec3 mid = (ps(3, 1 + e) + ps(3, 3 + e)) * 0.5f;
    if (ps.given(3, 7 + e) && ps.given(3, 11 + e)) return slitThrough(ps(3, 7 + e), ps(3, 11 + e), mid);
    return slitThrough(mid - Vec3{0.25f * es, 0, 0}, mid + Vec3{0.25f * es, 0, 0}, mid);
  };
  const bool lidsL = ps.given(3, 1) && ps.given(3, 3), lidsR = ps.given(3, 2) && ps.given(3, 4);
  Slit eyeL = lidsL ? eyeSlit(0) : Slit{}, eyeR = lidsR ? eyeSlit(1) : Slit{};
  const Slit* slitL = lidsL ? &eyeL : nullptr;
  const Slit* slitR = lidsR ? &eyeR : nullptr;
  // Each slit's sides along the surface, from its two middle points.
  std::array<std::vector<float>, 6> sideDistances;
  auto bySurface = [&](Slit& slit, FdpId up, FdpId low, size_t k, float band) {
    if (ps.given(up.group, up.index) && ps.given(low.group, low.index))
      sidesAlongSurface(slit, s, weldAt(up.group, up.index), weldAt(low.group, low.index), sideDistances[k],
                        sideDistances[k + 1], 1.2f * es, band);
  };
  bySurface(mouth, {2, 2}, {2, 3}, 0, 0.04f * mw);
  if (lidsL) bySurface(eyeL, {3, 1}, {3, 3}, 2, 0.04f * es);
  if (lidsR) bySurface(eyeR, {3, 2}, {3, 4}, 4, 0.04f * es);
  // Eyeballs: the pupil's component when it is not the skin and is small.
  std::array<int, 2> eyeOf{-1, -1};
  for (int e = 0; e < 2; ++e) {
    if (!ps.given(3, 5 + e)) continue;
    const uint32_t c = s.component[weldAt(3, 5 + e)];
    if (c == skin || s.componentSize[c] * 5 > s.at.size()) continue;
    eyeOf[static_cast<size_t>(e)] = addEyeball(e, c, positions, s.weldOf, s.component);
  }
  // Loose parts in the mouth (their middle below the lip line, behind the lips, above the
  // chin, within half a mouth's width of its middle: the lower teeth, the tongue) go with
  // the jaw.
  std::vector<char> eyePart(s.componentSize.size(), 0);
  for (int e = 0; e < 2; ++e)
    if (eyeOf[static_cast<size_t>(e)] >= 0) eyePart[s.component[weldAt(3, 5 + e)]] = 1;
  const std::vector<char> jawPart =
      jawParts(s, skin, eyePart, mouth, mouthMid, mw, ps.given(2, 1) ? ps(2, 1).y : -INFINITY);
  // Per-vertex weights: the welded vertex's, times `side` of the vertex itself (copies at one
  // position can be on two lips).
  auto emit = [&](int n, const std::vector<float>& weightOfWeld, Vec3 dir,
                  const std::function<float(uint32_t)>& side = nullptr) {
    Field f{n, {}, {}};
    for (uint32_t v = 0; v < positions.size(); ++v) {
      float w = weightOfWeld[s.weldOf[v]];
      if (w < 0.004f) continue;
      if (side) w *= side(v);
      if (w < 0.004f) continue;
      f.vertex.push_back(v);
      f.perUnit.push_back(dir * w);
    }
    if (!f.vertex.empty()) fields_.push_back(std::move(f));
  };
  auto sideShare = [&](const FieldSpec& sp) -> std::function<float(uint32_t)> {
    if (sp.side == Side::Both || !sp.slit) return nullptr;
    return [&, sp](uint32_t v) {
      const float lower = sp.slit->lowerOf(v, probe[v], normals[v]);
      return sp.side == Side::Lower ? lower : 1 - lower;
    };
  };
  // A FAP of one side fades out across the face's midline, so that the pair sums to one there.
  const float midX = (ps(3, 5).x + ps(3, 6).x) / 2;
  auto sideOfFace = [&](int n, Vec3 q) {
    const std::string_view nm = fapInfo(n).name;
    const float h = 0.04f * es;
    if (nm.find("_l_") != std::string_view::npos) return smooth01((q.x - midX + h) / (2 * h));
    if (nm.find("_r_") != std::string_view::npos) return smooth01((midX - q.x + h) / (2 * h));
    return 1.0f;
  };
  if (ps.given(2, 1)) {
    const std::vector<float> w = jawWeights(s, weldAt(2, 1), ps(2, 1), mouth, mouthMid, jawPart, es, mw);
    auto lower = [&](uint32_t v) {
      return jawPart[s.component[s.weldOf[v]]] ? 1.0f : mouth.lowerOf(v, probe[v], normals[v]);
    };
    for (int n : {3, 14, 15}) emit(n, w, dirVector(fapInfo(n).plusDir), lower);
  }
  // Every other FAP with a field: around its own point.
  for (int n = 4; n <= kNumFaps; ++n) {
    if (n == 14 || n == 15 || (n >= 48 && n <= 50)) continue;
    const FapInfo& info = fapInfo(n);
    if (!info.fdp.valid() || !ps.given(info.fdp.group, info.fdp.index)) continue;
    if ((n >= 19 && n <= 22) && !((n % 2 ? lidsL : lidsR))) continue;
    // The outer lip's FAPs (51-60) only where the inner lip's point is not given: the inner
    // one's blob already carries the outer contour (the built-in head has no outer tables),
    // and both would move it twice.
    if (n >= 51 && n <= 60 && ps.given(fapInfo(n - 47).fdp.group, fapInfo(n - 47).fdp.index)) continue;
    if ((n == 27 || n == 28) && eyeOf[static_cast<size_t>(n - 27)] >= 0) {
      std::vector<float> w(s.at.size(), 0);
      for (uint32_t v : eyes_[static_cast<size_t>(eyeOf[static_cast<size_t>(n - 27)])].vertex) w[s.weldOf[v]] = 1;
      emit(n, w, dirVector(info.plusDir));
      continue;
    }
    const Vec3 dir = dirVector(info.plusDir);
    if (dot(dir, dir) == 0) continue;
    const Vec3 c = ps(info.fdp.group, info.fdp.index);
    std::vector<float> w(s.at.size(), 0);
    std::function<float(uint32_t)> side;
    if (n >= 19 && n <= 22) {
      const int e = n % 2 ? 0 : 1;
      const bool upper = n <= 20;
      const Slit& slit = e == 0 ? eyeL : eyeR;
      const Slit edge = slitThrough(slit.a, slit.b, ps(3, (upper ? 1 : 3) + e));
      const std::vector<float> d = s.distances(weldAt(info.fdp.group, info.fdp.index), 0.6f * es);
      for (uint32_t k = 0; k < s.at.size(); ++k)
        if (std::isfinite(d[k])) w[k] = lidWeight(s.at[k], edge, upper, es);
      side = [&, upper, e](uint32_t v) {
        return (e == 0 ? eyeL : eyeR).aboveOf(v, probe[v], normals[v]) == upper ? 1.0f : 0.0f;
      };
    } else {
      const FieldSpec sp = specFor(n, fapu, &mouth, slitL, slitR);
      if (sp.sx <= 0) continue;
      const std::vector<float> d = s.distances(weldAt(info.fdp.group, info.fdp.index), sp.reach());
      for (uint32_t k = 0; k < s.at.size(); ++k)
        if (std::isfinite(d[k])) w[k] = sp.weight(s.at[k], c, d[k]) * sideOfFace(n, s.at[k]);
      side = sideShare(sp);
    }
    w[weldAt(info.fdp.group, info.fdp.index)] = 1;
    emit(n, w, dir, side);
  }
  prepareLids(positions, eyeOf);
  for (const Field& f : fields_) faps_.push_back(f.fap);
  for (const Turn& t : turns_) faps_.push_back(t.fap);
  std::sort(faps_.begin(), faps_.end());
  if (faps_.empty())
    throw PointRigError(
        "no FAP has its feature point among the points given (2.x for the mouth, 3.x the eyes, 4.x the brows)");
  std::vector<uint8_t> sides(positions.size(), 0);
  for (uint32_t v = 0; v < positions.size(); ++v)
    sides[v] = static_cast<uint8_t>((mouth.aboveOf(v, probe[v], normals[v]) ? 1 : 0) |
                                    (slitL && slitL->aboveOf(v, probe[v], normals[v]) ? 2 : 0) |
                                    (slitR && slitR->aboveOf(v, probe[v], normals[v]) ? 4 : 0));
  prepareNormals(positions, s.weldOf, sides);
}

int PointRig::addEyeball(int e, uint32_t component, std::span<const Vec3> positions, std::span<const uint32_t> weldOf,
                         std::span<const uint32_t> componentOf) {
  Eye eye;
  Vec3 lo{1e30f, 1e30f, 1e30f}, hi{-1e30f, -1e30f, -1e30f};
  for (uint32_t v = 0; v < positions.size(); ++v)
    if (componentOf[weldOf[v]] == component) {
      eye.vertex.push_back(v);
      const Vec3 q = positions[v];
      lo = {std::min(lo.x, q.x), std::min(lo.y, q.y), std::min(lo.z, q.z)};
      hi = {std::max(hi.x, q.x), std::max(hi.y, q.y), std::max(hi.z, q.z)};
    }
  eye.centre = (lo + hi) * 0.5f;
  // An eyeball is rounder than deep: the sphere through its back half (the cornea bulges).
  eye.radius = (hi.x - lo.x) * 0.5f;
  eye.centre.z = lo.z + eye.radius;
  const int index = static_cast<int>(eyes_.size());
  eyes_.push_back(std::move(eye));
  turns_.push_back({23 + e, index, {0, 1, 0}});
  turns_.push_back({25 + e, index, {1, 0, 0}});
  return index;
}

void PointRig::prepareLids(std::span<const Vec3> positions, std::array<int, 2> eyeOf) {
  // The lids near an eyeball keep at least their distance from its centre (they slide over it).
  for (const Field& f : fields_) {
    if (f.fap < 19 || f.fap > 22) continue;
    const int e = eyeOf[f.fap % 2 ? 0 : 1];
    if (e < 0) continue;
    const Eye& eye = eyes_[static_cast<size_t>(e)];
    for (uint32_t v : f.vertex) {
      const float d = length(positions[v] - eye.centre);
      if (d < 1.6f * eye.radius) lids_.push_back({v, e, d});
    }
  }
  std::sort(lids_.begin(), lids_.end(), [](const LidVertex& a, const LidVertex& b) { return a.vertex < b.vertex; });
  lids_.erase(std::unique(lids_.begin(), lids_.end(),
                          [](const LidVertex& a, const LidVertex& b) { return a.vertex == b.vertex; }),
              lids_.end());
}

void PointRig::prepareNormals(std::span<const Vec3> positions, std::span<const uint32_t> weldOf,
                              std::span<const uint8_t> side) {
  // Normals: the welded slots of the moved vertices, and the triangles around them.
  std::vector<char> moved(positions.size(), 0);
  for (const Field& f : fields_)
    for (uint32_t v : f.vertex) moved[v] = 1;
  for (const Eye& e : eyes_)
    for (uint32_t v : e.vertex) moved[v] = 0;  // turned: their normals turn with them
  // A slot per welded vertex and side: copies on two lips move apart and keep two normals.
  std::unordered_map<uint64_t, int32_t> slotOf;
  slotOfVertex_.assign(positions.size(), -1);
  int32_t slots = 0;
  for (uint32_t v = 0; v < positions.size(); ++v) {
    if (!moved[v]) continue;
    const auto [it, added] = slotOf.try_emplace(uint64_t{weldOf[v]} * 8 + side[v], slots);
    if (added) ++slots;
    const int32_t sl = it->second;
    slotOfVertex_[v] = sl;
    dynamic_.push_back(v);
    dynamicWeld_.push_back(static_cast<uint32_t>(sl));
  }
  for (size_t t = 0; t + 2 < triangles_.size(); t += 3)
    if (moved[triangles_[t]] || moved[triangles_[t + 1]] || moved[triangles_[t + 2]])
      ringTriangles_.push_back(static_cast<uint32_t>(t));
  restNormal_.assign(static_cast<size_t>(slots), Vec3{});
  nowNormal_.assign(static_cast<size_t>(slots), Vec3{});
  for (uint32_t t : ringTriangles_) {
    const uint32_t a = triangles_[t], b = triangles_[t + 1], c = triangles_[t + 2];
    const Vec3 fn = cross(positions[b] - positions[a], positions[c] - positions[a]);
    for (uint32_t v : {a, b, c})
      if (slotOfVertex_[v] >= 0) restNormal_[static_cast<size_t>(slotOfVertex_[v])] += fn;
  }
  for (Vec3& n : restNormal_) {
    const float l = length(n);
    if (l > 0) n = n * (1 / l);
  }
}

int PointRig::vertexOf(FdpId id) const {
  const int d = fdpDenseIndex(id);
  return d < 0 ? -1 : pointVertex_[static_cast<size_t>(d)];
}

void PointRig::apply(const FapFrame& input, std::span<Vec3> pos, std::span<Vec3> nrm) {
  const FapFrame f = expandHighLevel(input);  // on the stack
  for (const Field& fd : fields_) {
    const float value = f.get(fd.fap);
    if (value == 0.0f) continue;
    const float scale = value * fapu_.of(fapInfo(fd.fap).unit);
    for (size_t k = 0; k < fd.vertex.size(); ++k) pos[fd.vertex[k]] += fd.perUnit[k] * scale;
  }
  for (const LidVertex& l : lids_) {
    const Vec3 c = eyes_[static_cast<size_t>(l.eye)].centre;
    // Forward only, so that the lid keeps the FAP's travel along its axis.
    const Vec3 r = pos[l.vertex] - c;
    const float z2 = l.radius * l.radius - r.x * r.x - r.y * r.y;
    if (dot(r, r) < l.radius * l.radius && z2 > 0 && r.z > 0) pos[l.vertex].z = c.z + std::sqrt(z2);
  }
  for (const Turn& t : turns_) {
    const float angle = f.get(t.fap) * fapu_.au;
    if (angle == 0.0f) continue;
    const Mat3 r = t.axis.x != 0 ? rotX(angle) : rotY(angle);
    const Eye& e = eyes_[static_cast<size_t>(t.eye)];
    for (uint32_t v : e.vertex) {
      pos[v] = e.centre + r * (pos[v] - e.centre);
      nrm[v] = r * nrm[v];
    }
  }
  std::fill(nowNormal_.begin(), nowNormal_.end(), Vec3{});
  for (uint32_t t : ringTriangles_) {
    const uint32_t a = triangles_[t], b = triangles_[t + 1], c = triangles_[t + 2];
    const Vec3 fn = cross(pos[b] - pos[a], pos[c] - pos[a]);
    for (uint32_t v : {a, b, c})
      if (slotOfVertex_[v] >= 0) nowNormal_[static_cast<size_t>(slotOfVertex_[v])] += fn;
  }
  for (size_t k = 0; k < dynamic_.size(); ++k) {
    Vec3 now = nowNormal_[dynamicWeld_[k]];
    const float l = length(now);
    if (l <= 0) continue;
    const Vec3 n = nrm[dynamic_[k]] + now * (1 / l) - restNormal_[dynamicWeld_[k]];
    const float ln = length(n);
    if (ln > 0) nrm[dynamic_[k]] = n * (1 / ln);
  }
}

}  // namespace eriface

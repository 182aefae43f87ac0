// The feature points (MPEG-4 FDPs) on the avatar: each on the head vertex nearest to where
// the face's landmarks put it, on the right side of a slit where it matters, or on the
// eyeball, tongue and ears; the head pivot (7.1) and the top of the head (11.4) as points.
#include "face/avatar_build.hpp"

namespace eriface::avatar_build {
namespace {

class FdpPlacer {
 public:
  FdpPlacer(const FaceShape& s, const HeadGrid& h, const InnerParts& ip, Avatar& a)
      : shape(s), head(h), parts(ip), p(s.p), av(a), mesh(a.mesh) {}

  int nearestHead(float x, float y, Side mouth = Side::Shared, Side eye = Side::Shared) const {
    auto pos = mesh.positions();
    int best = -1;
    float bd = 1e30f;
    for (int v = static_cast<int>(av.head.firstVertex); v < head.headEnd; ++v) {
      size_t i = static_cast<size_t>(v) - av.head.firstVertex;
      if (head.baseZ0[i] < 0.3f) continue;
      if (mouth != Side::Shared && head.mouthSide[i] != mouth) continue;
      if (eye != Side::Shared && head.eyeSide[i] != eye) continue;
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
    for (int c = 0; c < head.cols; ++c) {
      int v = head.gid(row, c);
      if (head.baseZ0[static_cast<size_t>(v) - av.head.firstVertex] < 0.3f) continue;
      float d = std::fabs(pos[static_cast<size_t>(v)].x - x);
      if (d < bd) {
        bd = d;
        best = c;
      }
    }
    return upper ? head.gid(row, best) : head.lid(row, best);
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

  void place() {
    av.fdpVertex.fill(-1);
    const float ex = 0.5f * p.eyeSeparation;
    const float mc = head.mouthCornerX, mw4 = 0.5f * head.mouthCornerX;
    // Group 2: chin, jaw and the inner lip contour.
    setFdp(2, 1, nearestHead(0, shape.chinY));
    setFdp(2, 2, slitVertex(head.mouthRow, 0, true));
    setFdp(2, 3, slitVertex(head.mouthRow, 0, false));
    setFdp(2, 4, nearestHead(mc, shape.mouthY));
    setFdp(2, 5, nearestHead(-mc, shape.mouthY));
    setFdp(2, 6, slitVertex(head.mouthRow, mw4, true));
    setFdp(2, 7, slitVertex(head.mouthRow, -mw4, true));
    setFdp(2, 8, slitVertex(head.mouthRow, mw4, false));
    setFdp(2, 9, slitVertex(head.mouthRow, -mw4, false));
    setFdp(2, 10, nearestHead(0, shape.chinY + 1.2f));
    setFdp(2, 11, nearestHead(1.8f, shape.chinY + 0.5f));
    setFdp(2, 12, nearestHead(-1.8f, shape.chinY + 0.5f));
    setFdp(2, 13, nearestHead(4.6f, shape.mouthY - 1.0f));
    setFdp(2, 14, nearestHead(-4.6f, shape.mouthY - 1.0f));
    // Group 3: eyes. Odd = left (+x), even = right.
    for (int e = 0; e < 2; ++e) {
      const float cx = e == 0 ? ex : -ex;
      const float xin = shape.eyeInX[static_cast<size_t>(e)], xout = shape.eyeOutX[static_cast<size_t>(e)];
      setFdp(3, 1 + e, slitVertex(head.eyeRow, cx, true));
      setFdp(3, 3 + e, slitVertex(head.eyeRow, cx, false));
      setFdp(3, 5 + e, nearestIn(av.eyes[e], av.eyeCentre[e] + Vec3{0, 0, shape.eyeR}));
      setFdp(3, 7 + e, nearestHead(xout, shape.slitY));
      setFdp(3, 9 + e,
             nearestHead(xin + 0.75f * (xout - xin), shape.slitY - 0.6f * shape.hl0, Side::Shared, Side::Lower));
      setFdp(3, 11 + e, nearestHead(xin, shape.slitY));
      setFdp(3, 13 + e, nearestHead(cx, shape.slitY + shape.hu0 + 0.5f, Side::Shared, Side::Upper));
    }
    // Group 4: eyebrows (inner, middle, outer).
    for (int e = 0; e < 2; ++e) {
      const float s = e == 0 ? 1.0f : -1.0f;
      const float bx0 = ex - 0.5f * p.eyeWidth - 0.25f;
      setFdp(4, 1 + e, nearestHead(s * (bx0 + 0.2f), shape.eyeY + p.browHeight + 0.05f));
      setFdp(4, 3 + e, nearestHead(s * (bx0 + 0.5f * (p.eyeWidth + 1.2f)), shape.eyeY + p.browHeight + 0.2f));
      setFdp(4, 5 + e, nearestHead(s * (bx0 + 0.97f * (p.eyeWidth + 1.2f)), shape.eyeY + p.browHeight - 0.3f));
    }
    // Group 5: cheeks and cheekbones.
    setFdp(5, 1, nearestHead(3.9f, shape.mouthY + 0.6f));
    setFdp(5, 2, nearestHead(-3.9f, shape.mouthY + 0.6f));
    setFdp(5, 3, nearestHead(3.5f, shape.eyeY - 2.0f));
    setFdp(5, 4, nearestHead(-3.5f, shape.eyeY - 2.0f));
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
    setFdp(6, 2, nearestIn(tg, Vec3{0, shape.mouthY - 0.8f, parts.teethFrontZ - 1.35f}));
    setFdp(6, 3, left);
    setFdp(6, 4, right);
    // Group 7: head rotation centre (top of the spine), not a vertex.
    av.tables.headPivot = {0, shape.chinY - 0.5f, -2.0f};
    setFdpPoint(7, 1, av.tables.headPivot);
    // Group 8: outer lip contour.
    const float upH = 0.62f * p.lipFullness, loH = 0.78f * p.lipFullness;
    setFdp(8, 1, nearestHead(0, shape.mouthY + upH - 0.05f, Side::Upper));
    setFdp(8, 2, nearestHead(0, shape.mouthY - loH, Side::Lower));
    // Outer corners: the first shared vertex beyond the slit corners.
    setFdp(8, 3, nearestHead(mc + 0.12f, shape.mouthY));
    setFdp(8, 4, nearestHead(-mc - 0.12f, shape.mouthY));
    setFdp(8, 5, nearestHead(mw4, shape.mouthY + upH * 0.85f, Side::Upper));
    setFdp(8, 6, nearestHead(-mw4, shape.mouthY + upH * 0.85f, Side::Upper));
    setFdp(8, 7, nearestHead(mw4, shape.mouthY - loH * 0.85f, Side::Lower));
    setFdp(8, 8, nearestHead(-mw4, shape.mouthY - loH * 0.85f, Side::Lower));
    setFdp(8, 9, nearestHead(0.5f, shape.mouthY + upH + 0.02f, Side::Upper));
    setFdp(8, 10, nearestHead(-0.5f, shape.mouthY + upH + 0.02f, Side::Upper));
    // Group 9: nose.
    const float nw = p.noseWidth;
    setFdp(9, 1, nearestHead(1.3f * nw, shape.noseBottomY + 0.35f));
    setFdp(9, 2, nearestHead(-1.3f * nw, shape.noseBottomY + 0.35f));
    setFdp(9, 3, nearestHead(0, shape.noseBottomY + 0.55f));
    setFdp(9, 4, nearestHead(0.6f * nw, shape.noseBottomY + 0.1f));
    setFdp(9, 5, nearestHead(-0.6f * nw, shape.noseBottomY + 0.1f));
    setFdp(9, 6, nearestHead(0.5f * nw, shape.eyeY - 0.5f));
    setFdp(9, 7, nearestHead(-0.5f * nw, shape.eyeY - 0.5f));
    setFdp(9, 8, nearestHead(0, shape.noseBottomY + 1.5f));
    setFdp(9, 9, nearestHead(0.25f, shape.noseBottomY + 0.05f));
    setFdp(9, 10, nearestHead(-0.25f, shape.noseBottomY + 0.05f));
    setFdp(9, 11, nearestHead(0, shape.eyeY - 1.5f));
    setFdp(9, 12, nearestHead(0, shape.eyeY + 0.6f));
    setFdp(9, 13, nearestHead(0.8f, shape.eyeY - 2.2f));
    setFdp(9, 14, nearestHead(-0.8f, shape.eyeY - 2.2f));
    setFdp(9, 15, nearestHead(0, shape.noseBottomY));
    // Group 10: ears and the face contour.
    const MeshPart earL{av.ears.firstVertex, av.ears.vertexCount / 2};
    const MeshPart earR{av.ears.firstVertex + av.ears.vertexCount / 2, av.ears.vertexCount / 2};
    const float w = p.headHalfWidth * shape.widthScale(shape.eyeY - 1.5f);
    setFdp(10, 1, nearestIn(earL, {w + 0.5f, shape.eyeY + 1.4f, -0.9f}));
    setFdp(10, 2, nearestIn(earR, {-w - 0.5f, shape.eyeY + 1.4f, -0.9f}));
    setFdp(10, 3, nearestIn(earL, {w + 1.0f, shape.eyeY - 1.6f, -1.5f}));
    setFdp(10, 4, nearestIn(earR, {-w - 1.0f, shape.eyeY - 1.6f, -1.5f}));
    setFdp(10, 5, nearestIn(earL, {w + 0.5f, shape.eyeY - 4.4f, -0.9f}));
    setFdp(10, 6, nearestIn(earR, {-w - 0.5f, shape.eyeY - 4.4f, -0.9f}));
    setFdp(10, 7, nearestHead(w - 0.6f, shape.eyeY));
    setFdp(10, 8, nearestHead(-w + 0.6f, shape.eyeY));
    setFdp(10, 9, nearestHead(0.8f * w, shape.mouthY));
    setFdp(10, 10, nearestHead(-0.8f * w, shape.mouthY));
    // Group 11: hairline and head top.
    setFdp(11, 1, nearestHead(0, shape.eyeY + p.hairline));
    setFdp(11, 2, nearestHead(2.5f, shape.eyeY + p.hairline - 0.15f));
    setFdp(11, 3, nearestHead(-2.5f, shape.eyeY + p.hairline - 0.15f));
    setFdpPoint(11, 4, {0, p.headHalfHeight + p.hairVolume, 0});
    setFdp(11, 5, nearestHead(w * 0.75f, shape.eyeY + 3.5f));
    setFdp(11, 6, nearestHead(-w * 0.75f, shape.eyeY + 3.5f));
  }

 private:
  const FaceShape& shape;
  const HeadGrid& head;
  const InnerParts& parts;
  const AvatarParams& p;
  Avatar& av;
  const Mesh& mesh;
};

}  // namespace

void placeFdps(const FaceShape& shape, const HeadGrid& head, const InnerParts& parts, Avatar& av) {
  FdpPlacer(shape, head, parts, av).place();
}

Vec3 fdpAt(const Avatar& av, int group, int index) {
  return av.fdpNeutral[static_cast<size_t>(fdpDenseIndex({static_cast<uint8_t>(group), static_cast<uint8_t>(index)}))];
}

}  // namespace eriface::avatar_build

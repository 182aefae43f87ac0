// The FaceDefTables: for each FAP the head vertices it moves and by how much per FAPU,
// from weight fields over the face (the jaw region, blobs around the feature points kept to
// one side of the lip or lid slit), the eyelids sliding over the eyeballs, the eyeballs'
// rotations, the tongue, the ears.
#include <functional>

#include "face/avatar_build.hpp"

namespace eriface::avatar_build {
namespace {

class TableBuilder {
 public:
  TableBuilder(const FaceShape& s, const HeadGrid& h, const InnerParts& ip, Avatar& a)
      : shape(s), head(h), parts(ip), av(a), mesh(a.mesh) {}

  // Builds a linear FaceDefMesh from a weight field over the head vertices (and optionally
  // other parts), normalised so that the FAP's own feature point has weight 1.
  void linearTable(int fap, const std::function<float(int v, Vec3 q, size_t i)>& weight, Vec3 dir,
                   std::vector<MeshPart> extraParts = {}, float partWeight = 1.0f) {
    FaceDefTable& t = av.tables.byFap[static_cast<size_t>(fap)];
    t.fap = fap;
    const FapInfo& info = fapInfo(fap);
    const int fv = av.fdpVertexOf(info.fdp);
    auto pos = mesh.positions();
    float norm = 1.0f;
    if (fv >= 0 && fv >= static_cast<int>(av.head.firstVertex) && fv < head.headEnd) {
      float wf = weight(fv, pos[static_cast<size_t>(fv)], static_cast<size_t>(fv) - av.head.firstVertex);
      if (wf > 1e-4f) norm = 1.0f / wf;
    }
    FaceDefMesh m;
    m.borders = {-2000.0f, 0.0f, 2000.0f};
    for (int v = static_cast<int>(av.head.firstVertex); v < head.headEnd; ++v) {
      size_t i = static_cast<size_t>(v) - av.head.firstVertex;
      float w = weight(v, pos[static_cast<size_t>(v)], i) * norm;
      if (w < 0.004f) continue;
      m.vertices.push_back(static_cast<Index>(v));
      m.displacements.push_back(dir * w);
      m.displacements.push_back(dir * w);
    }
    for (const MeshPart& part : extraParts)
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
    std::vector<int> entry(static_cast<size_t>(head.headEnd), -1);
    for (size_t e = 0; e < m.vertices.size(); ++e)
      if (m.vertices[e] < head.headEnd) entry[m.vertices[e]] = static_cast<int>(e);
    for (int v = static_cast<int>(av.head.firstVertex); v < head.headEnd; ++v) {
      if (v == fv) continue;
      const size_t i = static_cast<size_t>(v) - av.head.firstVertex;
      const Vec3 q = pos[static_cast<size_t>(v)];
      const float w = amount * gauss(q.x - centre.x, sigma, q.y - centre.y, sigma) * shape.frontWeight(head.baseZ0[i]);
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
      if (mouth != Side::Shared && head.mouthSide[i] != mouth && head.mouthSide[i] != Side::Shared) return 0.0f;
      if (eye != Side::Shared) {
        if (eyeIdx >= 0 && head.eyeOf[i] != eyeIdx) return 0.0f;
        if (head.eyeSide[i] != eye && head.eyeSide[i] != Side::Shared) return 0.0f;
      }
      float dy = q.y - c.y;
      return gauss(q.x - c.x, sx, dy, dy > 0 ? syUp : syDown) * shape.frontWeight(head.baseZ0[i]);
    };
  }

  // The jaw region: everything below the lip line, inside the jaw, fading to the neck.
  float jawWeight(Vec3 q, size_t i) const {
    if (head.mouthSide[i] == Side::Upper) return 0.0f;
    float below = shape.mouthY - q.y;
    if (below < -0.01f) return 0.0f;
    float across = 1.0f - smoothstep(3.2f, 6.2f, std::fabs(q.x));
    float jaw = across * (1.0f - smoothstep(shape.chinY - 0.5f, shape.chinY - 3.5f, q.y));
    float lip = shape.lipProfile(q.x);
    float ramp = smoothstep(0.0f, 1.6f, below);
    float w = lip * (1 - ramp) + jaw * ramp;
    if (head.mouthSide[i] == Side::Shared && below < 0.01f) w = lip;  // slit corners and beyond: 0
    // Side of the face behind the cheeks stays put.
    return w * smoothstep(0.2f, 0.6f, head.baseZ0[i]);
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
    for (int v = static_cast<int>(av.head.firstVertex); v < head.headEnd; ++v) {
      size_t i = static_cast<size_t>(v) - av.head.firstVertex;
      if (head.eyeOf[i] != eye) continue;
      Side want = upper ? Side::Upper : Side::Lower;
      if (head.eyeSide[i] != want) continue;
      Vec3 q = pos[static_cast<size_t>(v)];
      // Weight: the full opening at this column at the lid edge, fading toward the crease
      // (upper) or the cheek (lower).
      float open = shape.lidOpening(q.x, eye, true) + shape.lidOpening(q.x, eye, false);
      float edgeY =
          upper ? shape.slitY + shape.lidOpening(q.x, eye, true) : shape.slitY - shape.lidOpening(q.x, eye, false);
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
          float z = shape.surfaceZ(q.x, y) + (q.z - shape.surfaceZ(q.x, q.y));
          return Vec3{q.x, y, z};
        };
        float b0 = m.borders[k], b1 = m.borders[k + 1];
        Vec3 dp = (at(b1) - at(b0)) * (1.0f / ((b1 - b0) * irisd));
        m.displacements.push_back(dp);
      }
    }
    t.meshes.push_back(std::move(m));
  }

  void build() {
    auto dirOf = [](int fap) { return dirVector(fapInfo(fap).plusDir); };
    // 3 open_jaw, 14 thrust_jaw, 15 shift_jaw: the jaw region plus the lower teeth and tongue.
    auto jaw = [this](int, Vec3 q, size_t i) { return jawWeight(q, i); };
    const MeshPart lowerTeeth{parts.lowerTeethFirst, parts.lowerTeethCount};
    linearTable(3, jaw, dirOf(3), {lowerTeeth, av.tongue}, 0.95f);
    linearTable(14, jaw, dirOf(14), {lowerTeeth, av.tongue}, 0.95f);
    linearTable(15, jaw, dirOf(15), {lowerTeeth, av.tongue}, 0.95f);
    // Inner lip FAPs act near the lip line, on one lip.
    const float lipSx = 0.55f * head.mouthCornerX;
    linearTable(4, blob(fdpAt(av, 2, 2), lipSx, 0.55f, 0.05f, Side::Upper), dirOf(4));
    linearTable(5, blob(fdpAt(av, 2, 3), lipSx, 0.05f, 0.7f, Side::Lower), dirOf(5));
    linearTable(8, blob(fdpAt(av, 2, 6), 0.45f * head.mouthCornerX, 0.55f, 0.05f, Side::Upper), dirOf(8));
    linearTable(9, blob(fdpAt(av, 2, 7), 0.45f * head.mouthCornerX, 0.55f, 0.05f, Side::Upper), dirOf(9));
    linearTable(10, blob(fdpAt(av, 2, 8), 0.45f * head.mouthCornerX, 0.05f, 0.7f, Side::Lower), dirOf(10));
    linearTable(11, blob(fdpAt(av, 2, 9), 0.45f * head.mouthCornerX, 0.05f, 0.7f, Side::Lower), dirOf(11));
    // Lip corners: both lips and the cheek beside them.
    for (int f : {6, 12}) linearTable(f, blob(fdpAt(av, 2, 4), 1.1f, 0.9f, 0.9f), dirOf(f));
    for (int f : {7, 13}) linearTable(f, blob(fdpAt(av, 2, 5), 1.1f, 0.9f, 0.9f), dirOf(f));
    // Raising a lip corner (zygomaticus) bunches the cheek above and beside it and deepens
    // the nasolabial fold: the skin there comes forward.
    addBulge(12, fdpAt(av, 2, 4) + Vec3{0.9f, 1.3f, 0}, 0.9f, 0.45f);
    addBulge(13, fdpAt(av, 2, 5) + Vec3{-0.9f, 1.3f, 0}, 0.9f, 0.45f);
    linearTable(16, blob(fdpAt(av, 2, 3), lipSx, 0.05f, 0.8f, Side::Lower), dirOf(16));
    linearTable(17, blob(fdpAt(av, 2, 2), lipSx, 0.8f, 0.05f, Side::Upper), dirOf(17));
    linearTable(18, blob(fdpAt(av, 2, 10), 1.4f, 0.8f, 0.9f, Side::Lower), dirOf(18));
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
        float a = std::acos(std::clamp(d.z / shape.eyeR, -1.0f, 1.0f));
        float w = 0;
        if (a > 1e-3f && a < parts.irisAngle - 0.05f)
          w = (a <= parts.pupilAngle + 0.02f)
                  ? a / (parts.pupilAngle + 0.02f)
                  : (parts.irisAngle - 0.05f - a) / (parts.irisAngle - 0.05f - parts.pupilAngle - 0.02f);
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
      Vec3 c = fdpAt(av, 4, browFdp[k]);
      linearTable(31 + k, blob(c, 0.9f, 1.6f, 0.55f, Side::Shared, Side::Upper), dirOf(31 + k));
    }
    linearTable(37, blob(fdpAt(av, 4, 1), 1.1f, 1.4f, 0.6f, Side::Shared, Side::Upper), dirOf(37));
    linearTable(38, blob(fdpAt(av, 4, 2), 1.1f, 1.4f, 0.6f, Side::Shared, Side::Upper), dirOf(38));
    // Cheeks.
    linearTable(39, blob(fdpAt(av, 5, 1), 1.5f, 1.5f, 1.5f), dirOf(39));
    linearTable(40, blob(fdpAt(av, 5, 2), 1.5f, 1.5f, 1.5f), dirOf(40));
    linearTable(41, blob(fdpAt(av, 5, 3), 1.4f, 0.9f, 1.4f), dirOf(41));
    linearTable(42, blob(fdpAt(av, 5, 4), 1.4f, 0.9f, 1.4f), dirOf(42));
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
    tongueTable(43, fdpAt(av, 6, 1), 0.8f, dirOf(43));
    tongueTable(44, fdpAt(av, 6, 1), 0.8f, dirOf(44));
    tongueTable(45, fdpAt(av, 6, 1), 0.8f, dirOf(45));
    tongueTable(46, fdpAt(av, 6, 2), 1.2f, dirOf(46));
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
    linearTable(51, blob(fdpAt(av, 8, 1), lipSx, 0.5f, 0.35f, Side::Upper), dirOf(51));
    linearTable(52, blob(fdpAt(av, 8, 2), lipSx, 0.35f, 0.6f, Side::Lower), dirOf(52));
    for (int f : {53, 59}) linearTable(f, blob(fdpAt(av, 8, 3), 1.0f, 0.8f, 0.8f), dirOf(f));
    for (int f : {54, 60}) linearTable(f, blob(fdpAt(av, 8, 4), 1.0f, 0.8f, 0.8f), dirOf(f));
    linearTable(55, blob(fdpAt(av, 8, 5), 0.45f * head.mouthCornerX, 0.5f, 0.35f, Side::Upper), dirOf(55));
    linearTable(56, blob(fdpAt(av, 8, 6), 0.45f * head.mouthCornerX, 0.5f, 0.35f, Side::Upper), dirOf(56));
    linearTable(57, blob(fdpAt(av, 8, 7), 0.45f * head.mouthCornerX, 0.35f, 0.6f, Side::Lower), dirOf(57));
    linearTable(58, blob(fdpAt(av, 8, 8), 0.45f * head.mouthCornerX, 0.35f, 0.6f, Side::Lower), dirOf(58));
    // Nose.
    linearTable(61, blob(fdpAt(av, 9, 1), 0.5f, 0.6f, 0.4f), dirOf(61));
    linearTable(62, blob(fdpAt(av, 9, 2), 0.5f, 0.6f, 0.4f), dirOf(62));
    linearTable(63, blob(fdpAt(av, 9, 3), 1.0f, 0.9f, 0.5f, Side::Upper), dirOf(63));
    linearTable(64, blob(fdpAt(av, 9, 3), 0.8f, 1.2f, 0.5f, Side::Upper), dirOf(64));
    // Ears: each ear as a whole.
    const MeshPart earL{av.ears.firstVertex, av.ears.vertexCount / 2};
    const MeshPart earR{av.ears.firstVertex + av.ears.vertexCount / 2, av.ears.vertexCount / 2};
    auto none = [](int, Vec3, size_t) { return 0.0f; };
    linearTable(65, none, dirOf(65), {earL});
    linearTable(66, none, dirOf(66), {earR});
    linearTable(67, none, dirOf(67), {earL});
    linearTable(68, none, dirOf(68), {earR});
  }

 private:
  const FaceShape& shape;
  const HeadGrid& head;
  const InnerParts& parts;
  Avatar& av;
  const Mesh& mesh;
};

}  // namespace

void buildTables(const FaceShape& shape, const HeadGrid& head, const InnerParts& parts, Avatar& av) {
  TableBuilder(shape, head, parts, av).build();
}

}  // namespace eriface::avatar_build

// FaceDefTables evaluation: piecewise-linear FAP interpolation and the in-place deformer.
#include "face/face_def_table.hpp"

#include <algorithm>

#include "fap/expressions.hpp"
#include "fap/fap_table.hpp"

namespace eriface {

Vec3 FaceDefMesh::offset(size_t e, float v) const {
  const size_t n = intervals();
  if (n == 0 || v == 0.0f) return {};
  const Vec3* d = &displacements[e * n];
  Vec3 out;
  // Sum over intervals the part of [0, v] (or [v, 0]) that lies in each; the first and the
  // last interval extend to infinity.
  for (size_t k = 0; k < n; ++k) {
    float lo = borders[k], hi = borders[k + 1];
    if (k == 0) lo = -3.0e38f;
    if (k + 1 == n) hi = 3.0e38f;
    float a, b;
    if (v > 0) {
      a = std::max(lo, 0.0f);
      b = std::min(hi, v);
    } else {
      a = std::max(lo, v);
      b = std::min(hi, 0.0f);
    }
    if (b <= a) continue;
    float len = (v > 0) ? (b - a) : -(b - a);
    out += d[k] * len;
  }
  return out;
}

Mat3 headRotation(const FapFrame& f, const Fapu& fapu) {
  // + pitch = down = +angle about x (nose toward -y); + yaw = the face's left = +angle about
  // y (nose toward +x); + roll = right = +angle about z (top of head toward -x).
  const float pitch = f.get(48) * fapu.au, yaw = f.get(49) * fapu.au, roll = f.get(50) * fapu.au;
  return rotY(yaw) * rotX(pitch) * rotZ(roll);
}

Deformer::Deformer(const FaceDefTables& tables, Mesh& mesh) : tables_(tables), mesh_(mesh) {
  const size_t nv = mesh.vertexCount();
  isDynamic_.assign(nv, 0);
  isRotated_.assign(nv, 0);
  for (const auto& t : tables.byFap) {
    for (const auto& m : t.meshes)
      for (Index v : m.vertices) isDynamic_[v] = 1;
    if (t.hasTransform)
      for (uint32_t v = t.transform.firstVertex; v < t.transform.firstVertex + t.transform.vertexCount; ++v) {
        isDynamic_[v] = 1;
        isRotated_[v] = 1;
      }
  }
  for (size_t v = 0; v < nv; ++v)
    if (isDynamic_[v]) {
      dynamic_.push_back(static_cast<Index>(v));
      if (!isRotated_[v]) normalVertices_.push_back(static_cast<Index>(v));
    }
  std::vector<uint8_t> needsNormal(nv, 0);
  for (Index v : normalVertices_) needsNormal[v] = 1;
  auto idx = mesh.indices();
  for (size_t t = 0; t * 3 < idx.size(); ++t)
    if (needsNormal[idx[t * 3]] || needsNormal[idx[t * 3 + 1]] || needsNormal[idx[t * 3 + 2]])
      triangles_.push_back(static_cast<uint32_t>(t));
  // Only the non-rotated dynamic vertices get recomputed normals.
  for (Index v : dynamic_)
    if (isRotated_[v]) isDynamic_[v] = 0;
}

void Deformer::apply(const FapFrame& input, const Fapu& fapu) {
  const FapFrame f = expandHighLevel(input);  // a copy on the stack; no heap
  auto pos = mesh_.positions();
  auto nrm = mesh_.normals();
  auto neutral = mesh_.neutralPositions();
  auto neutralN = mesh_.neutralNormals();
  for (Index v : dynamic_) pos[v] = neutral[v];

  for (int n = 3; n <= kNumFaps; ++n) {
    if (n >= 48 && n <= 50) continue;
    const float value = f.get(n);
    if (value == 0.0f) continue;
    const FaceDefTable& t = tables_.byFap[static_cast<size_t>(n)];
    const float unit = fapu.of(fapInfo(n).unit);
    for (const FaceDefMesh& m : t.meshes)
      for (size_t e = 0; e < m.vertices.size(); ++e) pos[m.vertices[e]] += m.offset(e, value) * unit;
  }
  // Rigid transforms (eyeballs): rotation about the pivot; several FAPs may share a range
  // (yaw and pitch of one eye), so compose per range in FAP order.
  for (int n = 3; n <= kNumFaps; ++n) {
    const FaceDefTable& t = tables_.byFap[static_cast<size_t>(n)];
    if (!t.hasTransform) continue;
    const auto& tr = t.transform;
    for (uint32_t v = tr.firstVertex; v < tr.firstVertex + tr.vertexCount; ++v) nrm[v] = neutralN[v];
  }
  for (int n = 3; n <= kNumFaps; ++n) {
    const FaceDefTable& t = tables_.byFap[static_cast<size_t>(n)];
    if (!t.hasTransform) continue;
    const float angle = f.get(n) * fapu.au;
    if (angle == 0.0f) continue;
    const auto& tr = t.transform;
    Mat3 r;
    if (tr.axis.x != 0)
      r = rotX(angle * tr.axis.x);
    else if (tr.axis.y != 0)
      r = rotY(angle * tr.axis.y);
    else
      r = rotZ(angle * tr.axis.z);
    for (uint32_t v = tr.firstVertex; v < tr.firstVertex + tr.vertexCount; ++v) {
      pos[v] = tr.pivot + r * (pos[v] - tr.pivot);
      nrm[v] = r * nrm[v];
    }
  }
  mesh_.recomputeNormals(triangles_, normalVertices_, isDynamic_);
}

}  // namespace eriface

// MPEG-4 FaceDefTables: per FAP, piecewise-linear vertex displacements and rigid transforms,
// and the deformer that applies a FAP frame to a neutral mesh in place.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "face/mesh.hpp"
#include "fap/fap_frame.hpp"
#include "util/mat.hpp"

namespace eriface {

// FaceDefMesh: the vertices one FAP moves. The FAP range is cut at `borders` (sorted,
// containing 0); vertex i moves by displacement[i * intervals + k] per FAPU inside interval
// k = [borders[k], borders[k+1]]. For a value v the offsets of the intervals between 0 and v
// add up (MPEG-4 semantics); beyond the outermost borders the outermost interval extends.
// A displacement is dimensionless: 1.0 means "one model unit per (FAP count x FAPU)".
struct FaceDefMesh {
  std::vector<float> borders;
  std::vector<Index> vertices;
  std::vector<Vec3> displacements;  // vertices.size() * (borders.size() - 1)

  size_t intervals() const { return borders.empty() ? 0 : borders.size() - 1; }
  // Offset of entry e at FAP value v (in FAPU counts, not yet multiplied by the FAPU).
  Vec3 offset(size_t e, float v) const;
};

// FaceDefTransform: a rotation of a vertex range about a pivot, angle = value x AU about
// `axis` (the FAP's + direction by the right-hand rule). Used for eyeballs (23-26).
struct FaceDefTransform {
  uint32_t firstVertex = 0, vertexCount = 0;
  Vec3 pivot;
  Vec3 axis;  // unit vector
};

struct FaceDefTable {
  int fap = 0;
  std::vector<FaceDefMesh> meshes;  // usually one
  bool hasTransform = false;
  FaceDefTransform transform;
};

struct FaceDefTables {
  std::array<FaceDefTable, kNumFaps + 1> byFap;  // index = FAP number
  Vec3 headPivot;                                // FDP 7.1: FAPs 48-50 rotate the whole head about it
};

// Rigid head transform from FAPs 48 (pitch, + down), 49 (yaw, + left), 50 (roll, + right).
Mat3 headRotation(const FapFrame& f, const Fapu& fapu);

// Applies FAP frames to a mesh. Everything it needs is allocated in the constructor;
// apply() allocates nothing.
class Deformer {
 public:
  Deformer(const FaceDefTables& tables, Mesh& mesh);
  // Resets every vertex any FAP can move to neutral, adds the displacements of the frame's
  // FAPs (3-47, 51-68; FAP 2 expanded), applies eyeball rotations and recomputes normals.
  // Head rotation (48-50) is returned by headRotation(), not baked into the vertices.
  void apply(const FapFrame& frame, const Fapu& fapu);
  size_t dynamicVertexCount() const { return dynamic_.size(); }

 private:
  const FaceDefTables& tables_;
  Mesh& mesh_;
  std::vector<Index> dynamic_;         // vertices any FAP moves
  std::vector<uint8_t> isDynamic_;     // per vertex
  std::vector<Index> normalVertices_;  // dynamic vertices whose normals are recomputed
  std::vector<uint32_t> triangles_;    // triangles touching those
  std::vector<uint8_t> isRotated_;     // per vertex: moved by a transform (normals rotated)
};

}  // namespace eriface

// Fixed-capacity mesh storage and normal computation.
#include "face/mesh.hpp"

#include <cmath>
#include <limits>

#include "util/mat.hpp"

namespace eriface {

Mesh::Mesh(size_t maxVertices, size_t maxIndices) {
  if (maxVertices > std::numeric_limits<Index>::max() + size_t{1})
    throw std::length_error("Mesh: more vertices than 16-bit indices can address");
  positions_.reserve(maxVertices);
  normals_.reserve(maxVertices);
  neutral_.reserve(maxVertices);
  neutralNormals_.reserve(maxVertices);
  uv_.reserve(maxVertices);
  colors_.reserve(maxVertices);
  indices_.reserve(maxIndices);
}

Index Mesh::addVertex(Vec3 p, Vec2 uv, Rgba8 color) {
  if (positions_.size() == positions_.capacity())
    throw std::length_error("Mesh: vertex capacity " + std::to_string(positions_.capacity()) + " exceeded");
  positions_.push_back(p);
  normals_.push_back({0, 0, 1});
  uv_.push_back(uv);
  colors_.push_back(color);
  return static_cast<Index>(positions_.size() - 1);
}

void Mesh::addTriangle(Index a, Index b, Index c) {
  if (indices_.size() + 3 > indices_.capacity())
    throw std::length_error("Mesh: index capacity " + std::to_string(indices_.capacity()) + " exceeded");
  indices_.push_back(a);
  indices_.push_back(b);
  indices_.push_back(c);
}

void Mesh::finish() {
  for (auto& n : normals_) n = {0, 0, 0};
  for (size_t t = 0; t + 2 < indices_.size(); t += 3) {
    Index a = indices_[t], b = indices_[t + 1], c = indices_[t + 2];
    Vec3 n = cross(positions_[b] - positions_[a], positions_[c] - positions_[a]);
    normals_[a] += n;
    normals_[b] += n;
    normals_[c] += n;
  }
  for (auto& n : normals_) n = normalize(n);
  neutral_.assign(positions_.begin(), positions_.end());
  neutralNormals_.assign(normals_.begin(), normals_.end());
}

void Mesh::recomputeNormals(std::span<const uint32_t> triangles, std::span<const Index> vertices,
                            std::span<const uint8_t> dynamic) {
  for (Index v : vertices) normals_[v] = {0, 0, 0};
  for (uint32_t t : triangles) {
    Index a = indices_[t * 3], b = indices_[t * 3 + 1], c = indices_[t * 3 + 2];
    Vec3 n = cross(positions_[b] - positions_[a], positions_[c] - positions_[a]);
    if (dynamic[a]) normals_[a] += n;
    if (dynamic[b]) normals_[b] += n;
    if (dynamic[c]) normals_[c] += n;
  }
  for (Index v : vertices) normals_[v] = normalize(normals_[v]);
}

}  // namespace eriface

// A triangle mesh with fixed capacity: allocated once, never grown after building.
#pragma once

#include <cstdint>
#include <span>
#include <stdexcept>
#include <vector>

#include "fap/fap_types.hpp"

namespace eriface {

struct Vec2 {
  float u = 0, v = 0;
};

// RGB albedo and specular strength (alpha), 0..255 each.
struct Rgba8 {
  uint8_t r = 0, g = 0, b = 0, a = 0;
};

// 16-bit indices keep the mesh drawable on every GLES2 GPU (no OES_element_index_uint).
using Index = uint16_t;

class Mesh {
 public:
  Mesh() = default;
  Mesh(size_t maxVertices, size_t maxIndices);

  // Building (start-up only). Throws std::length_error past the capacity.
  Index addVertex(Vec3 p, Vec2 uv, Rgba8 color);
  void addTriangle(Index a, Index b, Index c);
  // Freezes the current positions as the neutral shape and computes smooth normals.
  void finish();

  size_t vertexCount() const { return positions_.size(); }
  size_t indexCount() const { return indices_.size(); }

  std::span<Vec3> positions() { return positions_; }
  std::span<const Vec3> positions() const { return positions_; }
  std::span<Vec3> normals() { return normals_; }
  std::span<const Vec3> normals() const { return normals_; }
  std::span<const Vec3> neutralPositions() const { return neutral_; }
  std::span<const Vec3> neutralNormals() const { return neutralNormals_; }
  std::span<const Vec2> uvs() const { return uv_; }
  std::span<Rgba8> colors() { return colors_; }
  std::span<const Rgba8> colors() const { return colors_; }
  std::span<const Index> indices() const { return indices_; }

  // Area-weighted normals of `vertices` (those with dynamic[v] != 0), summed over
  // `triangles` (indices into the triangle list), which must hold every triangle touching
  // them. Other vertices keep their normals. No allocation.
  void recomputeNormals(std::span<const uint32_t> triangles, std::span<const Index> vertices,
                        std::span<const uint8_t> dynamic);

 private:
  std::vector<Vec3> positions_, normals_, neutral_, neutralNormals_;
  std::vector<Vec2> uv_;
  std::vector<Rgba8> colors_;
  std::vector<Index> indices_;
};

}  // namespace eriface

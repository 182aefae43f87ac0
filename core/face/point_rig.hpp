// Driving a mesh from MPEG-4 feature points marked on it, for avatars without morph
// targets eriface knows: the FAPU by the standard's definitions on the neutral points, and
// per FAP a displacement field around the FAP's feature point, built as the built-in head's
// FaceDefTables are (the point moves exactly value x FAPU along the FAP's axis, its
// neighbourhood by a blob of the built-in head's widths). The blobs are reached along the
// mesh, its vertices that share a position and face alike welded (texture seams), so they
// do not reach the teeth or the eyeballs; a vertex is on the upper or the lower lip (lid) by
// which of the slit's middle points is nearer along the surface (lips pressed together may
// overlap in height), and beyond the corners by its height against the line through them.
// An eyeball that is a part of its own (the component of the pupil's point) turns with FAPs
// 23-26, the lids slide over it, and loose parts in the mouth below the lips (the lower
// teeth, the tongue) move with the jaw.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "fap/fap_frame.hpp"

namespace eriface {

struct FeaturePoint {
  FdpId id;
  Vec3 position;
};

// Feature points that do not make a usable rig: the message names the points and the fix.
class PointRigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// MPEG-4's FAPU (model units per FAP unit) on the neutral feature points: ES0 = 3.5.x-3.6.x,
// IRISD0 = 3.1.y-3.3.y (the mean with 3.2.y-3.4.y when those are given), ENS0 = 3.5.y-9.15.y,
// MNS0 = 9.15.y-2.2.y, MW0 = 8.3.x-8.4.x (2.4.x-2.5.x when 8.3 and 8.4 are not given).
// Throws PointRigError naming the missing points, or the distance that is not positive.
Fapu fapuFromPoints(std::span<const FeaturePoint> points);

class PointRig {
 public:
  // Builds the fields (start-up: allocates). `positions` and `normals` are the neutral mesh,
  // `triangles` its index list. Each point snaps to the nearest vertex; a point farther than a fifth of ES0
  // from every vertex is a PointRigError naming it.
  PointRig(std::span<const Vec3> positions, std::span<const Vec3> normals, std::span<const uint32_t> triangles,
           std::span<const FeaturePoint> points, const Fapu& fapu);

  // Adds the frame's deformation to `pos` and `nrm`, which hold the neutral mesh on entry
  // (FAP 2 expanded; 48-50, the head's rotation, are not applied). No allocation.
  void apply(const FapFrame& frame, std::span<Vec3> pos, std::span<Vec3> nrm);

  // The FAPs it moves, ascending.
  const std::vector<int>& faps() const { return faps_; }
  size_t movedVertices() const { return dynamic_.size(); }
  size_t eyeballs() const { return eyes_.size(); }
  Vec3 eyeballCentre(size_t i) const { return eyes_[i].centre; }
  float eyeballRadius(size_t i) const { return eyes_[i].radius; }
  // The vertex a point snapped to; -1 when the point was not given.
  int vertexOf(FdpId id) const;
  const Fapu& fapu() const { return fapu_; }

 private:
  struct Field {
    int fap;
    std::vector<uint32_t> vertex;
    std::vector<Vec3> perUnit;  // displacement per FAP count, in FAPU (times fapu.of(unit) in apply)
  };
  struct Turn {
    int fap;
    int eye;    // into eyes_
    Vec3 axis;  // x or y
  };
  struct Eye {
    std::vector<uint32_t> vertex;
    Vec3 centre;
    float radius;
  };
  struct LidVertex {
    uint32_t vertex;
    int eye;
    float radius;  // its neutral distance from the eyeball's centre
  };

  // The eyeball made of `component` (of the welded vertices), turned by FAPs 23 + e, 25 + e.
  int addEyeball(int e, uint32_t component, std::span<const Vec3> positions, std::span<const uint32_t> weldOf,
                 std::span<const uint32_t> componentOf);
  void prepareLids(std::span<const Vec3> positions, std::array<int, 2> eyeOf);
  void prepareNormals(std::span<const Vec3> positions, std::span<const uint32_t> weldOf, std::span<const uint8_t> side);

  Fapu fapu_;
  std::vector<int> pointVertex_;  // per dense FDP index
  std::vector<Field> fields_;
  std::vector<Turn> turns_;
  std::vector<Eye> eyes_;
  std::vector<LidVertex> lids_;
  std::vector<int> faps_;
  // Normals of the moved vertices: neutral + (welded normal now - welded normal at rest).
  std::vector<uint32_t> dynamic_;             // moved by a field, not by a turn
  std::vector<uint32_t> dynamicWeld_;         // per dynamic_ entry: its welded slot
  std::vector<uint32_t> ringTriangles_;       // triangles touching a dynamic vertex (first index)
  std::vector<uint32_t> triangles_;           // the mesh's index list (copied)
  std::vector<int32_t> slotOfVertex_;         // per vertex: welded slot, -1 when not dynamic
  std::vector<Vec3> restNormal_, nowNormal_;  // per welded slot
};

}  // namespace eriface

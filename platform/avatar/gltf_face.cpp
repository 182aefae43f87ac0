// Binding a morph scheme to a glTF avatar, and the per-frame blend.
#include "avatar/gltf_face.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "avatar/gltf_points.hpp"
#include "face/face_def_table.hpp"
#include "fap/fap_table.hpp"

namespace eriface {
namespace {

// The built-in avatar's proportions (AvatarParams' defaults, centimetres): FAPU0 / ES0.
constexpr float kEs = 6.3f, kIrisd = 1.2f, kEns = 4.5f, kMns = 2.0f, kMw = 5.0f;

const MorphScheme* bestScheme(const GltfAvatar& av) {
  const MorphScheme* best = nullptr;
  size_t bestHits = 0;
  for (const MorphScheme* s : morphSchemes()) {
    size_t hits = 0;
    for (const MorphRule& r : s->rules) hits += av.morphIndex(std::string(r.morph)) >= 0;
    if (hits > bestHits) {
      best = s;
      bestHits = hits;
    }
  }
  return best;
}

// The most any vertex of the morph moves along the FAP's + axis (times `sign`), in FAPU.
float fitFull(const GltfMorph& m, int fap, int sign, const Fapu& fapu) {
  const FapInfo& info = fapInfo(fap);
  const Vec3 axis = dirVector(info.plusDir);
  const float unit = fapu.of(info.unit);
  float most = 0;
  for (const Vec3& d : m.dPosition) most = std::max(most, static_cast<float>(sign) * dot(d, axis));
  return unit > 0 ? most / unit : 0;
}

}  // namespace

Fapu gltfFapu(const GltfAvatar& av) {
  if (av.fapuEs > 0) {
    Fapu f;
    f.irisd = av.fapuIrisd;
    f.es = av.fapuEs;
    f.ens = av.fapuEns;
    f.mns = av.fapuMns;
    f.mw = av.fapuMw;
    return f;
  }
  const float es0 = av.eyeSeparation > 0 ? av.eyeSeparation : 0.36f * (av.boundsMax.x - av.boundsMin.x);
  Fapu f;
  f.es = es0 / 1024;
  f.irisd = es0 * kIrisd / kEs / 1024;
  f.ens = es0 * kEns / kEs / 1024;
  f.mns = es0 * kMns / kEs / 1024;
  f.mw = es0 * kMw / kEs / 1024;
  return f;
}

GltfDrive gltfDriveNamed(std::string_view name) {
  if (name == "auto") return {};
  if (name == "points") return {nullptr, true};
  if (const MorphScheme* s = morphSchemeNamed(name)) return {s, false};
  throw std::invalid_argument("\"" + std::string(name) +
                              "\" is not a way to drive an avatar (auto, arkit, valid, points)");
}

GltfFace::GltfFace(GltfAvatar avatar, GltfDrive drive)
    : av_(std::move(avatar)), scheme_(drive.scheme), fapu_(gltfFapu(av_)), pivot_(av_.headPivot) {
  if (!drive.points && !scheme_) scheme_ = bestScheme(av_);
  if (drive.points || (!scheme_ && !av_.points.empty())) {
    scheme_ = nullptr;
    bindPoints();
  } else {
    bindMorphs();
  }
  weight_.assign(av_.morphs.size(), 0.0f);
  pos_ = av_.position;
  nrm_ = av_.normal;
}

void GltfFace::bindPoints() {
  if (av_.points.empty())
    throw AvatarFileError(av_.path + ": no feature points beside it (" + featurePointsPathFor(av_.path) +
                          "; the README's \"Avatars from glTF files\" says what it holds)");
  try {
    fapu_ = fapuFromPoints(av_.points);
    rig_.emplace(av_.position, av_.normal, av_.index, av_.points, fapu_);
  } catch (const PointRigError& e) {
    throw AvatarFileError(av_.pointsPath + ": " + e.what());
  }
}

void GltfFace::bindMorphs() {
  if (!scheme_)
    throw AvatarFileError(av_.path + ": none of its " + std::to_string(av_.morphs.size()) +
                          " morph targets has a name eriface drives (ARKit's blendshape names or the VALID "
                          "avatars'), and there are no feature points beside it (" +
                          featurePointsPathFor(av_.path) + "); see the README's \"Avatars from glTF files\"");
  for (const MorphRule& r : scheme_->rules) {
    const int m = av_.morphIndex(std::string(r.morph));
    if (m < 0) continue;
    const GltfMorph& morph = av_.morphs[static_cast<size_t>(m)];
    BoundRule b{m, r.fap, r.sign, r.full, r.share, r.full == 0 && morph.statedFull == 0};
    if (morph.statedFull > 0) b.full = morph.statedFull;
    if (b.fitted) b.full = fitFull(morph, r.fap, r.sign, fapu_);
    if (!(b.full > 1.0f)) continue;  // the morph does not move along the FAP's axis
    rules_.push_back(b);
  }
  if (rules_.empty())
    throw AvatarFileError(av_.path + ": its morph targets are named as in the " + std::string(scheme_->name) +
                          " scheme, but none moves the face along its FAP's axis");
}

void GltfFace::apply(const FapFrame& f) {
  if (rig_) {
    std::copy(av_.position.begin(), av_.position.end(), pos_.begin());
    std::copy(av_.normal.begin(), av_.normal.end(), nrm_.begin());
    rig_->apply(f, pos_, nrm_);
    return;
  }
  std::fill(weight_.begin(), weight_.end(), 0.0f);
  for (const BoundRule& r : rules_) {
    const float v = static_cast<float>(r.sign) * f.get(r.fap) / r.full;
    if (v > 0) weight_[static_cast<size_t>(r.morph)] += r.share * v;
  }
  std::copy(av_.position.begin(), av_.position.end(), pos_.begin());
  std::copy(av_.normal.begin(), av_.normal.end(), nrm_.begin());
  for (size_t m = 0; m < weight_.size(); ++m) {
    const float w = std::min(weight_[m], 1.0f);
    weight_[m] = w;
    if (w <= 0) continue;
    const GltfMorph& morph = av_.morphs[m];
    for (size_t k = 0; k < morph.vertex.size(); ++k) {
      pos_[morph.vertex[k]] += morph.dPosition[k] * w;
      nrm_[morph.vertex[k]] += morph.dNormal[k] * w;
    }
  }
}

Mat4 GltfFace::headModel(const FapFrame& f) const {
  const Mat3 r = headRotation(f, fapu_);
  return Mat4::fromRigid(r, pivot_ - r * pivot_);
}

std::string GltfFace::describe() const {
  char buf[200];
  if (rig_) {
    std::snprintf(buf, sizeof buf, "feature points: %zu points, %zu FAPs, %zu vertices moved, %zu eyeballs turned",
                  av_.points.size(), rig_->faps().size(), rig_->movedVertices(), rig_->eyeballs());
    return buf;
  }
  size_t morphs = 0;
  std::vector<char> seen(av_.morphs.size(), 0);
  for (const BoundRule& r : rules_)
    if (!seen[static_cast<size_t>(r.morph)]++) ++morphs;
  std::snprintf(buf, sizeof buf, "%s scheme: %zu of %zu rules, %zu of %zu morphs", std::string(scheme_->name).c_str(),
                rules_.size(), scheme_->rules.size(), morphs, av_.morphs.size());
  return buf;
}

}  // namespace eriface

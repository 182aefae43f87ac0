// Export of the built-in avatar through tinygltf's writer.
#include "avatar/gltf_export.hpp"

#include <tiny_gltf.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <sstream>
#include <vector>

#include "face/face_def_table.hpp"
#include "face/morph_schemes.hpp"
#include "fap/fap_table.hpp"

namespace eriface {
namespace {

constexpr float kMetres = 0.01f;  // the built-in avatar is in centimetres

// Appends `bytes` to buffer 0 as a new view and an accessor over it; returns the accessor.
int addAccessor(tinygltf::Model& m, const void* bytes, size_t size, int componentType, int type, size_t count,
                bool normalized, int target) {
  std::vector<unsigned char>& data = m.buffers[0].data;
  while (data.size() % 4) data.push_back(0);
  tinygltf::BufferView v;
  v.buffer = 0;
  v.byteOffset = data.size();
  v.byteLength = size;
  v.target = target;  // 0: none (the views of sparse data)
  data.insert(data.end(), static_cast<const unsigned char*>(bytes), static_cast<const unsigned char*>(bytes) + size);
  m.bufferViews.push_back(v);
  tinygltf::Accessor a;
  a.bufferView = static_cast<int>(m.bufferViews.size()) - 1;
  a.byteOffset = 0;
  a.componentType = componentType;
  a.type = type;
  a.count = count;
  a.normalized = normalized;
  m.accessors.push_back(a);
  return static_cast<int>(m.accessors.size()) - 1;
}

int addVec3(tinygltf::Model& m, const std::vector<float>& v, bool withBounds) {
  const int a = addAccessor(m, v.data(), v.size() * 4, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, v.size() / 3,
                            false, TINYGLTF_TARGET_ARRAY_BUFFER);
  // POSITION needs its bounds (glTF §3.7.2.1); so do the morph targets' POSITION.
  if (withBounds) {
    std::vector<double> lo(3, 1e30), hi(3, -1e30);
    for (size_t i = 0; i < v.size(); ++i) {
      lo[i % 3] = std::min(lo[i % 3], static_cast<double>(v[i]));
      hi[i % 3] = std::max(hi[i % 3], static_cast<double>(v[i]));
    }
    m.accessors[static_cast<size_t>(a)].minValues = lo;
    m.accessors[static_cast<size_t>(a)].maxValues = hi;
  }
  return a;
}

// A morph target's deltas as a sparse accessor (glTF §3.6.2.3): only the vertices that move,
// which keeps the file a tenth of its dense size. No vertex moves: an accessor of zeros.
int addSparseVec3(tinygltf::Model& m, const std::vector<float>& d, bool withBounds) {
  std::vector<uint32_t> at;
  std::vector<float> values;
  for (size_t v = 0; v * 3 < d.size(); ++v)
    if (d[3 * v] != 0 || d[3 * v + 1] != 0 || d[3 * v + 2] != 0) {
      at.push_back(static_cast<uint32_t>(v));
      values.insert(values.end(), {d[3 * v], d[3 * v + 1], d[3 * v + 2]});
    }
  tinygltf::Accessor a;
  a.bufferView = -1;
  a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  a.type = TINYGLTF_TYPE_VEC3;
  a.count = d.size() / 3;
  if (!at.empty()) {
    const int iv = addAccessor(m, at.data(), at.size() * 4, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR,
                               at.size(), false, 0);
    const int vv = addAccessor(m, values.data(), values.size() * 4, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3,
                               at.size(), false, 0);
    // The two helper accessors only lent their views.
    a.sparse.isSparse = true;
    a.sparse.count = static_cast<int>(at.size());
    a.sparse.indices.bufferView = m.accessors[static_cast<size_t>(iv)].bufferView;
    a.sparse.indices.byteOffset = 0;
    a.sparse.indices.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
    a.sparse.values.bufferView = m.accessors[static_cast<size_t>(vv)].bufferView;
    a.sparse.values.byteOffset = 0;
    m.accessors.resize(m.accessors.size() - 2);
  }
  if (withBounds) {
    a.minValues.assign(3, 0.0);
    a.maxValues.assign(3, 0.0);
    for (size_t i = 0; i < d.size(); ++i) {
      a.minValues[i % 3] = std::min(a.minValues[i % 3], static_cast<double>(d[i]));
      a.maxValues[i % 3] = std::max(a.maxValues[i % 3], static_cast<double>(d[i]));
    }
  }
  m.accessors.push_back(a);
  return static_cast<int>(m.accessors.size()) - 1;
}

std::vector<float> flat(std::span<const Vec3> v, float scale) {
  std::vector<float> out;
  out.reserve(v.size() * 3);
  for (const Vec3& p : v) {
    out.push_back(p.x * scale);
    out.push_back(p.y * scale);
    out.push_back(p.z * scale);
  }
  return out;
}

int addNode(tinygltf::Model& m, const char* name, Vec3 at) {
  tinygltf::Node n;
  n.name = name;
  n.translation = {at.x * kMetres, at.y * kMetres, at.z * kMetres};
  m.nodes.push_back(n);
  return static_cast<int>(m.nodes.size()) - 1;
}

// ARKit splits some FAPs in two: mouthUpperUpLeft and ...Right both follow lower_t_midlip.
// Each half takes its side of the face (+x is the face's left), blended over the middle
// centimetre so that the two at weight 1 make the whole deformation.
float sideShare(const std::string& name, bool shared, float xCm) {
  if (!shared) return 1;
  const float left = std::clamp(0.5f + xCm, 0.0f, 1.0f);
  if (name.size() > 4 && name.compare(name.size() - 4, 4, "Left") == 0) return left;
  if (name.size() > 5 && name.compare(name.size() - 5, 5, "Right") == 0) return 1 - left;
  return 1;
}

}  // namespace

float exportedFull(int fap, int sign) {
  switch (fap) {
    case 3:
      return 800;
    case 19:
    case 20:
      return sign > 0 ? 1024 : 300;
    case 12:
    case 13:
      return 400;
    case 37:
    case 38:
      return 200;
    case 41:
    case 42:
    case 15:
      return 400;
    default:
      return 300;
  }
}

std::string exportBuiltinGlb(const AvatarParams& params) {
  Avatar av = buildAvatar(params);
  Deformer deformer(av.tables, av.mesh);
  tinygltf::Model m;
  m.asset.version = "2.0";
  m.asset.generator = "eriface avatar export";
  m.buffers.resize(1);
  tinygltf::Value::Object fapu;
  fapu["irisd"] = tinygltf::Value(static_cast<double>(av.fapu.irisd * kMetres));
  fapu["es"] = tinygltf::Value(static_cast<double>(av.fapu.es * kMetres));
  fapu["ens"] = tinygltf::Value(static_cast<double>(av.fapu.ens * kMetres));
  fapu["mns"] = tinygltf::Value(static_cast<double>(av.fapu.mns * kMetres));
  fapu["mw"] = tinygltf::Value(static_cast<double>(av.fapu.mw * kMetres));
  tinygltf::Value::Object assetExtras;
  assetExtras["eriface_fapu"] = tinygltf::Value(fapu);
  m.asset.extras = tinygltf::Value(assetExtras);

  const std::vector<float> pos = flat(av.mesh.neutralPositions(), kMetres), nrm = flat(av.mesh.neutralNormals(), 1);
  std::vector<uint8_t> col;
  // COLOR_0 is linear; the built-in head's colours are seen through its shader's 1/1.15
  // gamma, a glTF viewer's through 1/2.2: raised to 2.2/1.15 they look alike.
  auto lin = [](uint8_t v) { return static_cast<uint8_t>(std::lround(255 * std::pow(v / 255.0, 2.2 / 1.15))); };
  for (const Rgba8& c : av.mesh.colors()) col.insert(col.end(), {lin(c.r), lin(c.g), lin(c.b), 255});
  tinygltf::Primitive p;
  p.mode = TINYGLTF_MODE_TRIANGLES;
  p.attributes["POSITION"] = addVec3(m, pos, true);
  p.attributes["NORMAL"] = addVec3(m, nrm, false);
  p.attributes["COLOR_0"] = addAccessor(m, col.data(), col.size(), TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
                                        TINYGLTF_TYPE_VEC4, col.size() / 4, true, TINYGLTF_TARGET_ARRAY_BUFFER);
  const auto idx = av.mesh.indices();
  p.indices = addAccessor(m, idx.data(), idx.size() * sizeof(Index), TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT,
                          TINYGLTF_TYPE_SCALAR, idx.size(), false, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
  tinygltf::Material mat;
  mat.name = "skin";
  mat.pbrMetallicRoughness.metallicFactor = 0;
  mat.pbrMetallicRoughness.roughnessFactor = 0.6;
  m.materials.push_back(mat);
  p.material = 0;

  // One target per morph the ARKit scheme names: every rule of it at one FAP value (its
  // first rule's exported value), the value the file states for the morph.
  std::vector<std::string> names;
  std::map<std::string, FapFrame> frames;
  std::map<std::string, float> full;
  for (const MorphRule& r : arkitScheme().rules) {
    const std::string name(r.morph);
    if (!frames.count(name)) {
      names.push_back(name);
      full[name] = exportedFull(r.fap, r.sign);
    }
    frames[name].set(r.fap, static_cast<float>(r.sign) * full[name]);
  }
  tinygltf::Value::Array targetNames, fulls;
  const FapFrame neutral;
  std::map<std::pair<int, int>, int> drivers;  // (FAP, side) → how many morphs it drives
  for (const MorphRule& r : arkitScheme().rules) ++drivers[{r.fap, r.sign}];
  for (const std::string& name : names) {
    bool shared = false;
    for (const MorphRule& r : arkitScheme().rules)
      if (r.morph == name && drivers[{r.fap, r.sign}] > 1) shared = true;
    deformer.apply(frames[name], av.fapu);
    std::vector<float> dp = flat(av.mesh.positions(), kMetres), dn = flat(av.mesh.normals(), 1);
    for (size_t i = 0; i < dp.size(); ++i) {
      const float share = sideShare(name, shared, av.mesh.neutralPositions()[i / 3].x);
      dp[i] = (dp[i] - pos[i]) * share;
      dn[i] = (dn[i] - nrm[i]) * share;
    }
    std::map<std::string, int> target;
    target["POSITION"] = addSparseVec3(m, dp, true);
    target["NORMAL"] = addSparseVec3(m, dn, false);
    p.targets.push_back(target);
    targetNames.push_back(tinygltf::Value(name));
    fulls.push_back(tinygltf::Value(static_cast<double>(full[name])));
  }
  deformer.apply(neutral, av.fapu);
  tinygltf::Mesh mesh;
  mesh.name = "eriface_head";
  mesh.primitives.push_back(p);
  mesh.weights.assign(names.size(), 0.0);
  tinygltf::Value::Object meshExtras;
  meshExtras["targetNames"] = tinygltf::Value(targetNames);
  meshExtras["eriface_fap_full"] = tinygltf::Value(fulls);
  mesh.extras = tinygltf::Value(meshExtras);
  m.meshes.push_back(mesh);

  tinygltf::Node head;
  head.name = "eriface_head";
  head.mesh = 0;
  m.nodes.push_back(head);
  tinygltf::Scene scene;
  scene.name = "eriface";
  scene.nodes = {0, addNode(m, "LeftEye", av.eyeCentre[0]), addNode(m, "RightEye", av.eyeCentre[1]),
                 addNode(m, "Head", av.tables.headPivot)};
  m.scenes.push_back(scene);
  m.defaultScene = 0;

  tinygltf::TinyGLTF writer;
  std::ostringstream out;
  if (!writer.WriteGltfSceneToStream(&m, out, false, true))
    throw std::runtime_error("tinygltf could not write the avatar");
  return out.str();
}

std::vector<FeaturePoint> exportedFeaturePoints(const AvatarParams& params) {
  const Avatar av = buildAvatar(params);
  std::vector<FeaturePoint> out;
  for (FdpId id : allFdps()) {
    const int v = av.fdpVertexOf(id);
    if (v >= 0) out.push_back({id, av.mesh.neutralPositions()[static_cast<size_t>(v)] * kMetres});
  }
  return out;
}

}  // namespace eriface

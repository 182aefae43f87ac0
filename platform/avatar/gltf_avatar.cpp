// glTF → GltfAvatar: tinygltf's model walked from the scene's roots; every triangle
// primitive's attributes read through its accessor (any component type, normalised or not,
// strided), skinned in the bind pose, cut at the neck, merged into one vertex list.
#include "avatar/gltf_avatar.hpp"

#include <tiny_gltf.h>
#include <webp/decode.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "avatar/glb_meshopt.hpp"
#include "avatar/gltf_points.hpp"
#include "util/mat.hpp"
#include "util/read_file.hpp"

namespace eriface {
namespace {

using tinygltf::Model;

struct Ctx {
  const Model& m;
  const std::string& name;
  AvatarFileError error(const std::string& what) const { return AvatarFileError(name + ": " + what); }
};

int componentCount(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR:
      return 1;
    case TINYGLTF_TYPE_VEC2:
      return 2;
    case TINYGLTF_TYPE_VEC3:
      return 3;
    case TINYGLTF_TYPE_VEC4:
      return 4;
    case TINYGLTF_TYPE_MAT4:
      return 16;
    default:
      return 0;
  }
}

// Component `c` of element `i` as a float (normalised integers to -1..1 / 0..1, glTF §3.11).
float component(const uint8_t* p, int type, bool normalized) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_FLOAT: {
      float f;
      std::memcpy(&f, p, 4);
      return f;
    }
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
      const float v = static_cast<float>(static_cast<int8_t>(*p));
      return normalized ? std::max(v / 127.0f, -1.0f) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return normalized ? *p / 255.0f : static_cast<float>(*p);
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      int16_t s;
      std::memcpy(&s, p, 2);
      return normalized ? std::max(s / 32767.0f, -1.0f) : static_cast<float>(s);
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      uint16_t s;
      std::memcpy(&s, p, 2);
      return normalized ? s / 65535.0f : static_cast<float>(s);
    }
    default: {  // UNSIGNED_INT: locate() lets no other type through
      uint32_t u;
      std::memcpy(&u, p, 4);
      return static_cast<float>(u);
    }
  }
}

// Where an accessor's elements are: checked to lie inside their bufferView and buffer.
struct Located {
  const uint8_t* base = nullptr;  // null: all zero (no bufferView, glTF §3.6.2.2)
  size_t stride = 0, count = 0;
  int components = 0, componentSize = 0, type = 0;
  bool normalized = false;
};

Located locate(const Ctx& c, int index, int want, const std::string& where) {
  if (index < 0 || static_cast<size_t>(index) >= c.m.accessors.size()) throw c.error(where + ": no such accessor");
  const tinygltf::Accessor& a = c.m.accessors[static_cast<size_t>(index)];
  Located l;
  l.components = componentCount(a.type);
  if (l.components < want)
    throw c.error(where + ": has " + std::to_string(l.components) + " components, " + std::to_string(want) + " needed");
  l.componentSize = tinygltf::GetComponentSizeInBytes(static_cast<uint32_t>(a.componentType));
  // glTF's six (§3.6.2.2): tinygltf also sizes INT and DOUBLE, which no accessor may have.
  const bool known =
      a.componentType == TINYGLTF_COMPONENT_TYPE_BYTE || a.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE ||
      a.componentType == TINYGLTF_COMPONENT_TYPE_SHORT || a.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT ||
      a.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT || a.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT;
  if (!known || l.componentSize <= 0)
    throw c.error(where + ": component type " + std::to_string(a.componentType) + " is not one of glTF's");
  l.type = a.componentType;
  l.normalized = a.normalized;
  l.count = a.count;
  // 16 million elements: far past any avatar a kiosk draws, and a file's own count is
  // trusted only so far (an accessor without data is zeros of its count).
  if (a.count > (16u << 20))
    throw c.error(where + ": " + std::to_string(a.count) + " elements, more than an avatar has");
  if (a.bufferView < 0) return l;
  if (static_cast<size_t>(a.bufferView) >= c.m.bufferViews.size()) throw c.error(where + ": no such bufferView");
  const tinygltf::BufferView& v = c.m.bufferViews[static_cast<size_t>(a.bufferView)];
  if (v.buffer < 0 || static_cast<size_t>(v.buffer) >= c.m.buffers.size()) throw c.error(where + ": no such buffer");
  const std::vector<unsigned char>& data = c.m.buffers[static_cast<size_t>(v.buffer)].data;
  const size_t elem = static_cast<size_t>(l.componentSize) * static_cast<size_t>(l.components);
  l.stride = v.byteStride ? v.byteStride : elem;
  if (v.byteOffset > data.size() || v.byteLength > data.size() - v.byteOffset || l.stride < elem ||
      (a.count > 0 && a.byteOffset + (a.count - 1) * l.stride + elem > v.byteLength))
    throw c.error(where + ": its elements lie outside its bufferView");
  l.base = data.data() + v.byteOffset + a.byteOffset;
  return l;
}

// A sparse accessor's indices and values (glTF §3.6.2.3), checked like the dense data.
void applySparse(const Ctx& c, const tinygltf::Accessor& a, int want, const Located& l, std::vector<float>& out,
                 const std::string& where) {
  const auto& s = a.sparse;
  if (s.count <= 0 || static_cast<size_t>(s.count) > a.count) throw c.error(where + ": a sparse count past its count");
  auto view = [&](int v, int offset, size_t elem, const char* part) {
    if (v < 0 || static_cast<size_t>(v) >= c.m.bufferViews.size() || offset < 0)
      throw c.error(where + ": sparse " + part + " without a bufferView");
    const tinygltf::BufferView& bv = c.m.bufferViews[static_cast<size_t>(v)];
    if (bv.buffer < 0 || static_cast<size_t>(bv.buffer) >= c.m.buffers.size())
      throw c.error(where + ": no such buffer");
    const auto& data = c.m.buffers[static_cast<size_t>(bv.buffer)].data;
    if (bv.byteOffset > data.size() || bv.byteLength > data.size() - bv.byteOffset ||
        static_cast<size_t>(offset) + static_cast<size_t>(s.count) * elem > bv.byteLength)
      throw c.error(where + ": sparse " + part + " lie outside their bufferView");
    return data.data() + bv.byteOffset + static_cast<size_t>(offset);
  };
  const int isz = tinygltf::GetComponentSizeInBytes(static_cast<uint32_t>(s.indices.componentType));
  if (isz != 1 && isz != 2 && isz != 4) throw c.error(where + ": sparse indices of an unknown type");
  const size_t elem = static_cast<size_t>(l.componentSize) * static_cast<size_t>(l.components);
  const uint8_t* ip = view(s.indices.bufferView, s.indices.byteOffset, static_cast<size_t>(isz), "indices");
  const uint8_t* vp = view(s.values.bufferView, s.values.byteOffset, elem, "values");
  for (size_t i = 0; i < static_cast<size_t>(s.count); ++i) {
    uint32_t at = 0;
    std::memcpy(&at, ip + i * static_cast<size_t>(isz), static_cast<size_t>(isz));  // little-endian
    if (at >= a.count) throw c.error(where + ": a sparse index past its count");
    for (int k = 0; k < want; ++k)
      out[at * static_cast<size_t>(want) + static_cast<size_t>(k)] =
          component(vp + i * elem + static_cast<size_t>(k * l.componentSize), l.type, l.normalized);
  }
}

// The accessor's elements, `want` components each (fewer in the file: an error).
std::vector<float> readAccessor(const Ctx& c, int index, int want, const char* what) {
  const std::string where = std::string(what) + " (accessor " + std::to_string(index) + ")";
  const Located l = locate(c, index, want, where);
  std::vector<float> out(l.count * static_cast<size_t>(want), 0.0f);
  for (size_t i = 0; l.base && i < l.count; ++i)
    for (int k = 0; k < want; ++k)
      out[i * static_cast<size_t>(want) + static_cast<size_t>(k)] =
          component(l.base + i * l.stride + static_cast<size_t>(k * l.componentSize), l.type, l.normalized);
  const tinygltf::Accessor& a = c.m.accessors[static_cast<size_t>(index)];
  if (a.sparse.isSparse) applySparse(c, a, want, l, out, where);
  return out;
}

std::vector<uint32_t> readIndices(const Ctx& c, const tinygltf::Primitive& p, size_t vertices) {
  std::vector<uint32_t> idx;
  if (p.indices < 0) {
    idx.resize(vertices);
    for (size_t i = 0; i < vertices; ++i) idx[i] = static_cast<uint32_t>(i);
  } else {
    const Located l = locate(c, p.indices, 1, "indices (accessor " + std::to_string(p.indices) + ")");
    if (c.m.accessors[static_cast<size_t>(p.indices)].sparse.isSparse) throw c.error("sparse indices are not read");
    if (l.type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE && l.type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
        l.type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
      throw c.error("indices that are not unsigned integers");
    idx.resize(l.count, 0);
    for (size_t i = 0; l.base && i < l.count; ++i) {
      const uint8_t* e = l.base + i * l.stride;
      if (l.componentSize == 1)
        idx[i] = *e;
      else if (l.componentSize == 2) {
        uint16_t s;
        std::memcpy(&s, e, 2);
        idx[i] = s;
      } else {
        std::memcpy(&idx[i], e, 4);
      }
    }
  }
  if (idx.size() % 3) throw c.error("a triangle list whose index count is not divisible by 3");
  for (uint32_t i : idx)
    if (i >= vertices) throw c.error("an index (" + std::to_string(i) + ") past the primitive's vertices");
  return idx;
}

Mat4 localMatrix(const tinygltf::Node& n) {
  Mat4 m;
  if (n.matrix.size() == 16) {
    for (size_t i = 0; i < 16; ++i) m.m[i] = static_cast<float>(n.matrix[i]);
    return m;
  }
  Mat4 t, r, s;
  if (n.translation.size() == 3)
    for (int i = 0; i < 3; ++i) t(i, 3) = static_cast<float>(n.translation[static_cast<size_t>(i)]);
  if (n.rotation.size() == 4) {
    const float x = static_cast<float>(n.rotation[0]), y = static_cast<float>(n.rotation[1]),
                z = static_cast<float>(n.rotation[2]), w = static_cast<float>(n.rotation[3]);
    r(0, 0) = 1 - 2 * (y * y + z * z);
    r(0, 1) = 2 * (x * y - z * w);
    r(0, 2) = 2 * (x * z + y * w);
    r(1, 0) = 2 * (x * y + z * w);
    r(1, 1) = 1 - 2 * (x * x + z * z);
    r(1, 2) = 2 * (y * z - x * w);
    r(2, 0) = 2 * (x * z - y * w);
    r(2, 1) = 2 * (y * z + x * w);
    r(2, 2) = 1 - 2 * (x * x + y * y);
  }
  if (n.scale.size() == 3)
    for (int i = 0; i < 3; ++i) s(i, i) = static_cast<float>(n.scale[static_cast<size_t>(i)]);
  return t * r * s;
}

// World matrix of every node reachable from the scene (others stay absent).
std::vector<Mat4> worldMatrices(const Ctx& c, std::vector<char>& reached) {
  const Model& m = c.m;
  std::vector<Mat4> world(m.nodes.size());
  reached.assign(m.nodes.size(), 0);
  std::vector<std::pair<int, Mat4>> stack;
  const int scene = m.defaultScene >= 0 ? m.defaultScene : 0;
  if (m.scenes.empty()) {
    for (size_t i = 0; i < m.nodes.size(); ++i) stack.push_back({static_cast<int>(i), Mat4{}});
  } else {
    if (static_cast<size_t>(scene) >= m.scenes.size()) throw c.error("the default scene does not exist");
    for (int n : m.scenes[static_cast<size_t>(scene)].nodes) stack.push_back({n, Mat4{}});
  }
  while (!stack.empty()) {
    auto [n, parent] = stack.back();
    stack.pop_back();
    if (n < 0 || static_cast<size_t>(n) >= m.nodes.size()) throw c.error("a node index past the node list");
    if (reached[static_cast<size_t>(n)]) throw c.error("node " + std::to_string(n) + " is reached twice (a cycle?)");
    reached[static_cast<size_t>(n)] = 1;
    world[static_cast<size_t>(n)] = parent * localMatrix(m.nodes[static_cast<size_t>(n)]);
    for (int ch : m.nodes[static_cast<size_t>(n)].children) stack.push_back({ch, world[static_cast<size_t>(n)]});
  }
  return world;
}

Vec3 apply(const Mat4& m, Vec3 p, float w) {
  return {m(0, 0) * p.x + m(0, 1) * p.y + m(0, 2) * p.z + m(0, 3) * w,
          m(1, 0) * p.x + m(1, 1) * p.y + m(1, 2) * p.z + m(1, 3) * w,
          m(2, 0) * p.x + m(2, 1) * p.y + m(2, 2) * p.z + m(2, 3) * w};
}

// Per vertex of a primitive: the matrix that takes it to the world in the bind pose.
std::vector<Mat4> vertexMatrices(const Ctx& c, const tinygltf::Node& node, const tinygltf::Primitive& p,
                                 const std::vector<Mat4>& world, const Mat4& nodeWorld, size_t vertices) {
  if (node.skin < 0) return std::vector<Mat4>(vertices, nodeWorld);
  if (static_cast<size_t>(node.skin) >= c.m.skins.size()) throw c.error("a node's skin does not exist");
  const tinygltf::Skin& skin = c.m.skins[static_cast<size_t>(node.skin)];
  std::vector<Mat4> jointMat(skin.joints.size());
  std::vector<float> ibm;
  if (skin.inverseBindMatrices >= 0) ibm = readAccessor(c, skin.inverseBindMatrices, 16, "inverseBindMatrices");
  if (!ibm.empty() && ibm.size() < 16 * skin.joints.size()) throw c.error("fewer inverse bind matrices than joints");
  for (size_t j = 0; j < skin.joints.size(); ++j) {
    const int jn = skin.joints[j];
    if (jn < 0 || static_cast<size_t>(jn) >= world.size()) throw c.error("a skin joint past the node list");
    Mat4 inv;
    if (!ibm.empty())
      std::copy(ibm.begin() + static_cast<long>(16 * j), ibm.begin() + static_cast<long>(16 * j + 16), inv.m.begin());
    jointMat[j] = world[static_cast<size_t>(jn)] * inv;
  }
  auto jt = p.attributes.find("JOINTS_0"), wt = p.attributes.find("WEIGHTS_0");
  if (jt == p.attributes.end() || wt == p.attributes.end())
    throw c.error("a skinned primitive without JOINTS_0 / WEIGHTS_0");
  const std::vector<float> joints = readAccessor(c, jt->second, 4, "JOINTS_0"),
                           weights = readAccessor(c, wt->second, 4, "WEIGHTS_0");
  if (joints.size() < 4 * vertices || weights.size() < 4 * vertices)
    throw c.error("JOINTS_0 / WEIGHTS_0 shorter than POSITION");
  std::vector<Mat4> out(vertices);
  for (size_t v = 0; v < vertices; ++v) {
    Mat4 s;
    s.m.fill(0);
    float total = 0;
    for (size_t k = 0; k < 4; ++k) {
      const float w = weights[4 * v + k];
      const size_t j = static_cast<size_t>(joints[4 * v + k]);
      if (w == 0) continue;
      if (j >= jointMat.size()) throw c.error("a vertex's joint past its skin's joints");
      for (size_t e = 0; e < 16; ++e) s.m[e] += w * jointMat[j].m[e];
      total += w;
    }
    out[v] = total > 0 ? s : nodeWorld;
  }
  return out;
}

std::string morphBaseName(std::string n) {
  const size_t dot = n.rfind('.');
  if (dot != std::string::npos) n = n.substr(dot + 1);
  // The VALID lower teeth name their copies of the face's jaw and viseme shapes "t_…".
  if (n.rfind("t_", 0) == 0) n = n.substr(2);
  return n;
}

std::vector<std::string> targetNames(const tinygltf::Mesh& mesh) {
  std::vector<std::string> names;
  if (mesh.extras.IsObject() && mesh.extras.Has("targetNames")) {
    const tinygltf::Value& v = mesh.extras.Get("targetNames");
    for (size_t i = 0; i < v.ArrayLen(); ++i)
      names.push_back(v.Get(static_cast<int>(i)).IsString() ? v.Get(static_cast<int>(i)).Get<std::string>() : "");
  }
  return names;
}

struct Builder {
  GltfAvatar av;
  std::map<std::string, size_t> morphOf;
  std::map<int, int> textureOfImage;
};

// Appends one primitive (its kept triangles) to the avatar.
void addPrimitive(const Ctx& c, Builder& b, const tinygltf::Node& node, const tinygltf::Mesh& mesh,
                  const tinygltf::Primitive& p, const std::vector<Mat4>& world, const Mat4& nodeWorld, float cutY) {
  if (p.mode != TINYGLTF_MODE_TRIANGLES && p.mode != -1) return;  // points and lines are not drawn
  auto pt = p.attributes.find("POSITION");
  if (pt == p.attributes.end()) throw c.error("mesh \"" + mesh.name + "\": a primitive without POSITION");
  const std::vector<float> pos = readAccessor(c, pt->second, 3, "POSITION");
  const size_t nv = pos.size() / 3;
  std::vector<float> nrm(nv * 3, 0.0f), uv(nv * 2, 0.0f);
  if (auto it = p.attributes.find("NORMAL"); it != p.attributes.end()) nrm = readAccessor(c, it->second, 3, "NORMAL");
  if (auto it = p.attributes.find("TEXCOORD_0"); it != p.attributes.end())
    uv = readAccessor(c, it->second, 2, "TEXCOORD_0");
  std::vector<float> col(nv * 3, 1.0f);
  if (auto it = p.attributes.find("COLOR_0"); it != p.attributes.end()) col = readAccessor(c, it->second, 3, "COLOR_0");
  if (nrm.size() < nv * 3 || uv.size() < nv * 2 || col.size() < nv * 3)
    throw c.error("NORMAL / TEXCOORD_0 / COLOR_0 shorter than POSITION");
  const std::vector<uint32_t> idx = readIndices(c, p, nv);
  const std::vector<Mat4> vm = vertexMatrices(c, node, p, world, nodeWorld, nv);
  std::vector<Vec3> wp(nv), wn(nv);
  for (size_t v = 0; v < nv; ++v) {
    wp[v] = apply(vm[v], {pos[3 * v], pos[3 * v + 1], pos[3 * v + 2]}, 1);
    wn[v] = normalize(apply(vm[v], {nrm[3 * v], nrm[3 * v + 1], nrm[3 * v + 2]}, 0));
  }
  // Triangles above the cut; the vertices they use appended in their order in the file.
  auto kept = [&](size_t t) { return wp[idx[t]].y >= cutY && wp[idx[t + 1]].y >= cutY && wp[idx[t + 2]].y >= cutY; };
  std::vector<int64_t> newIndex(nv, -1);
  for (size_t t = 0; t + 2 < idx.size(); t += 3)
    if (kept(t))
      for (size_t k = 0; k < 3; ++k) newIndex[idx[t + k]] = 0;
  for (size_t v = 0; v < nv; ++v) {
    if (newIndex[v] < 0) continue;
    newIndex[v] = static_cast<int64_t>(b.av.position.size());
    b.av.position.push_back(wp[v]);
    b.av.normal.push_back(wn[v]);
    b.av.uv.push_back(uv[2 * v]);
    b.av.uv.push_back(uv[2 * v + 1]);
    for (size_t k = 0; k < 3; ++k)
      b.av.colour.push_back(static_cast<uint8_t>(std::lround(std::clamp(col[3 * v + k], 0.0f, 1.0f) * 255)));
  }
  if (b.av.position.size() > (4u << 20) || b.av.index.size() > (24u << 20))
    throw c.error("more than 4 million vertices or 8 million triangles to draw: not an avatar a kiosk can show");
  GltfDraw d;
  d.firstIndex = static_cast<uint32_t>(b.av.index.size());
  for (size_t t = 0; t + 2 < idx.size(); t += 3)
    if (kept(t))
      for (size_t k = 0; k < 3; ++k) b.av.index.push_back(static_cast<uint32_t>(newIndex[idx[t + k]]));
  d.indexCount = static_cast<uint32_t>(b.av.index.size()) - d.firstIndex;
  if (d.indexCount == 0) return;
  if (p.material >= 0 && static_cast<size_t>(p.material) < c.m.materials.size()) {
    const tinygltf::Material& mat = c.m.materials[static_cast<size_t>(p.material)];
    d.doubleSided = mat.doubleSided;
    const auto& f = mat.pbrMetallicRoughness.baseColorFactor;
    for (size_t k = 0; k < 4 && k < f.size(); ++k) d.colour[k] = static_cast<float>(f[k]);
    const int tex = mat.pbrMetallicRoughness.baseColorTexture.index;
    if (tex >= 0 && static_cast<size_t>(tex) < c.m.textures.size()) {
      const tinygltf::Texture& t = c.m.textures[static_cast<size_t>(tex)];
      int image = t.source;
      if (auto e = t.extensions.find("EXT_texture_webp"); e != t.extensions.end() && e->second.Has("source"))
        image = e->second.Get("source").GetNumberAsInt();
      if (image >= 0 && static_cast<size_t>(image) < c.m.images.size()) {
        auto [it, fresh] = b.textureOfImage.emplace(image, static_cast<int>(b.textureOfImage.size()));
        d.texture = it->second;
        (void)fresh;
      }
    }
  }
  b.av.draws.push_back(d);
  // Morph targets: deltas through the same matrices (their linear part).
  const std::vector<std::string> names = targetNames(mesh);
  for (size_t ti = 0; ti < p.targets.size(); ++ti) {
    const std::string name =
        morphBaseName(ti < names.size() && !names[ti].empty() ? names[ti] : "target" + std::to_string(ti));
    auto [it, fresh] = b.morphOf.emplace(name, b.av.morphs.size());
    if (fresh) b.av.morphs.push_back(GltfMorph{name, {}, {}, {}, 0});
    GltfMorph& morph = b.av.morphs[it->second];
    if (mesh.extras.IsObject() && mesh.extras.Has("eriface_fap_full")) {
      const tinygltf::Value& full = mesh.extras.Get("eriface_fap_full");
      if (ti < full.ArrayLen() && full.Get(static_cast<int>(ti)).IsNumber()) {
        const double v = full.Get(static_cast<int>(ti)).GetNumberAsDouble();
        if (!(v > 0 && v < 1e5)) throw c.error("mesh \"" + mesh.name + "\": eriface_fap_full is not a FAP value");
        morph.statedFull = static_cast<float>(v);
      }
    }
    const auto& tgt = p.targets[ti];
    std::vector<float> dp(nv * 3, 0.0f), dn(nv * 3, 0.0f);
    if (auto a = tgt.find("POSITION"); a != tgt.end()) dp = readAccessor(c, a->second, 3, "morph POSITION");
    if (auto a = tgt.find("NORMAL"); a != tgt.end()) dn = readAccessor(c, a->second, 3, "morph NORMAL");
    if (dp.size() < nv * 3 || dn.size() < nv * 3) throw c.error("a morph target shorter than POSITION");
    for (size_t v = 0; v < nv; ++v) {
      if (newIndex[v] < 0) continue;
      const Vec3 p3{dp[3 * v], dp[3 * v + 1], dp[3 * v + 2]}, n3{dn[3 * v], dn[3 * v + 1], dn[3 * v + 2]};
      if (p3.x == 0 && p3.y == 0 && p3.z == 0 && n3.x == 0 && n3.y == 0 && n3.z == 0) continue;
      morph.vertex.push_back(static_cast<uint32_t>(newIndex[v]));
      morph.dPosition.push_back(apply(vm[v], p3, 0));
      morph.dNormal.push_back(apply(vm[v], n3, 0));
    }
  }
}

GltfTexture decodeImage(const Ctx& c, const tinygltf::Image& im) {
  std::vector<unsigned char> bytes;
  if (im.bufferView >= 0) {
    if (static_cast<size_t>(im.bufferView) >= c.m.bufferViews.size()) throw c.error("an image's bufferView is missing");
    const tinygltf::BufferView& v = c.m.bufferViews[static_cast<size_t>(im.bufferView)];
    if (v.buffer < 0 || static_cast<size_t>(v.buffer) >= c.m.buffers.size())
      throw c.error("an image's buffer is missing");
    const auto& data = c.m.buffers[static_cast<size_t>(v.buffer)].data;
    if (v.byteOffset > data.size() || v.byteLength > data.size() - v.byteOffset)
      throw c.error("image \"" + im.name + "\" lies outside its buffer");
    bytes.assign(data.begin() + static_cast<long>(v.byteOffset),
                 data.begin() + static_cast<long>(v.byteOffset + v.byteLength));
  } else {
    bytes = im.image;  // a data: URI, kept undecoded by the loader below
  }
  GltfTexture t;
  const std::string what = "image \"" + im.name + "\" (" + (im.mimeType.empty() ? "no MIME type" : im.mimeType) + ")";
  int w = 0, h = 0;
  if (WebPGetInfo(bytes.data(), bytes.size(), &w, &h)) {
    uint8_t* px = WebPDecodeRGBA(bytes.data(), bytes.size(), &w, &h);
    if (!px) throw c.error(what + ": the WebP data is corrupt");
    t.rgba.assign(px, px + static_cast<size_t>(w) * static_cast<size_t>(h) * 4);
    WebPFree(px);
  } else {
    cv::Mat bgr = cv::imdecode(bytes, cv::IMREAD_COLOR);
    if (bgr.empty()) throw c.error(what + ": not a WebP, PNG or JPEG image that can be decoded");
    cv::Mat rgba;
    cv::cvtColor(bgr, rgba, cv::COLOR_BGR2RGBA);
    w = rgba.cols;
    h = rgba.rows;
    t.rgba.assign(rgba.data, rgba.data + rgba.total() * 4);
  }
  t.width = w;
  t.height = h;
  return t;
}

// Keeps each image's encoded bytes; only the ones a material uses are decoded, later.
bool keepEncoded(tinygltf::Image* image, const int, std::string*, std::string*, int, int, const unsigned char* bytes,
                 int size, void*) {
  if (image->bufferView < 0 && bytes && size > 0) image->image.assign(bytes, bytes + size);
  image->width = image->height = 0;
  return true;
}

// asset.extras.eriface_fapu: {"irisd", "es", "ens", "mns", "mw"}, metres per FAP unit, all > 0.
void readStatedFapu(const Model& m, GltfAvatar& av) {
  const tinygltf::Value& x = m.asset.extras;
  if (!x.IsObject() || !x.Has("eriface_fapu")) return;
  const tinygltf::Value& f = x.Get("eriface_fapu");
  float v[5];
  const char* keys[5] = {"irisd", "es", "ens", "mns", "mw"};
  for (int i = 0; i < 5; ++i) {
    if (!f.IsObject() || !f.Has(keys[i]) || !f.Get(keys[i]).IsNumber() || !(f.Get(keys[i]).GetNumberAsDouble() > 0) ||
        !(f.Get(keys[i]).GetNumberAsDouble() < 1))
      throw AvatarFileError(av.path + ": asset.extras.eriface_fapu." + keys[i] + " is not a length in metres");
    v[i] = static_cast<float>(f.Get(keys[i]).GetNumberAsDouble());
  }
  av.fapuIrisd = v[0];
  av.fapuEs = v[1];
  av.fapuEns = v[2];
  av.fapuMns = v[3];
  av.fapuMw = v[4];
}

const tinygltf::Node* findNode(const Model& m, const char* name, size_t* at) {
  for (size_t i = 0; i < m.nodes.size(); ++i)
    if (m.nodes[i].name == name) {
      *at = i;
      return &m.nodes[i];
    }
  return nullptr;
}

}  // namespace

int GltfAvatar::morphIndex(const std::string& name) const {
  for (size_t i = 0; i < morphs.size(); ++i)
    if (morphs[i].name == name) return static_cast<int>(i);
  return -1;
}

namespace {

GltfAvatar load(const std::string& bytes, const std::string& name, const GltfLoadOptions& opt) {
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(keepEncoded, nullptr);
  Model m;
  std::string err, warn;
  bool ok;
  if (isGlb(bytes)) {
    const std::string glb = decodeMeshoptGlb(bytes, name);
    ok = loader.LoadBinaryFromMemory(&m, &err, &warn, reinterpret_cast<const unsigned char*>(glb.data()),
                                     static_cast<unsigned int>(glb.size()), "", tinygltf::REQUIRE_VERSION);
  } else {
    if (bytes.find("EXT_meshopt_compression") != std::string::npos)
      throw AvatarFileError(name + ": EXT_meshopt_compression is read only in .glb files");
    // No base directory: a .gltf must embed its buffers and images (data: URIs).
    ok = loader.LoadASCIIFromString(&m, &err, &warn, bytes.data(), static_cast<unsigned int>(bytes.size()),
                                    "/nonexistent", tinygltf::REQUIRE_VERSION);
  }
  if (!ok) {
    while (!err.empty() && (err.back() == '\n' || err.back() == ' ')) err.pop_back();
    throw AvatarFileError(name +
                          ": not a glTF 2.0 file eriface can read: " + (err.empty() ? "(no reason given)" : err));
  }
  const Ctx c{m, name};
  std::vector<char> reached;
  const std::vector<Mat4> world = worldMatrices(c, reached);
  Builder b;
  b.av.path = name;
  float cutY = -INFINITY;
  size_t neck = 0;
  if (opt.cutAtNeck && findNode(m, "Neck", &neck) && reached[neck]) {
    cutY = world[neck](1, 3) + 0.03f;  // the neck joint is low in the neck: the collar lies below this
    b.av.headOnly = true;
  }
  for (size_t n = 0; n < m.nodes.size(); ++n) {
    const tinygltf::Node& node = m.nodes[n];
    if (!reached[n] || node.mesh < 0) continue;
    if (static_cast<size_t>(node.mesh) >= m.meshes.size()) throw c.error("a node's mesh does not exist");
    const tinygltf::Mesh& mesh = m.meshes[static_cast<size_t>(node.mesh)];
    for (const auto& p : mesh.primitives) addPrimitive(c, b, node, mesh, p, world, world[n], cutY);
  }
  if (b.av.index.empty()) throw c.error("no triangles to draw (no mesh in the scene, or nothing above the neck)");
  readStatedFapu(m, b.av);
  b.av.textures.resize(b.textureOfImage.size());
  for (auto [image, slot] : b.textureOfImage)
    b.av.textures[static_cast<size_t>(slot)] = decodeImage(c, m.images[static_cast<size_t>(image)]);
  Vec3 lo = b.av.position[0], hi = lo;
  for (const Vec3& p : b.av.position) {
    lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
    hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
  }
  b.av.boundsMin = lo;
  b.av.boundsMax = hi;
  size_t head = 0;
  if (findNode(m, "Head", &head) && reached[head])
    b.av.headPivot = {world[head](0, 3), world[head](1, 3), world[head](2, 3)};
  else
    b.av.headPivot = {(lo.x + hi.x) / 2, lo.y, (lo.z + hi.z) / 2};
  size_t le = 0, re = 0;
  if (findNode(m, "LeftEye", &le) && findNode(m, "RightEye", &re) && reached[le] && reached[re]) {
    b.av.eyeMid = {(world[le](0, 3) + world[re](0, 3)) / 2, (world[le](1, 3) + world[re](1, 3)) / 2,
                   (world[le](2, 3) + world[re](2, 3)) / 2};
    const Vec3 d{world[le](0, 3) - world[re](0, 3), world[le](1, 3) - world[re](1, 3),
                 world[le](2, 3) - world[re](2, 3)};
    b.av.eyeSeparation = std::sqrt(dot(d, d));
  } else {
    b.av.eyeMid = {(lo.x + hi.x) / 2, lo.y + 0.62f * (hi.y - lo.y), hi.z};
  }
  return std::move(b.av);
}

}  // namespace

GltfAvatar loadGltfAvatarFromMemory(const std::string& bytes, const std::string& name, const GltfLoadOptions& opt) {
  try {
    return load(bytes, name, opt);
  } catch (const AvatarFileError&) {
    throw;
  } catch (const std::exception& e) {  // from tinygltf or the standard library (a size past reason)
    throw AvatarFileError(name + ": not a glTF 2.0 file eriface can read: " + e.what());
  }
}

GltfAvatar loadGltfAvatar(const std::string& path, const GltfLoadOptions& opt) {
  std::string bytes;
  try {
    bytes = readFileCapped(path, opt.maxFileBytes, "avatar");
  } catch (const FileReadError& e) {
    throw AvatarFileError(std::string(e.what()) + " ([avatar] file: a glTF 2.0 .glb or .gltf)");
  }
  GltfAvatar av = loadGltfAvatarFromMemory(bytes, path, opt);
  const std::string points = featurePointsPathFor(path);
  std::error_code ec;
  if (std::filesystem::exists(points, ec)) {
    av.points = readFeaturePoints(points);
    av.pointsPath = points;
  }
  return av;
}

}  // namespace eriface

// glTF avatars: the loader (plain and meshopt-compressed), the FAP → morph binding, bad
// files, and — when the shared data is there — the VALID avatar driven and drawn.
#include <gtest/gtest.h>
#include <meshoptimizer.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "avatar/glb_meshopt.hpp"
#include "avatar/gltf_export.hpp"
#include "avatar/gltf_points.hpp"
#include "avatar/gltf_view.hpp"
#include "face/face_def_table.hpp"
#include "fap/expressions.hpp"
#include "fap/fap_table.hpp"
#include "golden.hpp"
#include "util/alloc_count.hpp"

using namespace eriface;

namespace {

// A square face of 4 vertices (metres, facing +z), two triangles, one morph target that
// moves the two lower vertices 1 cm down: "jawOpen" (ARKit's name).
struct TinyMesh {
  std::vector<float> pos{-0.05f, 1.45f, 0.1f, 0.05f, 1.45f, 0.1f, 0.05f, 1.65f, 0.1f, -0.05f, 1.65f, 0.1f};
  std::vector<float> jaw{0, -0.01f, 0, 0, -0.01f, 0, 0, 0, 0, 0, 0, 0};
  std::vector<uint16_t> idx{0, 1, 2, 0, 2, 3};
};

std::string bytesOf(const void* p, size_t n) { return std::string(static_cast<const char*>(p), n); }

void pad4(std::string& s) {
  while (s.size() % 4) s.push_back('\0');
}

nlohmann::json tinyJson(const TinyMesh& m, size_t posOff, size_t jawOff, size_t idxOff, size_t binLen) {
  using nlohmann::json;
  json j;
  j["asset"] = {{"version", "2.0"}};
  j["scene"] = 0;
  j["scenes"] = json::array({{{"nodes", {0}}}});
  j["nodes"] = json::array({{{"mesh", 0}, {"name", "face"}}});
  j["buffers"] = json::array({{{"byteLength", binLen}}});
  j["bufferViews"] = json::array({{{"buffer", 0}, {"byteOffset", posOff}, {"byteLength", m.pos.size() * 4}},
                                  {{"buffer", 0}, {"byteOffset", jawOff}, {"byteLength", m.jaw.size() * 4}},
                                  {{"buffer", 0}, {"byteOffset", idxOff}, {"byteLength", m.idx.size() * 2}}});
  j["accessors"] = json::array({{{"bufferView", 0},
                                 {"componentType", 5126},
                                 {"count", 4},
                                 {"type", "VEC3"},
                                 {"min", {-0.05, 1.45, 0.1}},
                                 {"max", {0.05, 1.65, 0.1}}},
                                {{"bufferView", 1}, {"componentType", 5126}, {"count", 4}, {"type", "VEC3"}},
                                {{"bufferView", 2}, {"componentType", 5123}, {"count", 6}, {"type", "SCALAR"}}});
  j["meshes"] = json::array({{{"name", "face"},
                              {"primitives", json::array({{{"attributes", {{"POSITION", 0}}},
                                                           {"indices", 2},
                                                           {"targets", json::array({{{"POSITION", 1}}})}}})},
                              {"extras", {{"targetNames", {"jawOpen"}}}}}});
  return j;
}

std::string glb(const std::string& json, const std::string& bin) {
  std::string j = json, b = bin;
  while (j.size() % 4) j.push_back(' ');
  pad4(b);
  auto u32 = [](uint32_t v) { return bytesOf(&v, 4); };
  return u32(0x46546C67) + u32(2) + u32(static_cast<uint32_t>(28 + j.size() + b.size())) +
         u32(static_cast<uint32_t>(j.size())) + u32(0x4E4F534A) + j + u32(static_cast<uint32_t>(b.size())) +
         u32(0x004E4942) + b;
}

std::string tinyGlb(const TinyMesh& m = {}) {
  std::string bin = bytesOf(m.pos.data(), m.pos.size() * 4) + bytesOf(m.jaw.data(), m.jaw.size() * 4) +
                    bytesOf(m.idx.data(), m.idx.size() * 2);
  pad4(bin);
  return glb(tinyJson(m, 0, 48, 96, bin.size()).dump(), bin);
}

// The same mesh with its three views packed by meshoptimizer (EXT_meshopt_compression).
std::string tinyMeshoptGlb(const TinyMesh& m = {}) {
  auto encodeVerts = [](const std::vector<float>& v) {
    std::vector<unsigned char> out(meshopt_encodeVertexBufferBound(v.size() / 3, 12));
    out.resize(meshopt_encodeVertexBuffer(out.data(), out.size(), v.data(), v.size() / 3, 12));
    return std::string(out.begin(), out.end());
  };
  std::vector<unsigned> idx32(m.idx.begin(), m.idx.end());
  std::vector<unsigned char> ib(meshopt_encodeIndexBufferBound(idx32.size(), 4));
  ib.resize(meshopt_encodeIndexBuffer(ib.data(), ib.size(), idx32.data(), idx32.size()));
  const std::string p = encodeVerts(m.pos), jw = encodeVerts(m.jaw), ix(ib.begin(), ib.end());
  std::string bin = p;
  pad4(bin);
  const size_t jo = bin.size();
  bin += jw;
  pad4(bin);
  const size_t io = bin.size();
  bin += ix;
  pad4(bin);
  nlohmann::json j = tinyJson(m, 0, 48, 96, 112);
  j["buffers"] = nlohmann::json::array(
      {{{"byteLength", bin.size()}},
       {{"byteLength", 112}, {"extensions", {{"EXT_meshopt_compression", {{"fallback", true}}}}}}});
  const size_t srcOff[3] = {0, jo, io}, srcLen[3] = {p.size(), jw.size(), ix.size()};
  for (size_t v = 0; v < 3; ++v) {
    j["bufferViews"][v]["buffer"] = 1;
    j["bufferViews"][v]["extensions"]["EXT_meshopt_compression"] = {{"buffer", 0},
                                                                    {"byteOffset", srcOff[v]},
                                                                    {"byteLength", srcLen[v]},
                                                                    {"byteStride", v == 2 ? 2 : 12},
                                                                    {"count", v == 2 ? 6 : 4},
                                                                    {"mode", v == 2 ? "TRIANGLES" : "ATTRIBUTES"}};
  }
  j["extensionsUsed"] = {"EXT_meshopt_compression"};
  j["extensionsRequired"] = {"EXT_meshopt_compression"};
  return glb(j.dump(), bin);
}

std::string errorOf(const std::string& bytes, const std::string& name = "bad.glb") {
  try {
    GltfFace face(loadGltfAvatarFromMemory(bytes, name));
    return "";
  } catch (const AvatarFileError& e) {
    return e.what();
  }
}

}  // namespace

TEST(GltfFile, ATinyMeshLoadsWithItsMorph) {
  const GltfAvatar av = loadGltfAvatarFromMemory(tinyGlb(), "tiny.glb");
  ASSERT_EQ(av.position.size(), 4u);
  ASSERT_EQ(av.index.size(), 6u);
  ASSERT_EQ(av.morphs.size(), 1u);
  EXPECT_EQ(av.morphs[0].name, "jawOpen");
  EXPECT_EQ(av.morphs[0].vertex.size(), 2u) << "only the vertices it moves";
  EXPECT_FLOAT_EQ(av.position[2].y, 1.65f);
  EXPECT_FALSE(av.headOnly) << "no Neck joint: kept whole";
}

TEST(GltfFile, MeshoptCompressedIsTheSameMeshAsThePlainOne) {
  const GltfAvatar plain = loadGltfAvatarFromMemory(tinyGlb(), "plain.glb");
  const GltfAvatar packed = loadGltfAvatarFromMemory(tinyMeshoptGlb(), "packed.glb");
  ASSERT_EQ(packed.position.size(), plain.position.size());
  for (size_t i = 0; i < plain.position.size(); ++i) {
    EXPECT_EQ(packed.position[i].x, plain.position[i].x);
    EXPECT_EQ(packed.position[i].y, plain.position[i].y);
  }
  EXPECT_EQ(packed.index, plain.index);
  ASSERT_EQ(packed.morphs.size(), 1u);
  EXPECT_EQ(packed.morphs[0].dPosition.size(), plain.morphs[0].dPosition.size());
}

TEST(GltfFace, AFapDrivesItsMorphByTheAvatarsOwnUnits) {
  GltfFace face(loadGltfAvatarFromMemory(tinyGlb(), "tiny.glb"));
  EXPECT_EQ(face.scheme()->name, "arkit");
  ASSERT_EQ(face.rules().size(), 1u);
  const BoundRule& r = face.rules()[0];
  EXPECT_EQ(r.fap, 3);
  EXPECT_TRUE(r.fitted);
  // No eye joints: ES0 = 0.36 of the 10 cm width; MNS0 = ES0 * 2.0 / 6.3; 1 cm of jaw drop.
  const float mns = 0.036f * 2.0f / 6.3f / 1024;
  EXPECT_NEAR(r.full, 0.01f / mns, 1.0f);
  FapFrame f;
  f.set(3, r.full / 2);
  const uint64_t before = threadHeapAllocations();
  face.apply(f);
  EXPECT_EQ(threadHeapAllocations() - before, 0u) << "the blend allocates nothing";
  EXPECT_NEAR(face.weights()[0], 0.5f, 1e-4f);
  EXPECT_NEAR(face.positions()[0].y, 1.45f - 0.005f, 1e-5f);
  EXPECT_FLOAT_EQ(face.positions()[2].y, 1.65f) << "the upper vertices stay";
  f.set(3, -r.full);  // the jaw closing past neutral: jawOpen has no negative side
  face.apply(f);
  EXPECT_FLOAT_EQ(face.positions()[0].y, 1.45f);
  f.set(3, r.full * 3);  // past full: clamped
  face.apply(f);
  EXPECT_FLOAT_EQ(face.weights()[0], 1.0f);
}

TEST(GltfFile, BadFilesAreClearErrors) {
  EXPECT_NE(errorOf("hello, not a model", "notes.gltf").find("notes.gltf: not a glTF 2.0 file"), std::string::npos)
      << errorOf("hello, not a model", "notes.gltf");
  const std::string good = tinyGlb();
  for (size_t cut : {size_t{10}, size_t{40}, good.size() / 2, good.size() - 8}) {
    const std::string e = errorOf(good.substr(0, cut), "cut.glb");
    EXPECT_NE(e.find("cut.glb"), std::string::npos) << "cut at " << cut << ": " << e;
  }
  // No morph targets: loads, but nothing to drive.
  TinyMesh m;
  nlohmann::json j = tinyJson(m, 0, 48, 96, 108);
  j["meshes"][0]["primitives"][0].erase("targets");
  j["meshes"][0].erase("extras");
  std::string bin = bytesOf(m.pos.data(), 48) + bytesOf(m.jaw.data(), 48) + bytesOf(m.idx.data(), 12);
  EXPECT_NE(errorOf(glb(j.dump(), bin), "still.glb").find("none of its 0 morph targets"), std::string::npos);
  // A component type tinygltf sizes but glTF has not (DOUBLE).
  nlohmann::json dbl = tinyJson(m, 0, 48, 96, 108);
  dbl["accessors"][1]["componentType"] = 5130;
  EXPECT_NE(errorOf(glb(dbl.dump(), bin), "double.glb").find("component type 5130 is not one of glTF's"),
            std::string::npos)
      << errorOf(glb(dbl.dump(), bin), "double.glb");
  // An index past the vertices.
  TinyMesh far;
  far.idx[4] = 9;
  EXPECT_NE(errorOf(tinyGlb(far), "far.glb").find("an index (9) past"), std::string::npos) << errorOf(tinyGlb(far));
  // Corrupt meshopt bytes: the positions' stream header (the binary chunk's first byte).
  std::string packed = tinyMeshoptGlb();
  uint32_t jsonLen;
  std::memcpy(&jsonLen, packed.data() + 12, 4);
  packed[20 + jsonLen + 8] = 0x11;
  EXPECT_NE(errorOf(packed, "packed.glb").find("packed.glb: bufferView 0: meshopt data is corrupt"), std::string::npos)
      << errorOf(packed, "packed.glb");
  // Files that are not there or not files.
  EXPECT_THROW(loadGltfAvatar("/nonexistent/head.glb"), AvatarFileError);
  EXPECT_THROW(loadGltfAvatar("/tmp"), AvatarFileError);
}

TEST(GltfView, DrawsTheTinyMeshAndTheMorphMovesIt) {
  GltfView view(loadGltfAvatarFromMemory(tinyGlb(), "tiny.glb"), 96, 96, 1);
  FapFrame neutral, open;
  open.set(3, view.face().rules()[0].full);
  auto litRows = [&]() {
    cv::Mat rgba(96, 96, CV_8UC4, const_cast<uint8_t*>(view.rgba().data()));
    int lowest = -1;
    for (int y = 0; y < 96; ++y)
      if (rgba.at<cv::Vec4b>(y, 48)[0] > 200) lowest = y;
    return lowest;
  };
  view.render(neutral);
  const int before = litRows();
  view.render(open);
  const int after = litRows();
  EXPECT_GT(before, 40) << "the white square is drawn";
  EXPECT_GT(after, before) << "its lower edge moved down";
}

// eriface avatar export: the built-in head as glTF, loaded back, moves its feature points as
// the built-in FaceDefTables do for the same FAPs (within 1 % of the displacement, plus a
// hundredth of a millimetre for the float round trip). Two things a morph target cannot
// follow are left to the last check: the lids, which the built-in head moves along the
// eyeball's curve (a morph is a straight line: exact closed and open, off in between), and a
// morph that takes two FAPs (browDown: lowered and drawn in) at another ratio than exported.
TEST(GltfExport, TheBuiltInHeadComesBackWithTheSameFeaturePoints) {
  GltfFace face(loadGltfAvatarFromMemory(exportBuiltinGlb(), "head.glb"));
  EXPECT_EQ(face.scheme()->name, "arkit");
  EXPECT_EQ(face.rules().size(), arkitScheme().rules.size()) << "every ARKit rule finds its morph";
  for (const BoundRule& r : face.rules()) EXPECT_FALSE(r.fitted) << "the file states each morph's FAP value";
  Avatar av = buildAvatar();
  Deformer deformer(av.tables, av.mesh);
  auto frame = [](std::initializer_list<std::pair<int, float>> v) {
    FapFrame f;
    for (auto [n, x] : v) f.set(n, x);
    return f;
  };
  const FapFrame frames[] = {
      frame({{3, 400}, {12, 200}, {13, 200}, {6, 150}, {7, 150}}),
      frame({{3, 650}, {19, -160}, {20, -160}, {31, 260}, {32, 260}, {35, 230}, {36, 230}}),
      frame({{19, 1024}, {20, 1024}, {21, 200}, {22, 200}}),
      frame({{12, -200}, {13, -200}, {31, -150}, {32, -150}, {37, 150}, {38, 150}}),
      frame({{4, -200}, {5, -150}, {15, 300}, {14, 150}}),
  };
  int points = 0;
  for (const FapFrame& f : frames) {
    deformer.apply(f, av.fapu);
    face.apply(f);
    for (int n = 3; n <= 42; ++n) {
      if (!f.has(n)) continue;
      const int v = av.fdpVertexOf(fapInfo(n).fdp);
      if (v < 0) continue;
      const Vec3 builtIn = av.mesh.positions()[static_cast<size_t>(v)];
      const Vec3 moved = builtIn - av.mesh.neutralPositions()[static_cast<size_t>(v)];
      const Vec3 back = face.positions()[static_cast<size_t>(v)] * 100.0f;  // metres to centimetres
      const Vec3 err = back - builtIn;
      EXPECT_LE(std::sqrt(dot(err, err)), 0.01f * std::sqrt(dot(moved, moved)) + 0.001f)
          << "FAP " << n << " at " << f.get(n) << ": feature point " << int(fapInfo(n).fdp.group) << "."
          << int(fapInfo(n).fdp.index) << " moved " << std::sqrt(dot(moved, moved)) << " cm";
      ++points;
    }
  }
  EXPECT_GE(points, 25);
  // The lid half closed: the straight line misses the curve by about a millimetre.
  const FapFrame half = frame({{19, 512}});
  deformer.apply(half, av.fapu);
  face.apply(half);
  const int lid = av.fdpVertexOf(fapInfo(19).fdp);
  const Vec3 err = face.positions()[static_cast<size_t>(lid)] * 100.0f - av.mesh.positions()[static_cast<size_t>(lid)];
  EXPECT_LT(std::sqrt(dot(err, err)), 0.12f) << "cm, of a 6 mm travel";
}

// The glTF path's pictures (loader, morph blend, textured shader, camera), on the exported
// built-in head: golden images, looked at beside the built-in head's own.
TEST(GltfExport, GoldenImagesThroughTheGltfPath) {
  GltfView view(loadGltfAvatarFromMemory(exportBuiltinGlb(), "head.glb"), 320, 240, 2);
  auto bgr = [&](const FapFrame& f) {
    view.render(f);
    cv::Mat rgba(240, 320, CV_8UC4, const_cast<uint8_t*>(view.rgba().data())), out;
    cv::cvtColor(rgba, out, cv::COLOR_RGBA2BGR);
    return out;
  };
  compareGolden(ERIFACE_GOLDEN_DIR, "gltf-neutral", bgr(FapFrame{}));
  compareGolden(ERIFACE_GOLDEN_DIR, "gltf-joy", bgr(expressionFaps(Expression::Joy, 63)));
  compareGolden(ERIFACE_GOLDEN_DIR, "gltf-surprise", bgr(expressionFaps(Expression::Surprise, 63)));
}

// The feature-point file: what a bad one says, and the written one read back.
TEST(GltfPoints, TheFileIsCheckedAndReadsBackAsWritten) {
  const std::vector<FeaturePoint> pts = exportedFeaturePoints();
  ASSERT_GE(pts.size(), 60u);
  std::vector<FeaturePoint> back = parseFeaturePoints(featurePointsJson(pts), "head.fdp.json");
  std::sort(back.begin(), back.end(), [](const FeaturePoint& a, const FeaturePoint& b) {
    return fdpDenseIndex(a.id) < fdpDenseIndex(b.id);  // JSON objects have no order
  });
  ASSERT_EQ(back.size(), pts.size());
  for (size_t k = 0; k < pts.size(); ++k) {
    EXPECT_EQ(back[k].id, pts[k].id);
    EXPECT_NEAR(back[k].position.x, pts[k].position.x, 1e-6f);
    EXPECT_NEAR(back[k].position.y, pts[k].position.y, 1e-6f);
  }
  EXPECT_EQ(featurePointsPathFor("/var/lib/eriface/avatar.glb"), "/var/lib/eriface/avatar.fdp.json");
  const std::pair<const char*, const char*> bad[] = {
      {"[1, 2]", "not a JSON object"},
      {"{\"points\": {\"2.1\": [0, 0, 0]}}", "\"eriface_feature_points\" must be 1"},
      {"{\"eriface_feature_points\": 2, \"points\": {\"2.1\": [0, 0, 0]}}", "must be 1"},
      {"{\"eriface_feature_points\": 1, \"points\": {}}", "\"points\" must be an object"},
      {"{\"eriface_feature_points\": 1, \"points\": {\"2.99\": [0, 0, 0]}}", "\"2.99\" is not an MPEG-4 feature point"},
      {"{\"eriface_feature_points\": 1, \"points\": {\"chin\": [0, 0, 0]}}", "\"chin\" is not"},
      {"{\"eriface_feature_points\": 1, \"points\": {\"2.1\": [0, 0]}}", "point 2.1 must be [x, y, z]"},
      {"{\"eriface_feature_points\": 1, \"points\": {\"2.1\": [0, \"a\", 0]}}", "point 2.1 must be"},
      {"{\"eriface_feature_points\": 1, \"points\": {\"2.1\": [0, 1e300, 0]}}", "not a finite position"},
      {"{\"eriface_feature_points\": 1, ", "not a JSON object"},
  };
  for (auto [text, want] : bad) {
    try {
      (void)parseFeaturePoints(text, "x.fdp.json");
      ADD_FAILURE() << "no error for " << text;
    } catch (const AvatarFileError& e) {
      EXPECT_NE(std::string(e.what()).find(want), std::string::npos) << e.what();
      EXPECT_EQ(std::string(e.what()).rfind("x.fdp.json: ", 0), 0u) << e.what();
    }
  }
}

// Option (2): the exported head, driven by the feature points beside it, moves its points as
// the built-in FaceDefTables move the built-in head's (the jaw translates where the built-in
// one turns: within a quarter of its travel; the others within a tenth), allocating nothing.
TEST(GltfPoints, TheExportedHeadDrivenByItsFeaturePoints) {
  GltfAvatar av = loadGltfAvatarFromMemory(exportBuiltinGlb(), "head.glb");
  av.points = exportedFeaturePoints();
  av.pointsPath = "head.fdp.json";
  {
    GltfAvatar bare = av;
    bare.morphs.clear();
    EXPECT_NE(GltfFace(bare).rig(), nullptr) << "auto: no known morphs, feature points there";
    EXPECT_NE(GltfFace(av).scheme(), nullptr) << "auto: the ARKit morphs first";
    bare.points.clear();
    try {
      GltfFace none(bare);
      ADD_FAILURE() << "no error";
    } catch (const AvatarFileError& e) {
      EXPECT_NE(std::string(e.what()).find("head.fdp.json"), std::string::npos) << e.what();
    }
  }
  GltfFace face(av, gltfDriveNamed("points"));
  ASSERT_NE(face.rig(), nullptr);
  EXPECT_EQ(face.scheme(), nullptr);
  EXPECT_NEAR(face.fapu().es * 1024, 0.063f, 0.001f) << "ES0 in metres, from 3.5 and 3.6";
  Avatar builtIn = buildAvatar();
  Deformer deformer(builtIn.tables, builtIn.mesh);
  for (int n : {3, 4, 5, 6, 7, 12, 13, 19, 20, 21, 31, 32, 33, 35, 36}) {
    FapFrame f;
    f.set(n, 200);
    deformer.apply(f, builtIn.fapu);
    face.apply(f);
    const int v = builtIn.fdpVertexOf(fapInfo(n).fdp);
    const Vec3 want =
        builtIn.mesh.positions()[static_cast<size_t>(v)] - builtIn.mesh.neutralPositions()[static_cast<size_t>(v)];
    const int pv = face.rig()->vertexOf(fapInfo(n).fdp);
    const Vec3 got = (face.positions()[static_cast<size_t>(pv)] - av.position[static_cast<size_t>(pv)]) * 100.0f;
    Vec3 err = got - want;
    // The lids: along the FAP's axis. Off it they differ by design: the rig keeps a lid at its
    // distance from the eyeball's centre, the built-in head slides it on the face's surface.
    if (n >= 19 && n <= 22) {
      EXPECT_LT(std::fabs(err.z), 0.1f) << "cm, FAP " << n;
      err.z = 0;
    }
    EXPECT_LE(std::sqrt(dot(err, err)), (n == 3 ? 0.25f : 0.1f) * std::sqrt(dot(want, want)) + 0.001f)
        << "FAP " << n << ": " << got.x << " " << got.y << " " << got.z << " cm, built-in " << want.x << " " << want.y
        << " " << want.z;
  }
  FapFrame joy = expressionFaps(Expression::Joy, 63);
  const uint64_t before = heapAllocations();
  for (int i = 0; i < 3; ++i) face.apply(joy);
  EXPECT_EQ(heapAllocations() - before, 0u);
}

// Loaded from a path, the file beside it comes along; a broken one names itself.
TEST(GltfPoints, TheFileBesideTheAvatarIsRead) {
  const auto dir = std::filesystem::temp_directory_path() / "eriface-gltf-points";
  std::filesystem::create_directories(dir);
  const std::string glb = (dir / "head.glb").string(), fdp = (dir / "head.fdp.json").string();
  std::ofstream(glb, std::ios::binary) << exportBuiltinGlb();
  std::filesystem::remove(fdp);
  EXPECT_TRUE(loadGltfAvatar(glb).points.empty());
  std::ofstream(fdp) << featurePointsJson(exportedFeaturePoints());
  const GltfAvatar av = loadGltfAvatar(glb);
  EXPECT_EQ(av.points.size(), exportedFeaturePoints().size());
  EXPECT_EQ(av.pointsPath, fdp);
  std::ofstream(fdp) << "{\"eriface_feature_points\": 1, \"points\": {\"3.5\": [0, 0, 5]}}";
  try {
    GltfFace face(loadGltfAvatar(glb), gltfDriveNamed("points"));
    ADD_FAILURE() << "no error";
  } catch (const AvatarFileError& e) {
    EXPECT_NE(std::string(e.what()).find(fdp + ": the FAPU need feature points"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
}

// The pictures of the feature-point path: the exported head, its morphs set aside.
TEST(GltfPoints, GoldenImagesDrivenByTheFeaturePoints) {
  GltfAvatar av = loadGltfAvatarFromMemory(exportBuiltinGlb(), "head.glb");
  av.points = exportedFeaturePoints();
  GltfView view(std::move(av), 320, 240, 2, gltfDriveNamed("points"));
  auto bgr = [&](const FapFrame& f) {
    view.render(f);
    cv::Mat rgba(240, 320, CV_8UC4, const_cast<uint8_t*>(view.rgba().data())), out;
    cv::cvtColor(rgba, out, cv::COLOR_RGBA2BGR);
    return out;
  };
  compareGolden(ERIFACE_GOLDEN_DIR, "gltf-points-joy", bgr(expressionFaps(Expression::Joy, 63)));
  compareGolden(ERIFACE_GOLDEN_DIR, "gltf-points-surprise", bgr(expressionFaps(Expression::Surprise, 63)));
}

#ifdef ERIFACE_VALID_AVATAR
namespace {

// The vertex a morph moves most along `dir` (the one with the largest projection), among the
// vertices `keep` accepts; -1 when none.
int mostMoved(const GltfAvatar& av, const char* morph, Vec3 dir, const std::function<bool(Vec3)>& keep) {
  const int m = av.morphIndex(morph);
  if (m < 0) return -1;
  const GltfMorph& g = av.morphs[static_cast<size_t>(m)];
  int best = -1;
  float most = 0;
  for (size_t k = 0; k < g.vertex.size(); ++k) {
    const float d = dot(g.dPosition[k], dir);
    if (d > most && keep(av.position[g.vertex[k]])) {
      most = d;
      best = static_cast<int>(g.vertex[k]);
    }
  }
  return best;
}

// Feature points for the VALID avatar found from its own morphs, as a user would mark them by
// hand (the file has none; the test writes them nowhere): each the vertex its morph moves
// most, the pupils the front of the eyeballs, 9.15 the lowest midline point of the nose.
std::vector<FeaturePoint> pointsFromValidMorphs(const GltfAvatar& av) {
  const float mid = av.eyeMid.x, es = av.eyeSeparation;
  auto midline = [&](Vec3 q) { return std::fabs(q.x - mid) < 0.002f; };
  auto leftSide = [&](Vec3 q) { return q.x > mid; };
  auto rightSide = [&](Vec3 q) { return q.x < mid; };
  const Vec3 up{0, 1, 0}, down{0, -1, 0}, outL{1, 0, 0}, outR{-1, 0, 0};
  std::vector<FeaturePoint> pts;
  auto put = [&](uint8_t g, uint8_t i, int v) {
    if (v >= 0) pts.push_back({{g, i}, av.position[static_cast<size_t>(v)]});
  };
  // 2.1, the bottom of the chin: the lowest midline vertex the jaw carries at least half-way.
  {
    const GltfMorph& open = av.morphs[static_cast<size_t>(av.morphIndex("MouthOpen_h"))];
    float most = 0;
    for (size_t k = 0; k < open.vertex.size(); ++k) most = std::max(most, -open.dPosition[k].y);
    int chin = -1;
    for (size_t k = 0; k < open.vertex.size(); ++k) {
      const Vec3 q = av.position[open.vertex[k]];
      if (midline(q) && -open.dPosition[k].y > 0.5f * most &&
          (chin < 0 || q.y < av.position[static_cast<size_t>(chin)].y))
        chin = static_cast<int>(open.vertex[k]);
    }
    put(2, 1, chin);
  }
  std::vector<char> morphed(av.position.size(), 0);  // the skin (the teeth and eyes have few or none)
  for (const GltfMorph& g : av.morphs)
    for (uint32_t v : g.vertex) morphed[v] = 1;
  // The slit's middle: the highest midline vertex the jaw carries almost all the way (2.3),
  // and the lowest one of the skin above it that it does not move (2.2).
  {
    const GltfMorph& open = av.morphs[static_cast<size_t>(av.morphIndex("MouthOpen_h"))];
    std::vector<float> drop(av.position.size(), 0);
    float most = 0;
    for (size_t k = 0; k < open.vertex.size(); ++k) {
      drop[open.vertex[k]] = -open.dPosition[k].y;
      most = std::max(most, drop[open.vertex[k]]);
    }
    int lower = -1, upper = -1;
    for (size_t v = 0; v < av.position.size(); ++v)
      if (midline(av.position[v]) && drop[v] > 0.9f * most &&
          (lower < 0 || av.position[v].y > av.position[static_cast<size_t>(lower)].y))
        lower = static_cast<int>(v);
    for (size_t v = 0; lower >= 0 && v < av.position.size(); ++v)
      if (midline(av.position[v]) && morphed[v] && drop[v] < 0.1f * most &&
          av.position[v].y >= av.position[static_cast<size_t>(lower)].y && av.position[v].z > av.eyeMid.z &&
          (upper < 0 || av.position[v].y < av.position[static_cast<size_t>(upper)].y))
        upper = static_cast<int>(v);
    put(2, 2, upper);
    put(2, 3, lower);
  }
  // The corners: what the pucker draws in most.
  put(2, 4, mostMoved(av, "Kiss_h", outR, leftSide));
  put(2, 5, mostMoved(av, "Kiss_h", outL, rightSide));
  put(3, 1, mostMoved(av, "LeyeClose_h", down, leftSide));
  put(3, 2, mostMoved(av, "ReyeClose_h", down, rightSide));
  put(3, 3, mostMoved(av, "LlowLid_h", up, leftSide));
  put(3, 4, mostMoved(av, "RlowLid_h", up, rightSide));
  put(4, 1, mostMoved(av, "LbrowUp_h", up, leftSide));
  put(4, 2, mostMoved(av, "RbrowUp_h", up, rightSide));
  put(4, 5, mostMoved(av, "LLbrowUp_h", up, leftSide));
  put(4, 6, mostMoved(av, "RRbrowUp_h", up, rightSide));
  // The pupils: the foremost vertex near each eye joint that no morph moves (the eyeball).
  for (int e = 0; e < 2; ++e) {
    const Vec3 c = av.eyeMid + Vec3{(e == 0 ? 0.5f : -0.5f) * es, 0, 0};
    int best = -1;
    for (size_t v = 0; v < av.position.size(); ++v) {
      const Vec3 d = av.position[v] - c;
      if (!morphed[v] && std::fabs(d.x) < 0.04f * es && std::fabs(d.y) < 0.04f * es &&
          (best < 0 || av.position[v].z > av.position[static_cast<size_t>(best)].z))
        best = static_cast<int>(v);
    }
    put(3, static_cast<uint8_t>(5 + e), best);
  }
  // 9.15: on the midline, at least 12 mm above the upper lip, below the nose's tip, the skin
  // that faces down most (the septum's underside).
  const Vec3 lipUp = pts[1].position;
  int septum = -1;
  for (size_t v = 0; v < av.position.size(); ++v) {
    const Vec3 q = av.position[v];
    if (!midline(q) || q.y < lipUp.y + 0.012f || q.y > av.eyeMid.y - 0.03f || q.z < av.eyeMid.z) continue;
    if (septum < 0 || av.normal[v].y < av.normal[static_cast<size_t>(septum)].y) septum = static_cast<int>(v);
  }
  put(9, 15, septum);
  return pts;
}

}  // namespace

// Option (2) on a character the project did not make: the VALID avatar, its feature points
// found from its own morphs, driven by the rig instead of the morphs. The welded texture
// seams, the separate eyeballs and the skinned, quantised mesh all go through it.
TEST(GltfValid, DrivenByFeaturePointsMarkedOnItsMesh) {
  GltfAvatar av = loadGltfAvatar(ERIFACE_VALID_AVATAR);
  av.points = pointsFromValidMorphs(av);
  ASSERT_EQ(av.points.size(), 16u);
  const std::string out = std::string(ERIFACE_TEST_OUT) + "/gltf-valid";
  std::filesystem::create_directories(out);
  std::ofstream(out + "/points.fdp.json") << featurePointsJson(av.points);  // to look at, with the pictures
  GltfView view(std::move(av), 320, 320, 2, gltfDriveNamed("points"));
  const GltfFace& face = view.face();
  const PointRig& rig = *face.rig();
  EXPECT_EQ(rig.eyeballs(), 2u) << "the h_L_eye and h_R_eye meshes";
  EXPECT_NEAR(face.fapu().es * 1024, face.avatar().eyeSeparation, 0.1f * face.avatar().eyeSeparation)
      << "ES0 from the pupils found, against the eye joints";
  std::printf("VALID by feature points: %s\n", face.describe().c_str());
  for (size_t e = 0; e < rig.eyeballs(); ++e)
    std::printf("eyeball %zu at %.4f %.4f %.4f r %.4f; eye joints' middle %.4f %.4f %.4f\n", e, rig.eyeballCentre(e).x,
                rig.eyeballCentre(e).y, rig.eyeballCentre(e).z, rig.eyeballRadius(e), face.avatar().eyeMid.x,
                face.avatar().eyeMid.y, face.avatar().eyeMid.z);
  auto travel = [&](const FapFrame& f, FdpId id) {
    view.render(f);
    const int v = rig.vertexOf(id);
    return face.positions()[static_cast<size_t>(v)] - face.avatar().position[static_cast<size_t>(v)];
  };
  FapFrame smile;
  smile.set(12, 320);
  smile.set(13, 320);
  EXPECT_NEAR(travel(smile, {2, 4}).y, 320 * face.fapu().mns, 1e-4f) << "the corner rises by value x MNS";
  EXPECT_NEAR(travel(smile, {2, 2}).y, 0, 0.1f * 320 * face.fapu().mns) << "the upper lip's middle hardly";
  FapFrame open;
  open.set(3, 500);
  EXPECT_LT(travel(open, {2, 3}).y, -500 * face.fapu().mns) << "the lower lip drops with the jaw";
  EXPECT_NEAR(travel(open, {2, 2}).y, 0, 0.05f * 500 * face.fapu().mns) << "the upper lip stays";
  FapFrame blink;
  blink.set(19, 1024);
  blink.set(20, 1024);
  const float lidTravel = travel(blink, {3, 1}).y;
  EXPECT_NEAR(lidTravel, -1024 * face.fapu().irisd, 1e-4f);
  EXPECT_NEAR(travel(blink, {3, 3}).y, 0, 0.05f * std::fabs(lidTravel)) << "the lower lid stays";
  for (auto [name, f] : {std::pair{"points-joy", expressionFaps(Expression::Joy, 63)},
                         {"points-surprise", expressionFaps(Expression::Surprise, 63)},
                         {"points-blink", blink}}) {
    view.render(f);
    cv::Mat rgba(320, 320, CV_8UC4, const_cast<uint8_t*>(view.rgba().data())), bgr;
    cv::cvtColor(rgba, bgr, cv::COLOR_RGBA2BGR);
    cv::imwrite(out + "/" + name + ".png", bgr);
  }
}

// The VALID avatar (../shared/avatars, MIT): meshopt, quantised, skinned, WebP, 65 morphs.
TEST(GltfValid, TheHeadIsCutAtTheNeckAndASmileRaisesTheLipCorners) {
  GltfView view(loadGltfAvatar(ERIFACE_VALID_AVATAR), 320, 320, 2);
  const GltfFace& face = view.face();
  const GltfAvatar& av = face.avatar();
  EXPECT_TRUE(av.headOnly);
  EXPECT_EQ(face.scheme()->name, "valid");
  EXPECT_NEAR(av.eyeSeparation, 0.062f, 0.006f) << "metres, through the skin's matrices";
  EXPECT_GT(av.boundsMin.y, 1.40f);
  EXPECT_LT(av.boundsMax.y, 1.80f);
  ASSERT_EQ(av.textures.size(), 1u);
  EXPECT_EQ(av.textures[0].width, 2048);
  // The left lip corner: the vertex LsmileClose_h moves most.
  const int m = av.morphIndex("LsmileClose_h");
  ASSERT_GE(m, 0);
  const GltfMorph& smile = av.morphs[static_cast<size_t>(m)];
  size_t corner = 0;
  for (size_t k = 0; k < smile.vertex.size(); ++k)
    if (smile.dPosition[k].y > smile.dPosition[corner].y) corner = k;
  const uint32_t v = smile.vertex[corner];
  FapFrame neutral, joy;
  joy.set(12, 320);
  joy.set(13, 320);
  view.render(neutral);
  const Vec3 rest = face.positions()[v];
  cv::Mat a(320, 320, CV_8UC4, const_cast<uint8_t*>(view.rgba().data()));
  const cv::Mat neutralPic = a.clone();
  view.render(joy);
  EXPECT_GT(face.positions()[v].y - rest.y, 0.003f) << "the corner rises by millimetres";
  EXPECT_GT(face.positions()[v].x - rest.x, 0.002f) << "and draws out, to the face's left";
  cv::Mat diff;
  cv::absdiff(neutralPic, a, diff);
  cv::cvtColor(diff, diff, cv::COLOR_RGBA2GRAY);
  const cv::Rect mouth(100, 230, 120, 60), brow(100, 100, 120, 40);  // the mouth; the forehead
  EXPECT_GT(cv::sum(diff(mouth))[0], 10 * cv::sum(diff(brow))[0] + 10000) << "the picture changes at the mouth";
  const std::string out = std::string(ERIFACE_TEST_OUT) + "/gltf-valid";
  std::filesystem::create_directories(out);
  cv::Mat bgr;
  cv::cvtColor(neutralPic, bgr, cv::COLOR_RGBA2BGR);
  cv::imwrite(out + "/neutral.png", bgr);
  cv::cvtColor(a, bgr, cv::COLOR_RGBA2BGR);
  cv::imwrite(out + "/smile.png", bgr);
}
#endif

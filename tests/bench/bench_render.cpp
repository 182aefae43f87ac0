// Per-frame cost of deformation + draw + read-back through headless EGL (llvmpipe here).
#include <benchmark/benchmark.h>

#include "avatar/gltf_export.hpp"
#include "avatar/gltf_view.hpp"
#include "fap/expressions.hpp"
#include "render/avatar_view.hpp"

using namespace eriface;

// Joy and surprise in turn on `view` (an AvatarScreen of state.range(0) x range(1),
// supersampled range(2)): pose + draw + read-back per iteration.
static void poseDrawReadback(benchmark::State& state, AvatarScreen& view) {
  FapFrame joy = expressionFaps(Expression::Joy, 63), sur = expressionFaps(Expression::Surprise, 63);
  // Warm up: llvmpipe compiles the shaders on the first draws of a context.
  for (int k = 0; k < 5; ++k) view.render(k & 1 ? joy : sur);
  int i = 0;
  for (auto _ : state) {
    view.render((i++ & 1) ? joy : sur);
    benchmark::DoNotOptimize(view.rgba().data());
  }
  state.SetLabel(std::to_string(state.range(0)) + "x" + std::to_string(state.range(1)) + " supersample " +
                 std::to_string(state.range(2)));
}

static void BM_DeformDrawReadback(benchmark::State& state) {
  AvatarView view(AvatarParams{}, static_cast<int>(state.range(0)), static_cast<int>(state.range(1)),
                  static_cast<int>(state.range(2)));
  poseDrawReadback(state, view);
}
// Wall time: llvmpipe rasterises on its own threads.
BENCHMARK(BM_DeformDrawReadback)
    ->Args({320, 240, 1})
    ->Args({320, 240, 2})
    ->Args({640, 480, 1})
    ->Args({640, 480, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// The same through the glTF path: the exported built-in head (the same mesh and FAPs as
// above, blended morphs and the textured shader instead of FaceDefTables), and with the
// shared data the VALID avatar (16k vertices after the cut, a 2048² texture).
static void gltfFrames(benchmark::State& state, GltfAvatar avatar, GltfDrive drive = {}) {
  GltfView view(std::move(avatar), static_cast<int>(state.range(0)), static_cast<int>(state.range(1)),
                static_cast<int>(state.range(2)), drive);
  poseDrawReadback(state, view);
}
static void BM_GltfExportedHead(benchmark::State& state) {
  gltfFrames(state, loadGltfAvatarFromMemory(exportBuiltinGlb(), "head.glb"));
}
BENCHMARK(BM_GltfExportedHead)->Args({640, 480, 1})->Args({640, 480, 2})->Unit(benchmark::kMillisecond)->UseRealTime();
// The exported head driven by its feature points (the rig's fields instead of its morphs).
static GltfAvatar exportedWithPoints() {
  GltfAvatar av = loadGltfAvatarFromMemory(exportBuiltinGlb(), "head.glb");
  av.points = exportedFeaturePoints();
  return av;
}
static void BM_GltfExportedHeadByPoints(benchmark::State& state) {
  gltfFrames(state, exportedWithPoints(), gltfDriveNamed("points"));
}
BENCHMARK(BM_GltfExportedHeadByPoints)->Args({640, 480, 1})->Unit(benchmark::kMillisecond)->UseRealTime();
// The CPU side alone: the morph blend and the rig's fields for the same frames.
static void faceOnly(benchmark::State& state, GltfFace face) {
  FapFrame joy = expressionFaps(Expression::Joy, 63), sur = expressionFaps(Expression::Surprise, 63);
  int i = 0;
  for (auto _ : state) {
    face.apply((i++ & 1) ? joy : sur);
    benchmark::DoNotOptimize(face.positions().data());
  }
}
static void BM_GltfFaceMorphs(benchmark::State& state) { faceOnly(state, GltfFace(exportedWithPoints())); }
static void BM_GltfFacePoints(benchmark::State& state) {
  faceOnly(state, GltfFace(exportedWithPoints(), gltfDriveNamed("points")));
}
BENCHMARK(BM_GltfFaceMorphs)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_GltfFacePoints)->Unit(benchmark::kMicrosecond);
#ifdef ERIFACE_VALID_AVATAR
static void BM_GltfValid(benchmark::State& state) { gltfFrames(state, loadGltfAvatar(ERIFACE_VALID_AVATAR)); }
BENCHMARK(BM_GltfValid)->Args({640, 480, 1})->Args({640, 480, 2})->Unit(benchmark::kMillisecond)->UseRealTime();
#endif

static void BM_DeformOnly(benchmark::State& state) {
  Avatar a = buildAvatar();
  Deformer d(a.tables, a.mesh);
  FapFrame joy = expressionFaps(Expression::Joy, 63), sur = expressionFaps(Expression::Surprise, 63);
  int i = 0;
  for (auto _ : state) {
    d.apply((i++ & 1) ? joy : sur, a.fapu);
    benchmark::DoNotOptimize(a.mesh.positions().data());
  }
}
BENCHMARK(BM_DeformOnly)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();

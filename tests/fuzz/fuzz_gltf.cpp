// The avatar file: the .glb container, the meshopt pre-pass, tinygltf's parse, the
// accessors, skins and morphs read from it, and the FAP → morph binding. Anything but a
// clean AvatarFileError is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "avatar/gltf_face.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  try {
    eriface::GltfFace face(eriface::loadGltfAvatarFromMemory(bytes, "fuzz.glb"));
    eriface::FapFrame f;
    for (int n = 3; n <= 60; ++n) f.set(n, static_cast<float>((n * 37) % 600 - 300));
    face.apply(f);
  } catch (const eriface::AvatarFileError&) {
  }
  return 0;
}

// The binary glTF container and the EXT_meshopt_compression pre-pass.
//
// tinygltf 2.7 (Debian 12) does not know EXT_meshopt_compression and refuses the file at the
// extension's fallback buffer (a byteLength with no data behind it). This pass decodes every
// compressed bufferView with meshoptimizer into one new binary chunk, points the views at it,
// drops the fallback buffers and the extension, and gives back a .glb tinygltf reads as is.
#pragma once

#include <string>

namespace eriface {

// True if `bytes` start with the .glb magic.
bool isGlb(const std::string& bytes);

// `glb` rewritten without EXT_meshopt_compression (unchanged if it does not use it). Throws
// AvatarFileError naming `name` for a broken container, a view whose data lie outside the
// file, or compressed data meshoptimizer refuses.
std::string decodeMeshoptGlb(const std::string& glb, const std::string& name);

}  // namespace eriface

// Labelled sequences (the `eriface synth` layout: video.avi, labels.fap, meta.json) turned
// into aligned canonical faces and ERIs against each sequence's neutral opening.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "eri/engine.hpp"
#include "eri/eri.hpp"
#include "eri/flow.hpp"
#include "fap/fap_frame.hpp"

namespace eriface {

struct LoadedSequence {
  std::string dir;
  // Per frame, the engine's input: the masked ERI (Q12), then each flow patch's features
  // (Q9) when patches were given; empty where no face was found.
  std::vector<std::vector<int16_t>> eriQ12;
  FapSequence labels;
  NeutralRecord neutral;
  double neutralResidual = 0;  // mean |ERI - 1| inside the mask over the neutral frames
  // Per frame: the eye centres meta.json gives (synthetic truth or the teacher's; none where
  // it has none), and where the alignment put the canonical face's eyes (none: no face).
  std::vector<std::optional<EyePair>> eyeTruth, eyesFound;
  // Per frame, the head's yaw (FAP 49) the registration found (none: not registered), which
  // the device shows instead of the model's estimate (VisionStage::estimateInto).
  std::vector<std::optional<float>> yawFound;
  // Frames at the start that repeat the neutral frames (a labelled real person's neutral
  // block, meta.json "neutral": {"block": N}): they calibrate but are not scored or learnt
  // from, being copies of frames that come again in the sequence.
  int repeatedNeutral = 0;
  // A real person labelled by the landmark teacher (meta.json lists "labelled_faps"): only
  // those FAPs are labelled, and only in frames where it found the face.
  bool realPerson = false;
};

// How a model's training frames were aligned, as its summary's "alignment" says (reduce
// aligns the frames it refits on the same way).
inline constexpr const char* kOracleAlignment = "meta.json eye centres (oracle)";
inline constexpr const char* kDeviceAlignment = "the device's face tracker and registration (detector)";

enum class Alignment {
  Oracle,    // the eye centres meta.json gives (synthetic data: the truth; real: the teacher's)
  Detector,  // the product's: LBP face tracker, eye locator, registration to the neutral
};

// Aligns every frame and takes the first `neutralFrames` frames as the neutral face;
// `flows` (empty: none) also measures each patch's flow from the neutral patch; `light` is
// the ERI's light normalisation.
// Frames where the detector found no usable face get an empty ERI. Throws UsageError
// naming the file when something is missing or the frame counts disagree.
LoadedSequence loadSequence(const std::string& dir, const CanonicalGeometry& g, const std::vector<uint16_t>& mask,
                            Alignment alignment = Alignment::Oracle, int neutralFrames = 24,
                            std::span<const FlowPatch> flows = {}, EriLight light = EriLight::None);

// Loads every folder of `dirs` (as loadSequence does) on up to `threads` threads (0: one
// per core) and hands each to `use` on the calling thread, in the order of `dirs`, as soon
// as it and those before it are loaded; a sequence is freed once used. The first folder
// (in that order) that fails to load throws its error here, after the others stopped.
// Decoding and aligning a sequence is independent of the others, so a two-core machine
// loads a training set in about half the time.
void forEachSequence(const std::vector<std::string>& dirs, const CanonicalGeometry& g,
                     const std::vector<uint16_t>& mask, Alignment alignment, std::span<const FlowPatch> flows,
                     EriLight light, const std::function<void(size_t index, LoadedSequence& s)>& use,
                     unsigned threads = 0);

// The left-right mirror of an engine input (the canonical frame, its mask and the flow
// patches' feature windows are symmetric about the face's midline): entry k of the mirrored
// input is sign[k] times entry from[k] of the frame's. The ERI's pixels trade places; in
// each flow patch, cell (i, j) trades with (cellsX - 1 - i, j) and the x component changes
// sign. Throws std::logic_error when the mask or a patch is not symmetric.
struct InputMirror {
  InputMirror(const CanonicalGeometry& g, const std::vector<uint16_t>& mask, const FlowPatches& flows);
  std::vector<size_t> from;
  std::vector<float> sign;
};

}  // namespace eriface

// A person's own model (enrollment, issue 21): per FAP, a linear correction of the generic
// model's estimate, fitted on the device from the frames a visitor took while copying the
// avatar. Its input is the generic model's estimates of the expression FAPs and the leading
// eigen-ERI features of the frame; its output replaces the generic estimate of the FAPs the
// enrollment moved (the others keep the generic one).
//
// Fixed point on the device: z = (features Q12 as they leave the projection, then each
// generic estimate in Q4); each output is sum_k weightQ[k] * z[k] / 2^shift + bias, summed in
// int64. The float twin (applyPersonalFloat) takes the same z as real numbers.
//
// File `<state_dir>/personal.erip`, format "ERIP" version 1 in the project's codec: magic,
// version, the generic model's key (the CRC-32 its .erim file ends with: a personal model applies to the
// model it was fitted on only), feature count, the input FAPs, per output its FAP, bias
// (float), shift, weights (int32) and its fit's figures, then the CRC-32 of all before it.
#pragma once

#include <cstdint>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "eri/model.hpp"

namespace eriface {

class PersonalModelError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

inline constexpr const char* kPersonalFileName = "personal.erip";
inline constexpr size_t kMaxPersonalBytes = size_t{1} << 20;
// Generic estimates enter in Q4 (1/16 FAPU); their magnitude is clamped to this (FAPU).
inline constexpr float kPersonalMaxFap = 8000.0f;

struct PersonalOutput {
  int fap = 0;
  float bias = 0;
  int shift = 0;                 // weightQ = round(weight * 2^shift), weight per unit of z
  std::vector<int32_t> weightQ;  // one per input (PersonalModel::inputs())
  // The fit, for the journal and `model info`: leave-one-expression-out RMSE (FAPU, against
  // the shown FAPs) of this correction and of the generic estimate rescaled (gain and
  // offset only), and the ridge chosen (0: only the rescale).
  float cvRmse = 0, rescaleCvRmse = 0, ridge = 0;
};

struct PersonalModel {
  static constexpr uint32_t kVersion = 1;
  uint32_t modelKey = 0;       // personalModelKey() of the generic model
  int featureCount = 0;        // leading eigen-ERI features (Q12) in z
  std::vector<int> inputFaps;  // generic estimates (Q4) in z, after the features
  std::vector<PersonalOutput> outputs;
  // What the enrollment saw (for the journal): frames used, expressions accepted.
  int frames = 0, expressions = 0;

  size_t inputs() const { return static_cast<size_t>(featureCount) + inputFaps.size(); }
  bool empty() const { return outputs.empty(); }
};

// The key a personal model records of the generic model it corrects.
uint32_t personalModelKey(const EriModel& m);

// The inputs a personal model for `generic` reads (no outputs yet): its leading `features`
// eigen-ERI features (at most J) and the generic estimates of its FAPs but head pose (48-50).
inline constexpr int kPersonalFeatures = 10;
PersonalModel personalLayout(const EriModel& generic, int features = kPersonalFeatures);

// Applies a personal model inside the engine's frame: fixed, after construction nothing
// allocates. Built for one generic model (throws PersonalModelError when the personal model
// was fitted on another, or names FAPs or features the model lacks).
class PersonalApplier {
 public:
  PersonalApplier(const EriModel& generic, const PersonalModel& p);
  // `features` (Q12, the engine's projection) and `faps` (the generic estimates, one per
  // model FAP) in; the outputs' FAPs of `faps` are replaced by the personal estimates.
  void apply(std::span<const int16_t> features, std::span<float> faps);
  // The integer input of one frame (what apply() computes from).
  std::span<const int32_t> input(std::span<const int16_t> features, std::span<const float> faps);
  const PersonalModel& model() const { return p_; }

 private:
  PersonalModel p_;
  std::vector<int> inputIndex_, outputIndex_;  // model FAP indices
  std::vector<int32_t> z_;
};

// The float twin: the same weights per real unit, over the unrounded features (real, the
// float projection's) and generic estimates (FAPU, in the order of inputFaps).
float applyPersonalFloat(const PersonalOutput& o, const PersonalModel& p, std::span<const float> features,
                         std::span<const float> inputFaps);
// The generic estimate in Q4, clamped to +-kPersonalMaxFap.
int32_t personalFapQ4(float fap);

std::string encodePersonal(const PersonalModel& p);
// Throws PersonalModelError naming `source` and what is wrong.
PersonalModel decodePersonal(std::string_view bytes, const std::string& source);

}  // namespace eriface

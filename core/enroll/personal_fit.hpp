// The personal model's fit (enrollment, issue 21): per FAP the enrollment moved, a ridge
// regression of the shown FAP on the generic model's estimates and the leading eigen-ERI
// features of the accepted frames, its ridge chosen by leave-one-expression-out
// cross-validation among a few values and "only rescale the generic estimate" (gain and
// offset, kept where it beats the generic estimate on held-out halves of the expressions).
// Runs on the device, off the frame path (it allocates): 15-48 ms here for the default
// plan (README, "Enrollment").
#pragma once

#include <vector>

#include "eri/model.hpp"
#include "eri/personal.hpp"
#include "pipeline/enrollment.hpp"

namespace eriface {

struct PersonalFitParams {
  // Ridge strengths tried, per sample on standardised inputs (the rescale-only fit is
  // always a candidate too).
  std::vector<double> ridges = {0.01, 0.03, 0.1, 0.3, 1, 3};
  // A FAP keeps the generic estimate when the shown values of the accepted frames vary
  // less than this (FAPU, sd): the enrollment did not move it.
  double minLabelSd = 10;
  // A correction beyond the rescale is kept only when its cross-validated RMSE is at most
  // this fraction of the rescale's.
  double margin = 0.5;
};

struct PersonalFitReport {
  double seconds = 0;
  int frames = 0, expressions = 0;
  double cvRmse = 0, rescaleCvRmse = 0, genericCvRmse = 0;  // mean over the outputs (FAPU)
};

// Fits `layout`'s outputs from the recorder's frames (which it must have recorded with
// PersonalApplier::input() of that layout). Throws std::runtime_error when there is
// nothing to fit (no expression taken).
PersonalModel fitPersonal(const PersonalModel& layout, const EnrollmentRecorder& rec, const PersonalFitParams& p = {},
                          PersonalFitReport* report = nullptr);

}  // namespace eriface

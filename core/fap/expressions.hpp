// The six MPEG-4 expressions (FAP 2) as low-level FAP vectors, and FAP 2 expansion.
#pragma once

#include <string_view>

#include "fap/fap_frame.hpp"

namespace eriface {

// MPEG-4 expression_select numbers.
enum class Expression : int { Neutral = 0, Joy = 1, Sadness = 2, Anger = 3, Fear = 4, Disgust = 5, Surprise = 6 };
constexpr int kNumExpressions = 6;

std::string_view expressionName(Expression e);

// The low-level FAPs of expression `e` at `intensity` (0..63, clamped): the full-intensity
// vector scaled by intensity / 63. Only the FAPs the expression moves are in the mask.
FapFrame expressionFaps(Expression e, int intensity);

// Adds the low-level FAPs of a frame's FAP 2 (both selected expressions, at their
// intensities) to its own low-level FAPs. Frames without FAP 2 are returned unchanged.
FapFrame expandHighLevel(const FapFrame& f);

}  // namespace eriface

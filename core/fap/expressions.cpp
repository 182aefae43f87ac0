// Full-intensity FAP vectors of the six MPEG-4 expressions, derived from the facial
// muscles that produce them (FACS action units, Ekman & Friesen), mapped to FAPs:
//
//  joy      AU6 cheek raiser (41,42 up; 21,22 lower lids up), AU12 lip corner puller
//           (12,13,59,60 corners up; 6,7,53,54 corners out), AU25 lips part (3 slightly).
//  sadness  AU1 inner brow raiser (31,32 up), AU4 brow lowerer (35,36 outer down, 37,38
//           squeeze), AU15 lip corner depressor (12,13,59,60 down), AU17 chin raiser
//           (5,52 lower lip up, 18), drooping upper lids (19,20).
//  anger    AU4 brow lowerer (31..36 down, 37,38 squeeze), AU5 upper lid raiser (19,20
//           negative), AU7 lid tightener (21,22 up), AU23/24 lip tightener and pressor
//           (4 down, 5 up, 6,7 narrow).
//  fear     AU1+2 brows up (31..36, inner most), AU4 squeeze (37,38), AU5 lids wide
//           (19,20 negative), AU20 lip stretcher (6,7 out, 12,13 slightly down), AU26 jaw
//           drop (3).
//  disgust  AU9 nose wrinkler (63 nose up, 31,32 brows down, 21,22 lower lids up, 41,42),
//           AU10 upper lip raiser (4,8,9,51 upper lip up), AU17 (5 lower lip up), corners
//           down (12,13).
//  surprise AU1+2 brows high (31..36), AU5 lids wide (19,20), AU26/27 jaw drop (3), lips
//           relaxed and slightly rounded (6,7 narrow).
// Magnitudes are in FAPU counts and chosen so that each expression reads clearly on the
// avatar without lips or lids passing through each other.
#include "fap/expressions.hpp"

#include <algorithm>
#include <array>
#include <initializer_list>
#include <utility>

namespace eriface {
namespace {

using Entry = std::pair<int, float>;

FapFrame make(std::initializer_list<Entry> entries) {
  FapFrame f;
  for (auto [n, v] : entries) f.set(n, v);
  return f;
}

const std::array<FapFrame, kNumExpressions + 1>& table() {
  static const std::array<FapFrame, kNumExpressions + 1> t = {
      FapFrame{},
      // joy
      make({{3, 120},
            {4, -60},
            {5, -40},
            {6, 180},
            {7, 180},
            {12, 320},
            {13, 320},
            {53, 180},
            {54, 180},
            {59, 300},
            {60, 300},
            {21, 260},
            {22, 260},
            {41, 300},
            {42, 300}}),
      // sadness
      make({{31, 250},
            {32, 250},
            {33, 60},
            {34, 60},
            {35, -120},
            {36, -120},
            {37, 60},
            {38, 60},
            {19, 250},
            {20, 250},
            {12, -220},
            {13, -220},
            {59, -200},
            {60, -200},
            {5, 80},
            {52, 60},
            {18, 120}}),
      // anger
      make({{31, -260},
            {32, -260},
            {33, -220},
            {34, -220},
            {35, -120},
            {36, -120},
            {37, 160},
            {38, 160},
            {19, -120},
            {20, -120},
            {21, 220},
            {22, 220},
            {4, 60},
            {5, 60},
            {6, -80},
            {7, -80},
            {53, -80},
            {54, -80}}),
      // fear
      make({{31, 260},
            {32, 260},
            {33, 170},
            {34, 170},
            {35, 70},
            {36, 70},
            {37, 100},
            {38, 100},
            {19, -120},
            {20, -120},
            {3, 240},
            {6, 130},
            {7, 130},
            {53, 130},
            {54, 130},
            {12, -80},
            {13, -80}}),
      // disgust
      make({{63, 220},
            {31, -160},
            {32, -160},
            {33, -100},
            {34, -100},
            {21, 220},
            {22, 220},
            {41, 160},
            {42, 160},
            {4, -220},
            {8, -200},
            {9, -200},
            {51, -200},
            {5, 100},
            {12, -100},
            {13, -100}}),
      // surprise
      make({{31, 260},
            {32, 260},
            {33, 290},
            {34, 290},
            {35, 230},
            {36, 230},
            {19, -160},
            {20, -160},
            {3, 650},
            {5, -80},
            {6, -60},
            {7, -60},
            {53, -60},
            {54, -60}}),
  };
  return t;
}

void addScaled(FapFrame& dst, const FapFrame& src, float s) {
  for (int n = 3; n <= kNumFaps; ++n)
    if (src.has(n)) dst.set(n, dst.get(n) + src.get(n) * s);
}

}  // namespace

std::string_view expressionName(Expression e) {
  switch (e) {
    case Expression::Neutral:
      return "neutral";
    case Expression::Joy:
      return "joy";
    case Expression::Sadness:
      return "sadness";
    case Expression::Anger:
      return "anger";
    case Expression::Fear:
      return "fear";
    case Expression::Disgust:
      return "disgust";
    case Expression::Surprise:
      return "surprise";
  }
  return "unknown";
}

FapFrame expressionFaps(Expression e, int intensity) {
  const int i = std::clamp(intensity, 0, 63);
  const int idx = static_cast<int>(e);
  FapFrame out;
  if (idx < 1 || idx > kNumExpressions) return out;
  addScaled(out, table()[static_cast<size_t>(idx)], static_cast<float>(i) / 63.0f);
  return out;
}

FapFrame expandHighLevel(const FapFrame& f) {
  if (!f.has(2)) return f;
  FapFrame out = f;
  const auto& e = f.expression;
  auto add = [&](int sel, int intensity) {
    if (sel >= 1 && sel <= kNumExpressions)
      addScaled(out, table()[static_cast<size_t>(sel)], std::clamp(intensity, 0, 63) / 63.0f);
  };
  add(e.select1, e.intensity1);
  add(e.select2, e.intensity2);
  return out;
}

}  // namespace eriface

// Seeded identity and performance of a synthetic person.
#include "synth/synth_script.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "fap/expressions.hpp"
#include "util/rng.hpp"

namespace eriface {
namespace {

Rgb lerp(Rgb a, Rgb b, float t) { return {a.r + (b.r - a.r) * t, a.g + (b.g - a.g) * t, a.b + (b.b - a.b) * t}; }

// Smooth 0 -> 1 -> 0 envelope over [0, len] with ramps of `ramp` seconds.
double envelope(double t, double len, double ramp) {
  if (t < 0 || t > len) return 0;
  auto s = [](double x) {
    x = std::clamp(x, 0.0, 1.0);
    return x * x * (3 - 2 * x);
  };
  return std::min(s(t / ramp), s((len - t) / ramp));
}

}  // namespace

const std::vector<int>& synthFaps() {
  static const std::vector<int> faps = {3,  4,  5,  6,  7,  8,  9,  10, 11, 12, 13, 18, 19, 20, 21, 22, 31, 32,
                                        33, 34, 35, 36, 37, 38, 41, 42, 48, 49, 50, 51, 52, 53, 54, 59, 60, 63};
  return faps;
}

AvatarParams randomIdentity(uint32_t seed) {
  Rng r(seed, 1);
  AvatarParams p;
  auto jitter = [&](float v, float rel) { return v * static_cast<float>(1.0 + rel * r.uniform(-1, 1)); };
  p.headHalfWidth = jitter(p.headHalfWidth, 0.06f);
  p.headHalfHeight = jitter(p.headHalfHeight, 0.05f);
  p.headHalfDepth = jitter(p.headHalfDepth, 0.05f);
  p.jawWidth = static_cast<float>(r.uniform(0.76, 0.92));
  p.eyeSeparation = static_cast<float>(r.uniform(5.8, 6.8));
  p.eyeWidth = static_cast<float>(r.uniform(2.35, 2.8));
  p.irisDiameter = static_cast<float>(r.uniform(1.1, 1.28));
  p.eyeNose = static_cast<float>(r.uniform(4.1, 4.9));
  p.mouthNose = static_cast<float>(r.uniform(1.7, 2.3));
  p.mouthWidth = static_cast<float>(r.uniform(4.4, 5.6));
  p.chinLength = static_cast<float>(r.uniform(3.6, 4.4));
  p.noseWidth = static_cast<float>(r.uniform(0.85, 1.25));
  p.noseHeight = static_cast<float>(r.uniform(0.8, 1.15));
  p.lipFullness = static_cast<float>(r.uniform(0.8, 1.25));
  p.browThickness = static_cast<float>(r.uniform(0.4, 0.8));
  p.browHeight = static_cast<float>(r.uniform(1.5, 2.0));
  p.hairline = static_cast<float>(r.uniform(5.4, 7.2));
  p.hairVolume = static_cast<float>(r.uniform(0.3, 1.1));
  static const std::array<Rgb, 6> skins = {Rgb{0.93f, 0.76f, 0.66f}, Rgb{0.86f, 0.65f, 0.53f},
                                           Rgb{0.78f, 0.57f, 0.44f}, Rgb{0.64f, 0.45f, 0.33f},
                                           Rgb{0.48f, 0.32f, 0.23f}, Rgb{0.36f, 0.24f, 0.17f}};
  float st = static_cast<float>(r.uniform(0, skins.size() - 1));
  size_t si = std::min<size_t>(static_cast<size_t>(st), skins.size() - 2);
  p.skin = lerp(skins[si], skins[si + 1], st - static_cast<float>(si));
  p.lip = lerp(p.skin, Rgb{0.62f, 0.28f, 0.30f}, static_cast<float>(r.uniform(0.35, 0.6)));
  static const std::array<Rgb, 7> hairs = {Rgb{0.05f, 0.04f, 0.04f}, Rgb{0.16f, 0.10f, 0.06f}, Rgb{0.30f, 0.20f, 0.12f},
                                           Rgb{0.62f, 0.50f, 0.32f}, Rgb{0.55f, 0.55f, 0.55f}, Rgb{0.45f, 0.20f, 0.10f},
                                           Rgb{0.10f, 0.07f, 0.05f}};
  p.hair = hairs[static_cast<size_t>(r.uniformInt(0, static_cast<int>(hairs.size()) - 1))];
  p.brow = lerp(p.hair, Rgb{0.08f, 0.06f, 0.05f}, 0.45f);
  static const std::array<Rgb, 5> irises = {Rgb{0.30f, 0.18f, 0.10f}, Rgb{0.20f, 0.12f, 0.07f},
                                            Rgb{0.26f, 0.40f, 0.55f}, Rgb{0.30f, 0.42f, 0.28f},
                                            Rgb{0.42f, 0.33f, 0.20f}};
  p.iris = irises[static_cast<size_t>(r.uniformInt(0, static_cast<int>(irises.size()) - 1))];
  p.skinNoise = static_cast<float>(r.uniform(0.02, 0.06));
  p.cheekBlush = static_cast<float>(r.uniform(0.0, 0.12));
  static const std::array<Rgb, 6> shirts = {Rgb{0.15f, 0.2f, 0.35f}, Rgb{0.5f, 0.1f, 0.1f}, Rgb{0.2f, 0.35f, 0.2f},
                                            Rgb{0.7f, 0.7f, 0.68f},  Rgb{0.1f, 0.1f, 0.1f}, Rgb{0.55f, 0.45f, 0.3f}};
  p.shirt = shirts[static_cast<size_t>(r.uniformInt(0, static_cast<int>(shirts.size()) - 1))];
  p.textureSeed = seed * 7919u + 13u;
  return p;
}

std::vector<SynthFrame> synthPerformance(uint32_t seed, int frames, double fps, const SynthVariation& v) {
  Rng r(seed, 2);
  std::vector<SynthFrame> out(static_cast<size_t>(std::max(0, frames)));
  const double neutralEnd = 1.25;  // seconds of still neutral at the start

  // Segments after the neutral opening: the six expressions in a random order, then
  // mixed low-level segments, repeated as long as needed.
  struct Segment {
    double start, len;
    FapFrame target;
    std::string label;
  };
  std::vector<Segment> segs;
  double t = neutralEnd + 0.2;
  const double total = frames / fps;
  while (t < total) {
    std::array<int, 6> order = {1, 2, 3, 4, 5, 6};
    for (int i = 5; i > 0; --i)
      std::swap(order[static_cast<size_t>(i)], order[static_cast<size_t>(r.uniformInt(0, i))]);
    for (int e : order) {
      double len = r.uniform(1.3, 2.1);
      int intensity = r.uniformInt(38, 63);
      auto ex = static_cast<Expression>(e);
      segs.push_back({t, len, expressionFaps(ex, intensity), std::string(expressionName(ex))});
      t += len + r.uniform(0.1, 0.4);
      // A mixed low-level segment after each expression.
      FapFrame m;
      // The lips' outer contour (51-60) follows the inner one, as on a real mouth and as in
      // the expressions: a corner that rises inside but not outside is no face's motion.
      const double outer = r.uniform(0.85, 1.0);
      m.set(3, static_cast<float>(std::max(0.0, r.uniform(-200, 700))));
      const double top = r.uniform(-150, 150), bottom = r.uniform(-150, 150);
      m.set(4, static_cast<float>(top));
      m.set(5, static_cast<float>(bottom));
      m.set(51, static_cast<float>(outer * top));
      m.set(52, static_cast<float>(outer * bottom));
      double corner = r.uniform(-250, 350), cornerAsym = r.uniform(-80, 80);
      m.set(12, static_cast<float>(corner + cornerAsym));
      m.set(13, static_cast<float>(corner - cornerAsym));
      m.set(59, static_cast<float>(outer * (corner + cornerAsym)));
      m.set(60, static_cast<float>(outer * (corner - cornerAsym)));
      double stretch = r.uniform(-100, 220);
      m.set(6, static_cast<float>(stretch));
      m.set(7, static_cast<float>(stretch));
      m.set(53, static_cast<float>(stretch));
      m.set(54, static_cast<float>(stretch));
      double brow = r.uniform(-200, 280), browIn = r.uniform(-120, 120);
      for (int f : {31, 32}) m.set(f, static_cast<float>(brow + browIn));
      for (int f : {33, 34}) m.set(f, static_cast<float>(brow));
      for (int f : {35, 36}) m.set(f, static_cast<float>(brow - 0.5 * browIn));
      double lid = r.uniform(-200, 350);
      m.set(19, static_cast<float>(lid));
      m.set(20, static_cast<float>(lid));
      double cheek = std::max(0.0, r.uniform(-100, 300));
      m.set(41, static_cast<float>(cheek));
      m.set(42, static_cast<float>(cheek));
      double mlen = r.uniform(1.0, 1.8);
      segs.push_back({t, mlen, m, "mixed"});
      t += mlen + r.uniform(0.1, 0.4);
      if (t >= total) break;
    }
  }
  // Blinks every 2-5 s after the neutral opening, 0.25 s each.
  std::vector<double> blinks;
  for (double b = neutralEnd + r.uniform(0.5, 2.0); b < total; b += r.uniform(2.0, 5.0)) blinks.push_back(b);
  // Head motion: sums of slow sinusoids, fading in after the neutral opening.
  std::array<double, 9> ph{}, fr{};
  for (size_t i = 0; i < ph.size(); ++i) {
    ph[i] = r.uniform(0, 6.283185307);
    fr[i] = r.uniform(0.08, 0.35);
  }
  const double yawAmp = v.headTurn * r.uniform(6, 15), pitchAmp = v.headTurn * r.uniform(4, 10),
               rollAmp = v.headTurn * r.uniform(3, 8);
  const double deg = 3.14159265358979 / 180.0;
  const double au = 1e-5;
  // Winks from a stream of their own, so that the rest of the performance is the seed's.
  struct Wink {
    double start, len, depth;
    int fap;
  };
  std::vector<Wink> winks;
  if (v.winks) {
    Rng w(seed, 23);
    for (double b = neutralEnd + w.uniform(1.0, 3.0); b < total; b += w.uniform(2.5, 5.0)) {
      const int fap = w.uniformInt(0, 1) == 0 ? 19 : 20;
      winks.push_back({b, w.uniform(0.5, 0.9), w.uniform(0.75, 1.0), fap});
    }
  }

  for (int i = 0; i < frames; ++i) {
    const double ts = i / fps;
    SynthFrame& sf = out[static_cast<size_t>(i)];
    FapFrame f;
    for (int n : synthFaps()) f.set(n, 0);
    sf.label = "neutral";
    for (const Segment& s : segs) {
      double w = envelope(ts - s.start, s.len, 0.35);
      if (w <= 0) continue;
      for (int n : synthFaps())
        if (s.target.has(n)) f.set(n, f.get(n) + static_cast<float>(w * s.target.get(n)));
      if (w > 0.5) sf.label = s.label;
    }
    for (double b : blinks) {
      double w = envelope(ts - b, 0.25, 0.1);
      if (w > 0) {
        for (int n : {19, 20}) f.set(n, f.get(n) + static_cast<float>(w * (1024 - f.get(n))));
        if (w > 0.5) sf.label += "+blink";
      }
    }
    for (const Wink& k : winks) {
      const double w = envelope(ts - k.start, k.len, 0.12);
      if (w <= 0) continue;
      f.set(k.fap, f.get(k.fap) + static_cast<float>(w * (k.depth * 1024 - f.get(k.fap))));
      if (w > 0.5) sf.label += k.fap == 19 ? "+wink_left" : "+wink_right";
    }
    const double motion = std::clamp((ts - neutralEnd) / 1.0, 0.0, 1.0);
    auto wave = [&](size_t k) {
      return 0.6 * std::sin(6.283185307 * fr[k] * ts + ph[k]) +
             0.4 * std::sin(6.283185307 * fr[k + 1] * 1.7 * ts + ph[k + 1]);
    };
    const double yaw = motion * yawAmp * wave(0) * deg, pitch = motion * pitchAmp * wave(2) * deg,
                 roll = motion * rollAmp * wave(4) * deg;
    f.set(48, static_cast<float>(std::lround(pitch / au)));
    f.set(49, static_cast<float>(std::lround(yaw / au)));
    f.set(50, static_cast<float>(std::lround(roll / au)));
    // FAP values are integers in the files: keep the truth exactly what is written.
    for (int n : synthFaps()) f.set(n, static_cast<float>(std::lround(f.get(n))));
    sf.translation = {static_cast<float>(motion * 1.5 * std::sin(6.283185307 * fr[6] * ts + ph[6])),
                      static_cast<float>(motion * 1.0 * std::sin(6.283185307 * fr[7] * ts + ph[7])),
                      static_cast<float>(motion * 3.0 * std::sin(6.283185307 * fr[8] * ts + ph[8]))};
    sf.fap = f;
  }
  return out;
}

std::vector<SynthFrame> imitationPerformance(uint32_t seed, const EnrollmentPlan& plan, const ImitationParams& ip,
                                             int freeFrames, double fps) {
  const int lead = static_cast<int>(std::lround(kImitationLeadFrames * fps / 24.0));
  const int enroll = static_cast<int>(std::ceil(plan.durationS() * fps));
  std::vector<SynthFrame> out = synthPerformance(seed, lead + enroll + std::max(0, freeFrames), fps);
  Rng r(seed, 11);
  std::vector<double> gain, delay;
  for (size_t s = 0; s < plan.steps.size(); ++s) {
    gain.push_back(ip.gain * r.uniform(0.9, 1.1));
    delay.push_back(std::max(0.0, ip.delayS * r.uniform(0.8, 1.2)));
  }
  std::vector<double> blinks;
  for (double b = r.uniform(0.5, 2.5); b < plan.durationS(); b += r.uniform(2.5, 5.0)) blinks.push_back(b);
  const double step = plan.timing.stepS();
  FapFrame shown;
  for (int i = lead; i < lead + enroll; ++i) {
    const double t = (i - lead) / fps;
    SynthFrame& sf = out[static_cast<size_t>(i)];
    // The step the avatar showed `delay` ago, at the performer's gain.
    const int s = std::clamp(static_cast<int>(t / step), 0, static_cast<int>(plan.steps.size()) - 1);
    const size_t si = static_cast<size_t>(s);
    const EnrollmentCue cue = enrollmentCue(plan, t - delay[si]);
    shown = FapFrame{};
    enrollmentShown(plan, cue, shown);
    for (int n : synthFaps()) {
      if (n >= 48 && n <= 50) continue;
      sf.fap.set(n, static_cast<float>(std::lround(gain[si] * shown.get(n))));
    }
    for (double b : blinks) {
      const double w = envelope(t - b, 0.25, 0.1);
      if (w > 0)
        for (int n : {19, 20})
          sf.fap.set(n, static_cast<float>(std::lround(sf.fap.get(n) + w * (1024 - sf.fap.get(n)))));
    }
    for (int n : {48, 49, 50}) sf.fap.set(n, static_cast<float>(std::lround(0.4 * sf.fap.get(n))));
    sf.translation = {0.4f * sf.translation.x, 0.4f * sf.translation.y, 0.4f * sf.translation.z};
    sf.label = cue.step < static_cast<int>(plan.steps.size()) ? "enroll:" + plan.steps[si].name : "enroll";
  }
  return out;
}

}  // namespace eriface

// `eriface-tools eval --enroll`: on sequences that open with an enrollment (`synth
// --imitate`), the device's enrollment replayed (the recorder, the fit, the fixed-point
// personal model), then the rest of the sequence scored with the generic model and with the
// personal one. The enrollment's frames are never scored.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "cli_error.hpp"
#include "commands.hpp"
#include "dataset.hpp"
#include "enroll/personal_fit.hpp"
#include "eri/engine.hpp"
#include "eri/personal.hpp"
#include "fap/fap_table.hpp"
#include "pipeline/accuracy.hpp"
#include "pipeline/enrollment.hpp"
#include "storage/storage.hpp"

namespace eriface {
namespace {

struct EnrollBlock {
  int start = 0, frames = 0;
  double gain = 1;  // the visitor's size of the avatar's expressions
};

EnrollBlock enrollmentOf(const std::string& dir) {
  const std::string path = (std::filesystem::path(dir) / "meta.json").string();
  std::ifstream in(path);
  nlohmann::json meta;
  try {
    in >> meta;
  } catch (const std::exception& e) {
    throw UsageError(path + ": cannot read (" + std::string(e.what()) + ")");
  }
  if (!meta.contains("enrollment"))
    throw UsageError(path + ": no \"enrollment\" block (eval --enroll needs sequences made by synth --imitate)");
  EnrollBlock b;
  b.start = meta["enrollment"].value("start_frame", 0);
  b.frames = meta["enrollment"].value("frames", 0);
  b.gain = meta["enrollment"].value("gain", 1.0);
  if (b.start < 24 || b.frames <= 0) throw UsageError(path + ": implausible \"enrollment\" block");
  return b;
}

// Per FAP r, RMSE and gain against the truth (the visitor's own FAPs); "range" is the gain
// times the visitor's gain: 1 when the avatar's expression is as full as the visitor's is
// for them (the visitor's full smile, the avatar's full smile), the personal model's aim.
nlohmann::json scores(const std::vector<int>& faps, const std::vector<FapAccuracy>& acc, double visitorGain,
                      double& meanR, double& meanRange) {
  nlohmann::json j = nlohmann::json::object();
  double sum = 0, range = 0;
  int n = 0;
  for (size_t f = 0; f < faps.size(); ++f) {
    if (acc[f].n == 0) continue;
    if (faps[f] < 48 || faps[f] > 50) sum += acc[f].r(), range += acc[f].gain() * visitorGain, ++n;
    j[std::to_string(faps[f])] = {
        {"r", acc[f].r()}, {"rmse", acc[f].rmse()}, {"gain", acc[f].gain()}, {"range", acc[f].gain() * visitorGain}};
  }
  meanR = n ? sum / n : 0;
  meanRange = n ? range / n : 0;
  return j;
}

}  // namespace

int runEvalEnroll(const EvalOptions& o) {
  EriModel m = readModelFile(o.model);
  EriEngine engine(m);
  const std::vector<int> faps = m.faps();
  const EnrollmentPlan plan = makeEnrollmentPlan();
  const PersonalModel layout = personalLayout(m, o.enrollFeatures);
  PersonalApplier inputOf(m, layout);
  std::vector<float> est(faps.size()), per(faps.size());
  nlohmann::json seqs = nlohmann::json::array();
  std::ofstream dump;
  if (!o.enrollDump.empty()) {
    dump.open(o.enrollDump);
    if (!dump) throw UsageError(o.enrollDump + ": cannot open for writing");
    dump << "folder,kind,frame,step";
    for (size_t j = 0; j < layout.inputs(); ++j) dump << ",z" << j;
    for (const int f : faps) dump << ",fap" << f;
    dump << "\n";
  }
  const auto dumpRow = [&](const std::string& dir, const char* kind, int frame, int step, std::span<const int32_t> z,
                           const auto& labelOf) {
    dump << dir << ',' << kind << ',' << frame << ',' << step;
    for (const int32_t v : z) dump << ',' << v;
    for (const int f : faps) dump << ',' << labelOf(f);
    dump << '\n';
  };
  const Alignment align = o.align == "oracle" ? Alignment::Oracle : Alignment::Detector;
  forEachSequence(o.dataDirs, m.geometry, m.mask, align, m.flows, m.light, [&](size_t, LoadedSequence& s) {
    const EnrollBlock b = enrollmentOf(s.dir);
    EnrollmentRecorder rec(plan, layout.inputs(), layout.featureCount, 24.0);
    EnrollmentEnd end = EnrollmentEnd::Running;
    std::vector<int> takenFrame;
    const int last = std::min(b.start + b.frames, static_cast<int>(s.eriQ12.size()));
    for (int i = b.start; i < last && end == EnrollmentEnd::Running; ++i) {
      const bool face = !s.eriQ12[static_cast<size_t>(i)].empty();
      std::span<const int32_t> z;
      if (face) {
        engine.estimate(s.eriQ12[static_cast<size_t>(i)], est);
        z = inputOf.input(engine.features(), est);
      }
      end = rec.feed((i - b.start) / 24.0, face, z);
      // Which frames the recorder holds (a step it refuses drops its frames).
      const auto held = static_cast<size_t>(rec.frames());
      if (takenFrame.size() > held) takenFrame.resize(held);
      if (takenFrame.size() < held) takenFrame.push_back(i);
    }
    if (end == EnrollmentEnd::Running) end = rec.feed(plan.durationS() + 1, false, {});
    nlohmann::json sj = {{"folder", s.dir}, {"end", enrollmentEndName(end)}, {"frames_taken", rec.frames()}};
    nlohmann::json taken = nlohmann::json::array();
    for (size_t k = 0; k < plan.steps.size(); ++k)
      if (rec.stepTaken(static_cast<int>(k))) taken.push_back(plan.steps[k].name);
    sj["expressions_taken"] = taken;
    nlohmann::json stepFrames = nlohmann::json::object();
    for (size_t k = 0; k < plan.steps.size(); ++k) stepFrames[plan.steps[k].name] = rec.stepFrames(static_cast<int>(k));
    sj["step_frames"] = stepFrames;
    for (int i = 0; dump.is_open() && i < rec.frames(); ++i) {
      const auto lab = rec.label(i);
      dumpRow(s.dir, "enroll", takenFrame[static_cast<size_t>(i)], rec.step(i), rec.z(i), [&](int f) {
        const auto& rf = rec.faps();
        const auto it = std::find(rf.begin(), rf.end(), f);
        return it == rf.end() ? 0.0f : lab[static_cast<size_t>(it - rf.begin())];
      });
    }
    std::optional<PersonalApplier> personal;
    if (end == EnrollmentEnd::Done) {
      PersonalFitReport rep;
      PersonalFitParams fp;
      if (o.enrollFit == "rescale") fp.ridges.clear();
      PersonalModel pm = fitPersonal(layout, rec, fp, &rep);
      // Through the file's bytes, as the device keeps it.
      pm = decodePersonal(encodePersonal(pm), "personal model");
      personal.emplace(m, pm);
      sj["fit"] = {{"seconds", rep.seconds},
                   {"outputs", pm.outputs.size()},
                   {"cv_rmse", rep.cvRmse},
                   {"rescale_cv_rmse", rep.rescaleCvRmse},
                   {"generic_cv_rmse", rep.genericCvRmse}};
      nlohmann::json ridge = nlohmann::json::object();
      for (const auto& out : pm.outputs) ridge[std::to_string(out.fap)] = out.ridge;
      sj["fit"]["ridge"] = ridge;
    }
    std::vector<FapAccuracy> gen(faps.size()), pers(faps.size());
    for (size_t i = static_cast<size_t>(b.start + b.frames); i < s.eriQ12.size(); ++i) {
      if (s.eriQ12[i].empty()) continue;
      engine.estimate(s.eriQ12[i], est);
      const FapFrame& truth = s.labels.frames[i];
      if (dump.is_open())
        dumpRow(s.dir, "free", static_cast<int>(i), -1, inputOf.input(engine.features(), est),
                [&](int f) { return truth.has(f) ? truth.get(f) : 0.0f; });
      per = est;
      if (personal) personal->apply(engine.features(), per);
      for (size_t f = 0; f < faps.size(); ++f) {
        if (!truth.has(faps[f])) continue;
        gen[f].add(truth.get(faps[f]), est[f]);
        pers[f].add(truth.get(faps[f]), per[f]);
      }
    }
    double rg = 0, rp = 0, qg = 0, qp = 0;
    sj["generic"] = scores(faps, gen, b.gain, rg, qg);
    sj["personal"] = scores(faps, pers, b.gain, rp, qp);
    sj["generic_mean_r"] = rg;
    sj["personal_mean_r"] = rp;
    sj["generic_mean_range"] = qg;
    sj["personal_mean_range"] = qp;
    sj["visitor_gain"] = b.gain;
    if (!o.json)
      std::printf(
          "%s: enrollment %s (%zu expressions, %d frames); mean r generic %.3f, personal %.3f; range (1: the "
          "visitor's full expression is the avatar's) generic %.2f, personal %.2f\n",
          s.dir.c_str(), enrollmentEndName(end), taken.size(), rec.frames(), rg, rp, qg, qp);
    seqs.push_back(sj);
  });
  // Per sequence means, averaged (each person counts once: pooling people would mix their
  // personal models' scales).
  nlohmann::json out = {{"sequences", seqs}};
  const double n = seqs.empty() ? 1.0 : static_cast<double>(seqs.size());
  for (const char* key : {"generic_mean_r", "personal_mean_r", "generic_mean_range", "personal_mean_range"}) {
    double sum = 0;
    for (const auto& s : seqs) sum += s[key].get<double>();
    out[key] = sum / n;
  }
  if (o.json) {
    std::printf("%s\n", out.dump(1).c_str());
  } else {
    std::printf("per person, then averaged: mean r generic %.3f, personal %.3f; range generic %.2f, personal %.2f\n",
                out["generic_mean_r"].get<double>(), out["personal_mean_r"].get<double>(),
                out["generic_mean_range"].get<double>(), out["personal_mean_range"].get<double>());
  }
  return 0;
}

}  // namespace eriface

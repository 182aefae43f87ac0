// `eriface-tools compare`: one set of labels against another on the same frames, e.g. the
// landmark teacher's labels of a synthetic person against the FAPs that drew it. A labelled
// folder's meta.json names each frame's source frame, so the two are matched by it.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "cli_error.hpp"
#include "commands.hpp"
#include "fap/fap_file.hpp"
#include "fap/fap_table.hpp"
#include "pipeline/accuracy.hpp"

namespace eriface {

namespace {

namespace fs = std::filesystem;

void comparePair(const std::string& truthDir, const std::string& labelDir, std::vector<FapAccuracy>& acc,
                 long& matched) {
  const FapSequence truth = readFapFile((fs::path(truthDir) / "labels.fap").string());
  const FapSequence test = readFapFile((fs::path(labelDir) / "labels.fap").string());
  const std::string metaPath = (fs::path(labelDir) / "meta.json").string();
  nlohmann::json meta;
  try {
    std::ifstream in(metaPath);
    meta = nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    throw UsageError(metaPath + ": not valid JSON (" + e.what() + ")");
  }
  if (!meta.contains("frames") || !meta["frames"].is_array() || meta["frames"].size() != test.frames.size())
    throw UsageError(metaPath + ": needs a \"frames\" array with one entry per frame of labels.fap");
  for (size_t i = 0; i < test.frames.size(); ++i) {
    const nlohmann::json& f = meta["frames"][i];
    if (!f.is_object() || f.value("label", "") != "teacher" || !f.contains("source_frame") ||
        !f["source_frame"].is_number_integer())
      continue;  // the neutral block, frames without a face
    const long src = f["source_frame"].get<long>();
    if (src < 0 || src >= static_cast<long>(truth.frames.size()))
      throw UsageError(metaPath + ": frame " + std::to_string(i) + "'s source_frame " + std::to_string(src) +
                       " is not a frame of " + truthDir + "/labels.fap");
    const FapFrame& t = truth.frames[static_cast<size_t>(src)];
    const FapFrame& e = test.frames[i];
    for (int fap = 1; fap <= kNumFaps; ++fap)
      if (t.has(fap) && e.has(fap)) acc[static_cast<size_t>(fap)].add(t.get(fap), e.get(fap));
    ++matched;
  }
}

}  // namespace

int runCompare(const CompareOptions& o) {
  if (o.truthDirs.size() != o.labelDirs.size() || o.truthDirs.empty())
    throw UsageError("compare: give --truth and --labels in pairs (" + std::to_string(o.truthDirs.size()) +
                     " --truth, " + std::to_string(o.labelDirs.size()) + " --labels)");
  std::vector<FapAccuracy> acc(kNumFaps + 1);
  long matched = 0;
  for (size_t i = 0; i < o.truthDirs.size(); ++i) comparePair(o.truthDirs[i], o.labelDirs[i], acc, matched);
  nlohmann::json out = {{"frames", matched}};
  nlohmann::json fj = nlohmann::json::object();
  for (int fap = 1; fap <= kNumFaps; ++fap) {
    const FapAccuracy& a = acc[static_cast<size_t>(fap)];
    if (a.n == 0) continue;
    fj[std::to_string(fap)] = {{"r", a.r()}, {"rmse", a.rmse()}, {"gain", a.gain()}, {"sd_truth", a.sdTruth()}};
  }
  out["faps"] = fj;
  if (o.json) {
    std::printf("%s\n", out.dump(1).c_str());
    return 0;
  }
  std::printf("%-24s %6s %8s %6s %8s\n", "FAP", "r", "RMSE", "gain", "sd");
  for (const auto& [k, v] : fj.items())
    std::printf("%2s %-21s %6.3f %8.1f %6.2f %8.1f\n", k.c_str(), std::string(fapInfo(std::stoi(k)).name).c_str(),
                v["r"].get<double>(), v["rmse"].get<double>(), v["gain"].get<double>(), v["sd_truth"].get<double>());
  std::printf("frames %ld\n", matched);
  return 0;
}

}  // namespace eriface

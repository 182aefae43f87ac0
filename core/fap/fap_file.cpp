// .fap text format: parsing with line-accurate errors, and writing.
#include "fap/fap_file.hpp"

#include <charconv>
#include <cmath>
#include <fstream>
#include <istream>
#include <ostream>
#include <sstream>
#include <vector>

#include "fap/fap_table.hpp"
#include "util/read_file.hpp"

namespace eriface {
namespace {

struct LineReader {
  std::istream& in;
  const std::string& source;
  int lineNo = 0;

  // Next non-comment, non-blank line split into tokens; false at end of stream.
  bool next(std::vector<std::string>& tokens) {
    std::string line;
    while (std::getline(in, line)) {
      ++lineNo;
      if (!line.empty() && line.back() == '\r') line.pop_back();
      size_t first = line.find_first_not_of(" \t");
      if (first == std::string::npos || line[first] == '#') continue;
      tokens.clear();
      std::istringstream ss(line);
      std::string t;
      while (ss >> t) tokens.push_back(t);
      return true;
    }
    return false;
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw FapFormatError(source + ":" + std::to_string(lineNo) + ": " + what);
  }
};

bool parseDouble(const std::string& t, double& out) {
  const char* b = t.data();
  const char* e = t.data() + t.size();
  auto [p, ec] = std::from_chars(b, e, out);
  return ec == std::errc() && p == e && std::isfinite(out);
}

int tokensFor(int fap) { return fap == 1 ? 4 : fap == 2 ? 6 : 1; }

}  // namespace

FapSequence readFap(std::istream& in, const std::string& source) {
  LineReader r{in, source};
  std::vector<std::string> tok;
  if (!r.next(tok)) r.fail("empty file: expected the header \"<version> <name> <fps> <frames>\"");
  if (tok.size() < 4)
    r.fail("expected the header \"<version> <name> <fps> <frames>\", found " + std::to_string(tok.size()) + " tokens");
  FapSequence seq;
  double version = 0, fps = 0, count = 0;
  if (!parseDouble(tok[0], version)) r.fail("header: version '" + tok[0] + "' is not a number (expected e.g. 2.1)");
  // The name may contain spaces in some writers' files: fps and count are the last two tokens.
  const std::string& fpsTok = tok[tok.size() - 2];
  const std::string& countTok = tok[tok.size() - 1];
  if (!parseDouble(fpsTok, fps) || fps <= 0) r.fail("header: frame rate '" + fpsTok + "' is not a positive number");
  // A player and a video writer need a rate they can keep: 1e-300 made a 0-byte video.
  if (fps < 0.1 || fps > 1000) r.fail("header: frame rate " + fpsTok + " is outside 0.1-1000 frames per second");
  if (!parseDouble(countTok, count) || count < 0 || count != std::floor(count))
    r.fail("header: frame count '" + countTok + "' is not a non-negative integer");
  // 10 million frames are four days at 24 fps: more is a corrupt header, not a recording.
  if (count > 1e7) r.fail("header: frame count " + countTok + " is more than 10000000 frames");
  seq.fps = fps;
  seq.name.clear();
  for (size_t i = 1; i + 2 < tok.size(); ++i) seq.name += (i > 1 ? " " : "") + tok[i];
  const long frames = static_cast<long>(count);
  seq.frames.reserve(static_cast<size_t>(std::min(frames, 1L << 20)));

  for (long f = 0; f < frames; ++f) {
    if (!r.next(tok))
      r.fail("header promises " + std::to_string(frames) + " frames but the file ends after " + std::to_string(f));
    if (tok.size() < static_cast<size_t>(kNumFaps))
      r.fail("mask line of frame " + std::to_string(f) + ": expected at least 68 tokens (0 or 1), found " +
             std::to_string(tok.size()));
    FapFrame frame;
    int expected = 1;
    for (size_t i = 0; i < tok.size(); ++i) {
      if (tok[i] != "0" && tok[i] != "1")
        r.fail("mask token " + std::to_string(i + 1) + " is '" + tok[i] + "', expected 0 or 1");
      if (tok[i] == "1") {
        if (i >= static_cast<size_t>(kNumFaps))
          r.fail("mask sets FAP " + std::to_string(i + 1) + ", which is outside 1-68");
        frame.mask.set(i + 1);
        expected += tokensFor(static_cast<int>(i) + 1);
      }
    }
    if (!r.next(tok)) r.fail("file ends after the mask of frame " + std::to_string(f) + ": expected its value line");
    if (tok.size() != static_cast<size_t>(expected))
      r.fail("value line of frame " + std::to_string(f) + ": expected " + std::to_string(expected) +
             " tokens (frame number + values of the " + std::to_string(frame.mask.count()) +
             " masked FAPs; FAP 1 takes 4, FAP 2 takes 6), found " + std::to_string(tok.size()));
    std::vector<double> v(tok.size());
    for (size_t i = 0; i < tok.size(); ++i)
      if (!parseDouble(tok[i], v[i]))
        r.fail("value token " + std::to_string(i + 1) + " '" + tok[i] + "' is not a number");
    size_t k = 1;
    for (int n = 1; n <= kNumFaps; ++n) {
      if (!frame.has(n)) continue;
      auto i = [&](size_t j) { return static_cast<int>(std::lround(v[k + j])); };
      if (n == 1) {
        frame.viseme = {i(0), i(1), i(2), i(3)};
      } else if (n == 2) {
        frame.expression = {i(0), i(1), i(2), i(3), i(4), i(5)};
      } else {
        frame.value[static_cast<size_t>(n)] = static_cast<float>(v[k]);
      }
      k += static_cast<size_t>(tokensFor(n));
    }
    seq.frames.push_back(frame);
  }
  if (r.next(tok)) r.fail("unexpected content after the " + std::to_string(frames) + " frames the header promises");
  return seq;
}

FapSequence readFapFile(const std::string& path) {
  // A regular file of at most 1 GiB (four days of frames as text); a folder, a device or a
  // pipe is named as such instead of read.
  std::string bytes;
  try {
    bytes = readFileCapped(path, size_t{1} << 30, "FAP");
  } catch (const FileReadError& e) {
    if (e.kind() == FileReadError::Kind::Missing)
      throw FapFormatError(path + ": cannot open for reading (no such file)");
    throw FapFormatError(e.what());
  }
  std::istringstream in(bytes);
  return readFap(in, path);
}

void writeFap(std::ostream& out, const FapSequence& seq) {
  std::string name = seq.name.empty() ? "eriface" : seq.name;
  for (char& c : name)
    if (c == ' ' || c == '\t') c = '_';
  out << "# MPEG-4 FAP stream written by eriface\n";
  out << "2.1 " << name << ' ' << seq.fps << ' ' << seq.frames.size() << '\n';
  long index = 0;
  for (const FapFrame& f : seq.frames) {
    for (int n = 1; n <= kNumFaps; ++n) out << (f.has(n) ? '1' : '0') << (n < kNumFaps ? ' ' : '\n');
    out << index++;
    for (int n = 1; n <= kNumFaps; ++n) {
      if (!f.has(n)) continue;
      if (n == 1) {
        const auto& s = f.viseme;
        out << ' ' << s.select1 << ' ' << s.select2 << ' ' << s.blend << ' ' << s.def;
      } else if (n == 2) {
        const auto& e = f.expression;
        out << ' ' << e.select1 << ' ' << e.intensity1 << ' ' << e.select2 << ' ' << e.intensity2 << ' ' << e.initFace
            << ' ' << e.def;
      } else {
        out << ' ' << std::lround(f.value[static_cast<size_t>(n)]);
      }
    }
    out << '\n';
  }
}

std::string formatFap(const FapSequence& seq) {
  std::ostringstream out;
  writeFap(out, seq);
  return out.str();
}

}  // namespace eriface

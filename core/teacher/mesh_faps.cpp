// Landmarks -> FAPs. Head motion: the least-squares similarity from the frame's rigid
// points onto the neutral's (in complex numbers, w = c z: c = sum(conj(z) w) / sum |z|^2,
// with z and w the points about their centroids). The FAPs' points, axes and units follow
// the MPEG-4 table (docs/architecture.md, "Real faces").
#include "teacher/mesh_faps.hpp"

#include <cmath>
#include <complex>
#include <string>

namespace eriface {
namespace {

using C = std::complex<double>;

// meshLabelGain's values (see there).
constexpr float kGainJaw = 1.46f, kGainUpperLip = 1.49f, kGainStretch = 1.34f, kGainCorner = 1.715f,
                kGainUpperLid = 0.60f, kGainInnerBrow = 0.66f, kGainMidBrow = 0.78f, kGainOuterBrow = 0.515f;

C at(const MeshLandmarks& p, int i) { return {p[static_cast<size_t>(i)].x, p[static_cast<size_t>(i)].y}; }

// The similarity taking `from`'s rigid points onto `to`'s: p -> c (p - a) + b.
struct Fit {
  C c{1, 0}, a{0, 0}, b{0, 0};
  C map(C p) const { return c * (p - a) + b; }
};

Fit fitRigid(const MeshLandmarks& from, const MeshLandmarks& to) {
  Fit f;
  const double n = static_cast<double>(mesh::kRigid.size());
  for (int i : mesh::kRigid) f.a += at(from, i) / n, f.b += at(to, i) / n;
  C num{0, 0};
  double den = 0;
  for (int i : mesh::kRigid) {
    const C z = at(from, i) - f.a, w = at(to, i) - f.b;
    num += std::conj(z) * w;
    den += std::norm(z);
  }
  f.c = den > 0 ? num / den : C{1, 0};
  return f;
}

MeshLandmarks mapAll(const Fit& f, const MeshLandmarks& p) {
  MeshLandmarks out{};
  for (size_t i = 0; i < p.size(); ++i) {
    const C q = f.map({p[i].x, p[i].y});
    out[i] = {static_cast<float>(q.real()), static_cast<float>(q.imag())};
  }
  return out;
}

Pt2 mean2(const MeshLandmarks& p, const int (&idx)[2]) {
  return {0.5f * (p[static_cast<size_t>(idx[0])].x + p[static_cast<size_t>(idx[1])].x),
          0.5f * (p[static_cast<size_t>(idx[0])].y + p[static_cast<size_t>(idx[1])].y)};
}

}  // namespace

MeshNeutral meshNeutral(const std::vector<MeshLandmarks>& frames) {
  if (frames.empty()) throw std::invalid_argument("a neutral face needs at least one frame of landmarks");
  MeshNeutral n;
  // Twice: onto the first frame, then onto the first mean, so no one frame's pose is the
  // reference.
  n.points = frames.front();
  for (int round = 0; round < 2; ++round) {
    std::array<C, kMeshPoints> sum{};
    for (const MeshLandmarks& f : frames) {
      const MeshLandmarks m = mapAll(fitRigid(f, n.points), f);
      for (size_t i = 0; i < sum.size(); ++i) sum[i] += C{m[i].x, m[i].y};
    }
    for (size_t i = 0; i < sum.size(); ++i)
      n.points[i] = {static_cast<float>(sum[i].real() / static_cast<double>(frames.size())),
                     static_cast<float>(sum[i].imag() / static_cast<double>(frames.size()))};
  }
  n.frames = static_cast<int>(frames.size());
  const Pt2 l = n.points[mesh::kLeftIris], r = n.points[mesh::kRightIris];
  n.interOcular = std::hypot(l.x - r.x, l.y - r.y);
  if (!(n.interOcular > 0)) throw std::invalid_argument("the neutral face's iris centres coincide");
  n.ex = {(l.x - r.x) / n.interOcular, (l.y - r.y) / n.interOcular};
  n.ey = {-n.ex.y, n.ex.x};
  // Face coordinates for the FAPU: x toward the face's left (image right), y up.
  auto face = [&](Pt2 p) { return Vec3{p.x * n.ex.x + p.y * n.ex.y, -(p.x * n.ey.x + p.y * n.ey.y), 0.0f}; };
  auto pt = [&](int i) { return face(n.points[static_cast<size_t>(i)]); };
  FapuPoints fp;
  // IRISD0 and ENS0 from both eyes' mean (MPEG-4 measures the left eye alone; the mean is
  // steadier when one eye's lids are less certain).
  const Vec3 lu = pt(mesh::kLeftUpperLid), ru = pt(mesh::kRightUpperLid);
  const Vec3 ll = pt(mesh::kLeftLowerLid), rl = pt(mesh::kRightLowerLid);
  const Vec3 lp = pt(mesh::kLeftIris), rp = pt(mesh::kRightIris);
  fp.p3_1 = {lu.x, 0.5f * (lu.y + ru.y), 0};
  fp.p3_3 = {ll.x, 0.5f * (ll.y + rl.y), 0};
  fp.p3_5 = {lp.x, 0.5f * (lp.y + rp.y), 0};
  fp.p3_6 = rp;
  fp.p9_15 = pt(mesh::kNoseBottom);
  fp.p2_2 = pt(mesh::kInnerUpperLip);
  fp.p8_3 = pt(mesh::kLeftOuterCorner);
  fp.p8_4 = pt(mesh::kRightOuterCorner);
  n.fapu = computeFapu(fp);
  return n;
}

const std::vector<int>& meshLabelledFaps() {
  static const std::vector<int> f = {3, 4, 6, 7, 12, 13, 19, 20, 31, 32, 33, 34, 35, 36};
  return f;
}

float meshLabelGain(int fap) {
  // The teacher's raw displacement per FAPU count of the synthetic truth: the slope of its
  // raw labels on the FAPs that drew synthetic people (synth seeds 101-112, 480 frames each;
  // scripts/teacher-vs-synth.sh --raw measures it). The mesh's points are not the avatar's
  // feature points (its lip corners sit on the outer contour, its lid points on the lid's
  // edge), so each FAP's scale is set once here; left and right share one value.
  switch (fap) {
    case 3:
      return kGainJaw;
    case 4:
      return kGainUpperLip;
    case 6:
    case 7:
      return kGainStretch;
    case 12:
    case 13:
      return kGainCorner;
    case 19:
    case 20:
      return kGainUpperLid;
    case 31:
    case 32:
      return kGainInnerBrow;
    case 33:
    case 34:
      return kGainMidBrow;
    case 35:
    case 36:
      return kGainOuterBrow;
    default:
      return 1.0f;
  }
}

MeshFaps meshFaps(const MeshNeutral& n, const MeshLandmarks& frame, bool raw) {
  const Fit fit = fitRigid(frame, n.points);
  const MeshLandmarks m = mapAll(fit, frame);
  MeshFaps out;
  out.scale = static_cast<float>(1.0 / std::abs(fit.c));
  double sq = 0;
  for (int i : mesh::kRigid) sq += std::norm(at(m, i) - at(n.points, i));
  out.rigidResidual =
      static_cast<float>(100.0 * std::sqrt(sq / static_cast<double>(mesh::kRigid.size())) / n.interOcular);
  // Displacements from the neutral along the face's axes: across (toward image right) and
  // down, in pixels of the neutral.
  auto across = [&](Pt2 v) { return v.x * n.ex.x + v.y * n.ex.y; };
  auto down = [&](Pt2 v) { return v.x * n.ey.x + v.y * n.ey.y; };
  auto at1 = [&](int i) {
    return Pt2{m[static_cast<size_t>(i)].x - n.points[static_cast<size_t>(i)].x,
               m[static_cast<size_t>(i)].y - n.points[static_cast<size_t>(i)].y};
  };
  auto at2 = [&](const int(&i)[2]) {
    const Pt2 a = mean2(m, i), b = mean2(n.points, i);
    return Pt2{a.x - b.x, a.y - b.y};
  };
  const Fapu& u = n.fapu;
  FapFrame& f = out.faps;
  auto set = [&](int fap, float v) { f.set(fap, raw ? v : v / meshLabelGain(fap)); };
  // The jaw by the outer lower lip, which rides on it: the mesh's chin contour is uncertain
  // where the chin meets the neck (on synthetic people r 0.53 for the chin, 0.87 for the lip).
  set(3, down(at1(mesh::kOuterLowerLip)) / u.mns);
  set(4, down(at1(mesh::kOuterUpperLip)) / u.mns);
  const Pt2 lc = at1(mesh::kLeftOuterCorner), rc = at1(mesh::kRightOuterCorner);
  set(6, across(lc) / u.mw);  // + toward the face's left: image right
  set(7, -across(rc) / u.mw);
  set(12, -down(lc) / u.mns);
  set(13, -down(rc) / u.mns);
  set(19, down(at1(mesh::kLeftUpperLid)) / u.irisd);
  set(20, down(at1(mesh::kRightUpperLid)) / u.irisd);
  set(31, -down(at2(mesh::kLeftBrowInner)) / u.ens);
  set(32, -down(at2(mesh::kRightBrowInner)) / u.ens);
  set(33, -down(at2(mesh::kLeftBrowMid)) / u.ens);
  set(34, -down(at2(mesh::kRightBrowMid)) / u.ens);
  set(35, -down(at2(mesh::kLeftBrowOuter)) / u.ens);
  set(36, -down(at2(mesh::kRightBrowOuter)) / u.ens);
  return out;
}

}  // namespace eriface

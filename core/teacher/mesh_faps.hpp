// MPEG-4 FAPs from Face Mesh landmarks, by the FAPs' definitions: a feature point's
// displacement from the person's neutral face along the FAP's axis, in the FAPU of that
// neutral face, after head motion is removed (the similarity that maps the rigid points
// onto the neutral's). Pure arithmetic: the network that finds the points is
// platform/teacher.
#pragma once

#include <stdexcept>
#include <vector>

#include "fap/fap_frame.hpp"
#include "teacher/mesh_points.hpp"

namespace eriface {

struct MeshNeutral {
  MeshLandmarks points{};  // the neutral frames' mean, each mapped onto the first by its rigid similarity
  Pt2 ex{1, 0}, ey{0, 1};  // the face's axes in the image: along the eye line (toward image right), down
  Fapu fapu;               // measured on `points`
  float interOcular = 0;   // between the iris centres, pixels
  int frames = 0;
};

// The person's neutral from one or more frames of it. Throws std::invalid_argument when
// `frames` is empty or the FAPU it gives are not positive (not a face).
MeshNeutral meshNeutral(const std::vector<MeshLandmarks>& frames);

struct MeshFaps {
  FapFrame faps;            // the FAPs of meshLabelledFaps(), FAPU counts
  float rigidResidual = 0;  // RMS distance of the rigid points after the fit, in % of the inter-ocular distance
  float scale = 1;          // the head's size against the neutral's (the fitted similarity's scale)
};
// `raw`: the displacements in FAPU without meshLabelGain's scale (to measure it).
MeshFaps meshFaps(const MeshNeutral& neutral, const MeshLandmarks& frame, bool raw = false);

// The FAPs the mesh labels: those of the engine's it follows on synthetic people where the
// truth is known (jaw, upper lip, lip corners, upper lids, brows; README "Real faces").
// The lower lip against the jaw (5), the lower lids (21, 22), the brows' squeeze (37, 38)
// and the cheeks (41, 42) follow too weakly (r 0.1-0.6) and are left to the synthetic data.
const std::vector<int>& meshLabelledFaps();
// The teacher's raw displacement per FAPU count of the truth, per FAP (1 where not labelled).
float meshLabelGain(int fap);

}  // namespace eriface

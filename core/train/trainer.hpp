// Offline training (float): PCA of the ERIs with the M x M trick (Eigen), J by the variance
// threshold, and one libsvm epsilon- or nu-SVR per FAP with a cross-validated grid search,
// then quantisation into an EriModel. Never linked into the device's per-frame path.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "eri/model.hpp"

namespace eriface {

struct TrainSample {
  std::vector<float> eri;     // masked ERI (ratio, 1 = neutral), then the flow features if any (patch px)
  std::vector<float> target;  // one value per trained FAP (FAPU); NaN: not labelled in this frame
  int sequence = 0;           // which sequence it came from (folds keep sequences apart)
  bool always = false;        // in every SVR's and the grid search's subsample (real people: few and precious)
};

// A band of canonical rows (or a box) with its own eigen-ERI space, and the FAPs regressed
// from it.
struct FaceRegion {
  std::string name;
  int rowBegin = 0, rowEnd = 0;
  std::vector<int> faps;
  bool allFeatures = false;      // its FAPs also see the features of the regions before it
  float theta = 0;               // variance its eigen-ERIs keep; 0: TrainConfig::theta
  int colBegin = 0, colEnd = 0;  // a column range (colEnd 0: all columns)
  int flowPatch = -1;            // >= 0: the region is that flow patch's features, not ERI pixels
  bool isFlow() const { return flowPatch >= 0; }
  bool withPrevious = false;  // its FAPs also see the features of the region just before it
  int svrSamples = 0;         // its SVRs train on at most this many samples; 0: TrainConfig::svrSamples
  bool wholeFace = false;     // its FAPs see the features of every region
};

struct TrainConfig {
  std::vector<int> faps;
  std::vector<FaceRegion> regions;
  float theta = 0.96f;          // variance kept by the eigen-ERIs (eq. 7)
  int maxJ = 80;                // per face region
  std::string svr = "epsilon";  // or "nu"
  int folds = 3;
  int pcaSamples = 2000;   // the basis is computed from at most this many ERIs
  int svrSamples = 2400;   // each SVR is trained on at most this many samples (unless its region says)
  int gridSamples = 900;   // the grid search uses at most this many
  bool shareGamma = true;  // one gamma per face region (its FAPs share kernel evaluations)
  // How far the features are whitened: feature j is its projection over sigma_j = ev_j^(w/2)
  // times the region's constant that keeps the mean feature variance 1. w = 1 gives every
  // feature unit variance; w = 0 one scale per region (the small components, where a real
  // face's texture and light leave most of their energy, are then not blown up).
  double whiten = 1.0;
  // A linear term per FAP over the pooled flow of the patches its SVR sees (the input's flow
  // features, not their eigen-ERIs; weighted ridge, Eigen), the
  // SVR then trained on what the term leaves. Motion measured against the neutral carries
  // over from the synthetic people to real ones where the ERI's intensities do not, and a
  // face far from every support vector (an RBF kernel's values all near 0) still gets the
  // linear term's estimate instead of the SVR's bias (docs/architecture.md).
  bool linear = true;
  // The ridge and the real people's share: on the person-disjoint folds of the real people
  // (the flow's ridge alone, scripts/flow-ridge-kfold.py) 0.3 / 0.3 scored 0.452, 3 / 0.9
  // 0.530; a real face's flow is noisier than a synthetic one's, and the real people's
  // frames are the few that show it.
  double linearRidge = 3.0;      // lambda over the fit's summed weight, on standardised features
  double linearRealShare = 0.9;  // share of the fit's weight on the real people's frames (0: weight 1 each)
  std::vector<int> linearFaps;   // the FAPs that get one (empty: every FAP whose SVR sees a flow region)
  // The upper lids' (19, 20) linear terms also read the ERI's pixels over the eyes (12 x 8
  // about each eye's centre, as the ratio less 1): a closing lid covers the
  // dark iris and the white of the eye, which raises their ratios on any face. On the real
  // people's person-disjoint folds (the linear fit alone) the lids' r went 0.71 / 0.70 ->
  // 0.80 / 0.79 (docs/architecture.md, "The lids' ERI").
  bool linearEyes = true;
  // Each upper lid's linear term reads its own side of the face only: the upper face's flow
  // cells on its side of the midline and its own eye's pixels. The real people (nine tenths
  // of the fit's weight) close both eyes together, so with both eyes' features the ridge
  // shares a lid's weight between the two eyes, and a wink closed both (the linear fit alone
  // on composite real winks, a blink's half beside an open-eyed frame's: the closed eye's
  // estimate over the open one's 0.08 of the labels' difference with both eyes, 0.49 / 0.34
  // with its own; the lids' r on the person-disjoint folds 0.828 / 0.797 -> 0.795 / 0.803).
  bool linearLidsOwnSide = true;
  // The linear terms that read the mouth's flow (the mouth's FAPs: 4, 6, 7, 12, 13) also
  // read the ERI's pixels over the mouth and chin (the columns within 0.75 of the eye
  // distance of the midline, the rows from 0.58 to 1.92 eye distances below the eyes: 1,118
  // pixels, as the ratio less 1): the lips' edges, the teeth and the dark mouth move their
  // ratios on any face. On the real people's folds (the linear fit alone) the stretch went
  // 0.43 / 0.44 -> 0.53 / 0.53 (docs/architecture.md, "The mouth's ERI").
  bool linearMouth = true;
  // How much of the SVR's estimate a FAP with a linear term keeps, per FAP (1 when absent):
  // the SVR learns what the linear term leaves on the training faces, most of them
  // synthetic, and on a real face adds as much noise as it explains. Its coefficients are
  // scaled (the model's coefScale), so the engine is unchanged. The share is chosen on the
  // real people's person-disjoint folds against held-out synthetic people
  // (docs/architecture.md, "The SVR's share beside the linear term").
  std::vector<std::pair<int, double>> residualShare;
  std::function<void(const std::string&)> progress;
};

struct FapReport {
  int fap = 0;
  double C = 0, gamma = 0, epsilon = 0, nu = 0;
  double cvRmse = 0;
  int linearFeatures = 0;             // features of its linear term (0: none)
  std::vector<float> cvTrue, cvPred;  // cross-validated predictions (for the plot)
};

struct TrainReport {
  std::vector<std::vector<double>> regionEigenvalues;  // per face region, all, descending
  std::vector<int> regionJ;                            // eigen-ERIs kept per region
  std::vector<std::string> regionNames;
  std::vector<double> eigenvalues;  // the first region's (stored in the model)
  int J = 0;
  double varianceKept = 0;
  std::vector<std::vector<float>> eigenEris;  // the first few basis vectors (masked)
  std::vector<FapReport> faps;
};

// `flows` (empty: none) are where the samples' flow features were measured; each sample
// then holds mask.size() + flowDims(flows) values.
EriModel trainModel(const CanonicalGeometry& g, const std::vector<uint16_t>& mask,
                    const std::vector<TrainSample>& samples, const TrainConfig& cfg, TrainReport& report,
                    std::span<const FlowPatch> flows = {});

}  // namespace eriface

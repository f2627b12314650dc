// Builds the anatomical local model from a corpus (docs/design.md#model-building; docs/model.md).
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "model/corpus_reader.h"
#include "model/model.h"
#include "result.h"

namespace facesculpt {

struct BuildOptions {
  int patches = 165;
  int modes = 5;
  int subdivide = 0;
  int holdout = 0;  // the last `holdout` subjects stay out of the model
  uint64_t seed = 1;
  // Trains on each subject and its mirror image, on a mirror-symmetric patch layout with mirrored
  // subspaces, so that symmetric edits give mirror-image faces (docs/design.md#symmetry).
  bool symmetric = true;
  double band = 0.5;  // patch overlap width, relative to the mean core radius
  // The band of the patches whose core's centroid lies within `mouth_corner_radius` (mm) of a
  // mouth corner, where the lips meet in sliver triangles (docs/design.md#folds).
  double mouth_corner_band = 1.0;
  double mouth_corner_radius = 15;
  int max_bone_modes = 20;
  // Whether the anatomical subspace moves each sample's bone point too (B_j alpha): the bone
  // change that comes with a skin change in the corpus, added to a bone whose own shape the bone
  // modes and the bone fit already set, so that the skin can leave the bone the user sees (a
  // skull mode then takes bone through the skin). Off by default: the skin keeps its thickness
  // over the bone; faces away from the mean bones come from the bones following the skin
  // (docs/design.md#energy).
  bool bone_point_subspace = false;
  double max_sample_thickness_mm = 20;  // anatomical samples only where skin lies this close over bone
  int sample_stride = 8;                // one site per n such corpus vertices (docs/design.md#anatomy-weight)
  int threads = 2;
  std::function<void(const std::string& stage)> progress;  // may be empty
};

Result<Model> build_model(const CorpusData& corpus, const BuildOptions& options);

// The coefficients (M) of patch P that fit `face` (#V, the model's topology) best, with the
// patch's rigid motion x = R (centroid + mean + modes alpha) + t, by alternating the two.
Eigen::VectorXd patch_fit(const Patch& P, const std::vector<Vec3>& face, Eigen::Matrix3d* R, Vec3* t);

// Reconstruction of a face (same topology as the model's) from its projection onto every
// patch basis, blended: each patch is rigidly fitted with its coefficients, then the patch
// predictions are blended with the model's weights. #V positions.
std::vector<Vec3> reconstruct_from_patches(const Model& model, const std::vector<Vec3>& face);

}  // namespace facesculpt

// The bone template of the stand-in corpus: ArtiSynth's CT-derived cranium + maxilla (the
// skull) and mandible (the jaw), turned into MakeHuman's frame and registered once to the mean
// head so that skin thickness at the landmarks matches published soft-tissue depths.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "bvh.h"
#include "corpus/closed_skin.h"
#include "corpus/skin_landmarks.h"
#include "mesh.h"
#include "result.h"

namespace facesculpt {

struct BoneTemplate {
  Mesh skull;                        // cranium, maxilla, then the frontal completion; mm, MakeHuman frame
  Mesh jaw;                          // mandible with lower teeth
  int cranium_vertices = 0;          // skull.V[0, cranium_vertices) are the ArtiSynth cranium
  int maxilla_vertices = 0;          // the next maxilla_vertices are the ArtiSynth maxilla
  int frontal_vertices = 0;          // the rest: frontal and nasal bone taken from the odedstein skull
  double completion_icp_rms_mm = 0;  // fit of the odedstein skull to the ArtiSynth bones
};

// Reads bones/artisynth/{cranium,maxilla,jaw}.obj and rotates them from ArtiSynth's frame
// (+Z up, face toward -Y) into MakeHuman's (+Y up, face toward +Z), millimetres. ArtiSynth's
// cranium is a vault cap without the frontal and nasal bones (the forehead is open), so the
// skull is completed there with the matching region of bones/odedstein/skull_low_resolution.obj,
// registered to the ArtiSynth bones by a trimmed similarity ICP.
Result<BoneTemplate> load_artisynth_bones(const std::filesystem::path& data_dir);

struct LandmarkFit {
  std::string name;
  double published_mm = 0;
  double rigid_mm = 0;   // after the symmetric similarity + axis-scale fit
  double smooth_mm = 0;  // after the smooth RBF correction
  double final_mm = 0;   // after the push that keeps all bone behind the skin
};

struct BoneRegistration {
  double pitch_deg = 0;
  Vec3 translation = Vec3::Zero();
  Vec3 scale = Vec3::Ones();
  double jaw_pitch_deg = 0;  // jaw about its condyles, after the whole-set transform
  Vec3 jaw_translation = Vec3::Zero();
  std::vector<LandmarkFit> fits;
  int pushed_vertices = 0;  // bone vertices moved inward to keep 3 mm behind the mean skin
};

// Registers `bones` to `skin` in place: a symmetric transform (pitch about X, translation in
// the midsagittal plane, a scale per axis) fitted by Levenberg-Marquardt to the published
// thickness at the landmarks, then a Gaussian-RBF displacement (sigma `rbf_sigma_mm`) that
// takes out what remains. Adds the bone-defined skin landmarks gonion_l/r and zygion_l/r to
// `landmarks`. `published` maps landmark names to thickness in mm. The fit's numeric
// derivatives run on `threads` threads; the result does not depend on how many.
Result<BoneRegistration> register_bones(BoneTemplate* bones, const Mesh& skin, std::vector<Landmark>* landmarks,
                                        const std::map<std::string, double>& published, double rbf_sigma_mm,
                                        int threads = 1);

// Soft-tissue depth at skin point s with outward normal n: the distance to the nearest bone
// point, negative when that point lies in front of the skin (bone showing through).
double soft_tissue_depth(const TriangleBvh& bone, const Vec3& s, const Vec3& n, Vec3* closest = nullptr);

// Smooth collision resolution: bone vertices less than `min_depth_mm` inside the closed skin
// are pushed inward (away from the nearest skin point), each push spread with
// Gaussian weights (sigma 6 mm) over the neighbourhood so the bone dents smoothly; up to ten
// rounds, until no vertex is too close. Returns how many vertices were too close at the start.
int push_behind_skin(std::vector<Vec3>* bone, const ClosedSkin& skin, double min_depth_mm);

// Skull and jaw as one triangle soup (jaw vertices offset by skull.V.size()).
void bone_soup(const Mesh& skull, const Mesh& jaw, std::vector<Vec3>* V, std::vector<Triangle>* T);

}  // namespace facesculpt

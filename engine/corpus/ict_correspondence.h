// A dense correspondence between the ICT neutral skin and a MakeHuman-topology skin
// (docs/design.md#ict): a similarity from matching landmarks, then the skin deformed onto the
// ICT surface by non-rigid ICP, read off as barycentric maps both ways.
#pragma once

#include <Eigen/Dense>
#include <vector>

#include "corpus/ict_face.h"
#include "corpus/skin_landmarks.h"
#include "mesh.h"
#include "model/deformation_transfer.h"
#include "result.h"
#include "software_render.h"

namespace facesculpt {

// Where points lie on a triangle list: per point a triangle (-1: on none) and weights of its
// corners a, b, c.
struct SurfaceMap {
  std::vector<int> triangle;
  std::vector<Vec3> barycentric;
};

struct IctCorrespondence {
  // ICT (mm) into the skin's frame: p' = scale * rotation * p + translation.
  double scale = 1;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Vec3 translation = Vec3::Zero();
  std::vector<Triangle> ict_triangles, skin_triangles;
  std::vector<Vec3> skin;                    // #V the skin it was made on
  std::vector<Vec3> fitted;                  // #V skin vertices deformed onto the ICT skin (skin frame)
  std::vector<Vec3> ict_aligned;             // #ICT vertices: the ICT skin in the skin's frame
  std::vector<std::vector<int>> ict_faces;   // its polygons
  SurfaceMap skin_to_ict;                    // #V skin: into ict_triangles (-1 off the ICT face part)
  SurfaceMap ict_to_skin;                    // #face ICT vertices: into skin_triangles
  std::vector<int> ict_under_skin_triangle;  // #skin_triangles: the ICT triangle at its centroid (-1: none)
  // Fit, over the skin vertices mapped onto the ICT face part: distance of the deformed skin
  // from the ICT surface (RMS and max, mm), and the landmarks' RMS distance after the fit.
  double fit_rms_mm = 0, fit_max_mm = 0, landmark_rms_mm = 0;
  int fit_vertices = 0;
  double similarity_rms_mm = 0;  // the landmarks' RMS distance after the similarity alone
};

// skin  the MakeHuman-topology skin (mm, +Y up, +Z forward) with its landmarks
// (find_skin_landmarks). Fails when a landmark is missing or the ICP fails.
Result<IctCorrespondence> register_ict(const IctFace& ict, const Mesh& skin, const std::vector<Landmark>& landmarks);

// The maps as text (docs/corpus.md#ict): a line "s VERTEX TRIANGLE B0 B1 B2" per skin vertex
// (onto ict_triangles; TRIANGLE -1 off the ICT skin), "i VERTEX TRIANGLE B0 B1 B2" per ICT face
// vertex (onto skin_triangles), then the triangle lists "t ICT A B C" and "u SKIN A B C" the
// indices refer to.
std::string correspondence_text(const IctCorrespondence& c);

// A picture of the two surfaces (docs/corpus.md#ict): the skin in a skin tone, the ICT skin in
// blue, each drawn where it is in front (so the pattern shows where they part), front and side,
// after the similarity and after the non-rigid fit.
Image correspondence_picture(const IctCorrespondence& c, const std::vector<std::vector<int>>& skin_faces);

// An offset field of the ICT skin (#ICT vertices, ICT frame) at the skin's vertices, in the
// skin's frame: scale * rotation * (interpolated offset); zero where a vertex maps off the face.
std::vector<Vec3> skin_offsets(const IctCorrespondence& c, const std::vector<Vec3>& ict_offsets);

// The ICT expressions on `skin` (the skin the correspondence was made on, or one of its
// topology near it): per expression the offsets (#V, mm, at weight 1) whose triangle gradients
// best match those of the ICT shape under each skin triangle, rotated into the skin's frame
// (deformation transfer); each holds the vertices its skin_offsets move by less than 0.01 mm.
// `direct` (may be null) gets skin_offsets of each expression, the correspondence's reading.
Result<std::vector<std::vector<Vec3>>> transfer_expressions(const IctFace& ict, const IctCorrespondence& c,
                                                            const std::vector<Vec3>& skin,
                                                            std::vector<std::vector<Vec3>>* direct);

}  // namespace facesculpt

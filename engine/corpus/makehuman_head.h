// The skin template of the stand-in corpus: the MakeHuman hm08 head, cropped from base.obj, in
// millimetres, and MakeHuman morph targets restricted to that crop.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "mesh.h"
#include "model/helper_mesh.h"
#include "result.h"

namespace facesculpt {

// base.obj and MakeHuman's targets are in decimetres; the corpus in millimetres.
inline constexpr double kDecimetreToMm = 100.0;

struct MakeHumanHead {
  Mesh skin;                    // the crop: #V positions (mm, +Y up, +Z forward), quads
  std::vector<int> base_index;  // #V: crop vertex -> hm08 vertex index
  std::vector<int> crop_index;  // #base vertices: hm08 vertex -> crop vertex, or -1
  int base_vertex_count = 0;    // vertices in base.obj
  int removed_interior = 0;     // hidden vertices dropped (mouth cavity and the like)
  // #V texture coordinates from base.obj's `vt`. Where a vertex has several (a UV seam), the
  // one most of its body faces use, the lowest vt index among equals (docs/corpus.md#uv).
  std::vector<Vec2> uv;
  // The eyes, teeth and tongue (base.obj's helper groups, mm, same frame as `skin`; the same
  // rule for their texture coordinates); their anchors are left for the model to choose.
  std::vector<HelperMesh> helpers;
  // The whole of base.obj, for the character (docs/design.md#character): every vertex (mm, the
  // body's and the helpers'), the body group's polygons over them, and one texture coordinate per
  // body vertex (the same rule as `uv`). Body vertices are the first #body_uv.
  std::vector<Vec3> base_V;
  std::vector<std::vector<int>> body_F;
  std::vector<Vec2> body_uv;
};

// base.obj's helper groups that become parts of the head: group, name, what carries it.
struct HelperGroup {
  const char* group;
  const char* name;
  int bone;  // kFollowsSkin, kFollowsJaw or kFollowsSkull
};
inline constexpr HelperGroup kHelperGroups[] = {{"helper-l-eye", "eye_l", kFollowsSkin},
                                                {"helper-r-eye", "eye_r", kFollowsSkin},
                                                {"helper-upper-teeth", "teeth_upper", kFollowsSkull},
                                                {"helper-lower-teeth", "teeth_lower", kFollowsJaw},
                                                {"helper-tongue", "tongue", kFollowsJaw}};

// Reads makehuman/3dobjs/base.obj and makehuman/head_vertices_hm08.txt under `data_dir` and
// crops the head (see docs/corpus.md): the body group at and above 20 mm below the lowest
// head-weighted vertex (head, ears, upper neck), minus vertices that no ray from outside can
// see (the mouth cavity), largest connected piece.
Result<MakeHumanHead> crop_makehuman_head(const std::filesystem::path& data_dir);

struct MorphTarget {
  std::string name;           // path under makehuman/targets without extension
  std::vector<Vec3> delta;    // #V offsets on the crop, mm
  bool touches_crop = false;  // false when every offset lies outside the crop
};

// Loads makehuman/targets/<name>.target (or .target.gz) restricted to the crop.
Result<MorphTarget> load_crop_target(const std::filesystem::path& data_dir, const std::string& name,
                                     const MakeHumanHead& head);

}  // namespace facesculpt

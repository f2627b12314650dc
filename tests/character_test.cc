// The whole character that `facesculpt sculpt --out X.glb` writes: the sculpted face set into
// MakeHuman's body exactly, a seam with no step, the body below the neck left alone by face
// edits, MakeHuman's skeleton with weights that bend an arm and open the jaw, the eyes with their
// iris texture, and the validator's and assimp's verdicts.
#include "editor/character.h"

#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include <Eigen/Geometry>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "cli_run.h"
#include "editor/face_export.h"
#include "gltf_read.h"
#include "model/corpus_reader.h"
#include "model/model_builder.h"
#include "model/model_io.h"
#include "model/subdivision.h"
#include "test_data.h"

namespace facesculpt {
namespace {

namespace fs = std::filesystem;

int node_named(const tinygltf::Model& g, const std::string& name) {
  for (size_t n = 0; n < g.nodes.size(); ++n)
    if (g.nodes[n].name == name) return static_cast<int>(n);
  return -1;
}

class CharacterTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(testing::fresh_temp_dir("character"));
    auto c = read_corpus(TEST_CORPUS_DIR);
    ASSERT_TRUE(c.ok()) << c.error();
    ASSERT_FALSE(c->character.empty()) << "the test corpus has no character/";
    BuildOptions o;
    o.patches = 80;
    auto m = build_model(*c, o);
    ASSERT_TRUE(m.ok()) << m.error();
    model_ = new Model(std::move(*m));
    ASSERT_TRUE(save_model(*model_, *dir_ / "m.fsm").ok());
    // The same sculpt three ways: the character, the head alone, and the character of a face
    // edit only (a nose drag) beside the unsculpted character.
    std::ofstream(*dir_ / "drag.json") << R"({"version": 1, "ops": [
        {"op": "drag", "landmark": "nose_tip", "by": [0, 0, 4], "inner": 8, "outer": 25}]})";
    std::ofstream(*dir_ / "none.json") << R"({"version": 1, "ops": []})";
    std::ofstream(*dir_ / "age.json") << R"({"version": 1, "ops": [
        {"op": "mode", "mode": "semantic"}, {"op": "semantic", "feature": "age", "value": 15}]})";
    for (auto [script, out, extra] : {std::tuple{"drag.json", "drag.glb", ""},
                                      {"drag.json", "drag_head.glb", " --head-only"},
                                      {"none.json", "none.glb", ""},
                                      {"age.json", "age.glb", ""}}) {
      const CliRun r = sculpt("--script " + path(script) + " --out " + path(out) + extra);
      ASSERT_EQ(r.status, 0) << r.err;
    }
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
    delete model_;
  }
  static std::string path(const std::string& name) { return (*dir_ / name).string(); }
  static CliRun sculpt(const std::string& args) {
    return facesculpt("sculpt --model " + path("m.fsm") + " --backend cpu --quiet " + args, *dir_);
  }
  static tinygltf::Model load_glb(const std::string& name) { return read_glb(path(name)); }
  static std::vector<Vec3> body_positions(const tinygltf::Model& g) {
    return vec3s(g, mesh_named(g, "body")->primitives[0].attributes.at("POSITION"));
  }

  static fs::path* dir_;
  static Model* model_;
};
fs::path* CharacterTest::dir_ = nullptr;
Model* CharacterTest::model_ = nullptr;

// The face part of the character is the head-only export's face, vertex for vertex.
TEST_F(CharacterTest, TheFaceSitsInTheBodyExactlyWhereTheHeadExportPutsIt) {
  const tinygltf::Model body = load_glb("drag.glb"), head = load_glb("drag_head.glb");
  ASSERT_TRUE(mesh_named(body, "body"));
  ASSERT_FALSE(mesh_named(body, "face"));
  const std::vector<Vec3> B = body_positions(body);
  const std::vector<Vec3> F = vec3s(head, mesh_named(head, "face")->primitives[0].attributes.at("POSITION"));
  ASSERT_EQ(F.size(), model_->mean_face.size());
  ASSERT_GT(B.size(), F.size() + 9000);  // the body: hm08's 13,380 vertices less the face's
  double worst = 0;
  for (size_t v = 0; v < F.size(); ++v) worst = std::max(worst, (B[v] - F[v]).norm());
  std::printf("face part vs head-only face: largest difference %.2e mm over %zu vertices; character %zu vertices\n",
              worst, F.size(), B.size());
  EXPECT_LT(worst, 0.01);
}

// One connected mesh, every vertex used, and no step at the seam: the displacement a sculpt
// brings (sculpted minus unsculpted character), its uniform Laplacian at the face's boundary no
// larger than beside it on the face or inside the face; and nothing below the base of the neck
// moved by a face edit, while an age edit does move the body (so the measure can tell).
TEST_F(CharacterTest, TheSeamHasNoStepAndAFaceEditLeavesTheBodyBelowTheNeck) {
  const CharacterTopology t = character_topology(*model_, model_->faces, int(model_->mean_face.size()));
  const tinygltf::Model none = load_glb("none.glb"), drag = load_glb("drag.glb"), age = load_glb("age.glb");
  const std::vector<Vec3> V0 = body_positions(none), V1 = body_positions(drag), V2 = body_positions(age);
  ASSERT_EQ(V0.size(), size_t(t.vertex_count()));
  // Connected: a union-find over the polygons' edges.
  std::vector<int> parent(V0.size());
  for (size_t v = 0; v < parent.size(); ++v) parent[v] = int(v);
  std::function<int(int)> find = [&](int x) { return parent[x] == x ? x : parent[x] = find(parent[x]); };
  std::vector<std::set<int>> nbr(V0.size());
  for (const auto& f : t.F)
    for (size_t k = 0; k < f.size(); ++k) {
      int a = f[k], b = f[(k + 1) % f.size()];
      parent[find(a)] = find(b);
      nbr[a].insert(b);
      nbr[b].insert(a);
    }
  std::set<int> roots;
  for (size_t v = 0; v < V0.size(); ++v)
    if (!nbr[v].empty()) roots.insert(find(int(v)));
  EXPECT_EQ(roots.size(), 1u);
  for (size_t v = 0; v < V0.size(); ++v) EXPECT_FALSE(nbr[v].empty()) << "vertex " << v << " is in no polygon";

  const int nv = t.face_vertices;
  auto laplacian = [&](const std::vector<Vec3>& D, int v) {
    Vec3 s = Vec3::Zero();
    for (int n : nbr[v]) s += D[n];
    return (D[v] - s / double(nbr[v].size())).norm();
  };
  // Seam: face vertices with a neighbour outside the face.
  std::vector<char> seam_vertex(V0.size(), 0);
  for (int v = 0; v < nv; ++v)
    seam_vertex[v] = std::any_of(nbr[v].begin(), nbr[v].end(), [&](int n) { return n >= nv; });
  auto at_seam = [&](int v) { return seam_vertex[v] != 0; };
  for (auto [name, V] : {std::pair{"drag", &V1}, {"age", &V2}}) {
    std::vector<Vec3> D(V0.size());
    for (size_t v = 0; v < V0.size(); ++v) D[v] = (*V)[v] - V0[v];
    // Means over the seam, the rest of the face, and the rings beside the seam (the face's
    // vertices next to it, the body's).
    double seam = 0, inside = 0, ring_in = 0, ring_out = 0;
    int ns = 0, ni = 0, nri = 0, nro = 0;
    for (int v = 0; v < int(V0.size()); ++v) {
      const double l = laplacian(D, v);
      if (at_seam(v)) {
        seam += l, ++ns;
        continue;
      }
      if (v < nv) inside += l, ++ni;
      if (std::any_of(nbr[v].begin(), nbr[v].end(), at_seam))
        (v < nv ? ring_in : ring_out) += l, ++(v < nv ? nri : nro);
    }
    seam /= std::max(ns, 1);
    inside /= std::max(ni, 1);
    ring_in /= std::max(nri, 1);
    ring_out /= std::max(nro, 1);
    std::printf(
        "%s: mean |Laplacian of the displacement| at the seam %.4f mm (%d vertices), inside the face %.4f mm; "
        "beside the seam the face %.4f mm (%d), the body %.4f mm (%d)\n",
        name, seam, ns, inside, ring_in, nri, ring_out, nro);
    EXPECT_GT(ns, 50);
    // A step at the seam is a seam rougher than the face beside it. The drag's seam is flat;
    // under an age edit the seam is 1.12x the face's ring next to it and 1.10x the body's (on
    // the fixture model), 1.35x the face's own mean, which the skin held to its thickness over
    // the bones keeps smoother than the neck's (with the bone-point subspace 1.07x; a harmonic
    // field gave 3.5x the face's mean, a biharmonic one 1.12x; docs/design.md#character-seam).
    EXPECT_LE(seam, 1.25 * std::max(ring_in, inside)) << name;
  }
  const BodyField field(model_->character);
  double drag_below = 0, age_below = 0, drag_shoulders = 0;
  int below = 0;
  for (size_t k = 0; k < t.body_vertex.size(); ++k) {
    const double y = model_->character.body[t.body_vertex[k]].y();
    if (y >= field.neck_base_y()) continue;
    ++below;
    drag_below = std::max(drag_below, (V1[nv + k] - V0[nv + k]).norm());
    age_below = std::max(age_below, (V2[nv + k] - V0[nv + k]).norm());
    if (y < field.fade_end_y()) drag_shoulders = std::max(drag_shoulders, (V1[nv + k] - V0[nv + k]).norm());
  }
  // No overshoot in the neck between the face and the fade's end (|x| < 70 mm: the shoulders
  // beside it follow the macro targets' own change): under age +15 no neck vertex moves further
  // than the face's boundary or the body just below the fade.
  double band = 0, bound = 0;
  for (size_t k = 0; k < t.body_vertex.size(); ++k) {
    const Vec3& r = model_->character.body[t.body_vertex[k]];
    const double m = (V2[nv + k] - V0[nv + k]).norm();
    if (r.y() >= field.fade_end_y() && std::abs(r.x()) < 70) band = std::max(band, m);
    if (r.y() < field.fade_end_y() && r.y() > field.fade_end_y() - 40) bound = std::max(bound, m);
  }
  for (int v = 0; v < nv; ++v)
    if (at_seam(v)) bound = std::max(bound, (V2[v] - V0[v]).norm());
  std::printf("age +15: the band moves at most %.2f mm, its ends %.2f mm\n", band, bound);
  EXPECT_LE(band, bound * 1.05);
  std::printf(
      "below the neck (%d vertices): a nose drag moves them at most %.2e mm (%.1e below the fade), age +15 %.1f mm\n",
      below, drag_below, drag_shoulders, age_below);
  EXPECT_GT(below, 5000);
  EXPECT_LE(drag_below, 0.1);
  EXPECT_EQ(drag_shoulders, 0.0);
  EXPECT_GT(age_below, 1.0);
}

// Edges used by one polygon only (the mesh's own boundary: its holes).
int open_edges(const std::vector<std::vector<int>>& F) {
  std::map<std::pair<int, int>, int> uses;
  for (const auto& f : F)
    for (size_t k = 0; k < f.size(); ++k) {
      const int a = f[k], b = f[(k + 1) % f.size()];
      ++uses[{std::min(a, b), std::max(a, b)}];
    }
  int n = 0;
  for (const auto& [e, u] : uses) n += u == 1;
  return n;
}

// No crack where the face meets the body, also when the face is subdivided (its boundary then has
// vertices that the body's polygons do not: they are split at the seam): the character has the
// open edges hm08's body has, no more, at every level of detail.
TEST_F(CharacterTest, NoCrackAtTheSeamOnASubdividedFace) {
  const int body_open = open_edges(model_->character.body_faces);
  const CharacterTopology t0 = character_topology(*model_, model_->faces, int(model_->mean_face.size()));
  EXPECT_EQ(open_edges(t0.F), body_open);
  EXPECT_TRUE(t0.centre_of.empty());
  auto c = read_corpus(TEST_CORPUS_DIR);
  ASSERT_TRUE(c.ok()) << c.error();
  BuildOptions o;
  o.patches = 40;
  o.subdivide = 2;
  auto m = build_model(*c, o);
  ASSERT_TRUE(m.ok()) << m.error();
  const CharacterTopology t2 = character_topology(*m, m->faces, int(m->mean_face.size()));
  auto coarse = coarser_faces(m->faces);
  ASSERT_TRUE(coarse.ok());
  int n1 = 0;
  for (const auto& f : *coarse)
    for (int v : f) n1 = std::max(n1, v + 1);
  const CharacterTopology t1 = character_topology(*m, *coarse, n1);
  std::printf("open edges: body %d; character at 0, 1, 2 subdivisions %d, %d, %d (%zu, %zu seam polygons split)\n",
              body_open, open_edges(t0.F), open_edges(t1.F), open_edges(t2.F), t1.centre_of.size(),
              t2.centre_of.size());
  EXPECT_EQ(open_edges(t1.F), body_open);
  EXPECT_EQ(open_edges(t2.F), body_open);
  EXPECT_GT(t2.centre_of.size(), 100u);
  // Its character with two levels of detail: the body's coarser level is an MSFT_lod node, and
  // the validator accepts the whole.
  ASSERT_TRUE(save_model(*m, *dir_ / "m2.fsm").ok());
  const CliRun r = facesculpt("sculpt --model " + path("m2.fsm") + " --backend cpu --quiet --script " +
                                  path("drag.json") + " --lods 3 --out " + path("lod.glb"),
                              *dir_);
  ASSERT_EQ(r.status, 0) << r.err;
  const tinygltf::Model g = load_glb("lod.glb");
  EXPECT_TRUE(mesh_named(g, "body_lod1") && mesh_named(g, "body_lod2"));
  const Verdict v = validate_gltf(path("lod.glb"), path("lod.txt"));
  EXPECT_TRUE(v.clean()) << v.said;
}

// The skeleton is MakeHuman's default (163 bones, every one a joint of the skin); the jaw bone at
// the model's condyles, the eye bones at the eyeball centres; posing the left upper arm 45
// degrees moves the hand and not the head; turning the jaw opens the mouth and not the forehead.
TEST_F(CharacterTest, TheSkeletonBendsTheArmAndOpensTheJaw) {
  const tinygltf::Model g = load_glb("drag.glb");
  ASSERT_EQ(g.skins.size(), 1u);
  const tinygltf::Skin& skin = g.skins[0];
  EXPECT_EQ(skin.joints.size(), 163u);
  EXPECT_EQ(skin.joints.size(), model_->character.bones.size());
  // World positions of the joints (translations only, the bones' frames are the head frame's).
  std::vector<int> parent(g.nodes.size(), -1);
  for (size_t n = 0; n < g.nodes.size(); ++n)
    for (int c : g.nodes[n].children) parent[c] = int(n);
  auto world = [&](int n) {
    Vec3 p = Vec3::Zero();
    for (int x = n; x >= 0; x = parent[x])
      if (g.nodes[x].translation.size() == 3)
        p += Vec3(g.nodes[x].translation[0], g.nodes[x].translation[1], g.nodes[x].translation[2]);
    return p;
  };
  std::map<std::string, int> joint_of;  // bone name -> index in JOINTS_0
  for (size_t j = 0; j < skin.joints.size(); ++j) joint_of[g.nodes[skin.joints[j]].name] = int(j);
  for (const char* n : {"root", "head", "jaw", "eye.L", "eye.R", "upperarm01.L", "wrist.L", "neck01"})
    ASSERT_TRUE(joint_of.count(n)) << n;
  const Vec3 chin = model_->mean_face[model_->landmarks.at("pogonion")];
  const Vec3 jaw = world(skin.joints[joint_of["jaw"]]);
  EXPECT_LT(jaw.z(), chin.z() - 40);  // the condyles: behind and above the chin
  EXPECT_GT(jaw.y(), chin.y());
  const Vec3 eye_l = world(skin.joints[joint_of["eye.L"]]), eye_r = world(skin.joints[joint_of["eye.R"]]);
  EXPECT_GT(eye_l.x(), 20);  // the subject's left, +x
  EXPECT_LT(eye_r.x(), -20);
  const tinygltf::Primitive& prim = mesh_named(g, "body")->primitives[0];
  const std::vector<Vec3> V = body_positions(g);
  const auto J = elements(g, prim.attributes.at("JOINTS_0")), W = elements(g, prim.attributes.at("WEIGHTS_0"));
  // Linear blend skinning with one bone turned by R about its head: a vertex moves by its
  // weights on that bone's subtree.
  auto subtree = [&](const std::string& bone) {
    std::set<int> in;
    const int root = skin.joints[joint_of[bone]];
    for (size_t j = 0; j < skin.joints.size(); ++j)
      for (int x = skin.joints[j]; x >= 0; x = parent[x])
        if (x == root) in.insert(int(j));
    return in;
  };
  auto pose = [&](const std::string& bone, const Eigen::Matrix3d& R) {
    const std::set<int> in = subtree(bone);
    const Vec3 c = world(skin.joints[joint_of[bone]]);
    std::vector<double> moved(V.size());
    for (size_t v = 0; v < V.size(); ++v) {
      double w = 0;
      for (int k = 0; k < 4; ++k) w += in.count(int(J[v][k])) ? W[v][k] : 0;
      moved[v] = (w * (R * (V[v] - c) + c - V[v])).norm();
    }
    return moved;
  };
  auto most_weighted = [&](const std::string& bone) {
    int best = -1;
    double bw = 0;
    for (size_t v = 0; v < V.size(); ++v)
      for (int k = 0; k < 4; ++k)
        if (int(J[v][k]) == joint_of[bone] && W[v][k] > bw) bw = W[v][k], best = int(v);
    return best;
  };
  const int hand = most_weighted("wrist.L"), nose = model_->landmarks.at("nose_tip");
  ASSERT_GE(hand, 0);
  const auto arm = pose("upperarm01.L", Eigen::AngleAxisd(M_PI / 4, Vec3::UnitX()).toRotationMatrix());
  std::printf("upper arm 45 deg: the hand moves %.0f mm, the nose tip %.2f mm\n", arm[hand], arm[nose]);
  EXPECT_GT(arm[hand], 100);
  EXPECT_EQ(arm[nose], 0);
  const int pogonion = model_->landmarks.at("pogonion"), glabella = model_->landmarks.at("glabella");
  const auto open = pose("jaw", Eigen::AngleAxisd(M_PI / 12, Vec3::UnitX()).toRotationMatrix());
  std::printf("jaw 15 deg: the chin moves %.1f mm, the glabella %.2f mm\n", open[pogonion], open[glabella]);
  EXPECT_GT(open[pogonion], 10);
  EXPECT_LT(open[glabella], 0.5);
}

// The eyes: the proxy with its texture coordinates, the iris as an embedded PNG that the eye
// material samples; skull and jaw only with --with-bones; one morph target per slider and per
// expression on the body, named; and the Khronos validator with no error and no warning.
TEST_F(CharacterTest, EyesTextureMorphTargetsAndTheValidator) {
  const tinygltf::Model g = load_glb("drag.glb");
  const tinygltf::Mesh* eyes = mesh_named(g, "eyes");
  ASSERT_TRUE(eyes);
  EXPECT_FALSE(mesh_named(g, "eye_l"));
  EXPECT_FALSE(mesh_named(g, "skull"));
  EXPECT_FALSE(mesh_named(g, "jaw"));
  for (const char* n : {"teeth_upper", "teeth_lower", "tongue"}) EXPECT_TRUE(mesh_named(g, n)) << n;
  const tinygltf::Primitive& ep = eyes->primitives[0];
  ASSERT_TRUE(ep.attributes.count("TEXCOORD_0"));
  const auto& mat = g.materials[ep.material];
  ASSERT_GE(mat.pbrMetallicRoughness.baseColorTexture.index, 0);
  const tinygltf::Image& img = g.images[g.textures[mat.pbrMetallicRoughness.baseColorTexture.index].source];
  EXPECT_EQ(img.mimeType, "image/png");
  EXPECT_EQ(img.width, 1024);  // tinygltf decoded it
  EXPECT_EQ(img.height, 1024);
  // The body's targets: every slider and expression.
  const tinygltf::Mesh& body = *mesh_named(g, "body");
  const size_t S = model_->semantics.size(), E = model_->expressions.size();
  ASSERT_EQ(body.primitives[0].targets.size(), S + E);
  ASSERT_EQ(size_t(body.extras.Get("targetNames").ArrayLen()), S + E);
  // A slider's target moves the body too (age moves the whole character), an expression's only the face.
  const int nv = int(model_->mean_face.size());
  auto largest_off_face = [&](int k) {
    double most = 0;
    const std::vector<Vec3> d = vec3s(g, body.primitives[0].targets[k].at("POSITION"));
    for (size_t v = nv; v < d.size(); ++v) most = std::max(most, d[v].norm());
    return most;
  };
  EXPECT_EQ(body.extras.Get("targetNames").Get(0).Get<std::string>(), "age");
  const double age_body = largest_off_face(0), expr_body = largest_off_face(int(S));
  std::printf("morph targets beyond the face: age %.2f mm a year, %s %.2e mm\n", age_body,
              body.extras.Get("targetNames").Get(int(S)).Get<std::string>().c_str(), expr_body);
  EXPECT_GT(age_body, 0.05);
  EXPECT_LT(expr_body, 1e-6);

  ASSERT_EQ(sculpt("--script " + path("drag.json") + " --out " + path("bones.glb") + " --with-bones").status, 0);
  const tinygltf::Model b = load_glb("bones.glb");
  EXPECT_TRUE(mesh_named(b, "skull") && mesh_named(b, "jaw"));

  const Verdict v = validate_gltf(path("drag.glb"), path("validator.txt"));
  std::printf("%s", v.said.c_str());
  EXPECT_TRUE(v.clean()) << v.said;
}

// assimp reads the character: its meshes, the body's vertices, and as bones at least every joint
// that weighs on a vertex (assimp lists a bone per mesh that it moves).
TEST_F(CharacterTest, AssimpReadsTheCharacter) {
  ASSERT_EQ(std::system("command -v assimp > /dev/null 2>&1"), 0) << "assimp (assimp-utils) is not installed";
  const std::string cmd = "assimp info " + path("drag.glb") + " > " + path("assimp.txt") + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << testing::slurp_file(path("assimp.txt"));
  const std::string info = testing::slurp_file(path("assimp.txt"));
  auto count = [&](const std::string& label) {
    const size_t at = info.find(label);
    return at == std::string::npos ? -1 : std::atoi(info.c_str() + at + label.size());
  };
  std::printf("assimp: %d meshes, %d bones, body %d vertices\n", count("\nMeshes:"), count("\nBones:"),
              count("(body): ["));
  const tinygltf::Model g = load_glb("drag.glb");
  int bones = 0;
  for (const auto& m : g.meshes) {
    std::set<int> used;
    const auto& a = m.primitives[0].attributes;
    const auto J = elements(g, a.at("JOINTS_0")), W = elements(g, a.at("WEIGHTS_0"));
    for (size_t v = 0; v < J.size(); ++v)
      for (int k = 0; k < 4; ++k)
        if (W[v][k] > 0) used.insert(int(J[v][k]));
    bones += int(used.size());
  }
  EXPECT_EQ(count("\nMeshes:"), 5);     // body, eyes, teeth (2), tongue
  EXPECT_GE(count("\nBones:"), bones);  // assimp also lists some joints that only zero weights name
  EXPECT_LE(count("\nBones:"), 163 * 5);
  EXPECT_GT(bones, 100);
  EXPECT_GT(count("(body): ["), 13000);
}

// A model file keeps its character through save and load; a model without one (format 2 and
// older) still loads and exports the head alone.
TEST_F(CharacterTest, TheModelFileCarriesTheCharacterAndOldModelsExportTheHead) {
  auto back = load_model(path("m.fsm"));
  ASSERT_TRUE(back.ok()) << back.error();
  const CharacterRig& a = model_->character;
  const CharacterRig& b = back->character;
  EXPECT_EQ(b.body, a.body);
  EXPECT_EQ(b.face_body, a.face_body);
  EXPECT_EQ(b.bones.size(), a.bones.size());
  EXPECT_EQ(b.macro.size(), 48u);
  EXPECT_EQ(b.eyes.texture_png, a.eyes.texture_png);
  EXPECT_NEAR(b.mean.age, a.mean.age, 1e-12);
  Model old = *model_;
  old.character = CharacterRig{};
  ASSERT_TRUE(save_model(old, *dir_ / "old.fsm").ok());
  const CliRun r = facesculpt("sculpt --model " + path("old.fsm") + " --backend cpu --quiet --script " +
                                  path("drag.json") + " --out " + path("old.glb"),
                              *dir_);
  ASSERT_EQ(r.status, 0) << r.err;
  const tinygltf::Model g = load_glb("old.glb");
  EXPECT_TRUE(mesh_named(g, "face"));
  EXPECT_FALSE(mesh_named(g, "body"));
}

}  // namespace
}  // namespace facesculpt

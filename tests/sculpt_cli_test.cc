// facesculpt sculpt as a user runs it: the Fig. 8 script, glTF and OBJ that read back as the
// face, sessions that continue exactly, and bad input that writes nothing.
#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include <nlohmann/json.hpp>

#include "cli_run.h"
#include "editor/editor.h"
#include "editor/face_export.h"
#include "editor/session.h"
#include "gltf_read.h"
#include "model/corpus_reader.h"
#include "model/model_builder.h"
#include "model/model_io.h"
#include "obj_io.h"
#include "solver/gauss_newton.h"
#include "test_data.h"

namespace facesculpt {
namespace {

namespace fs = std::filesystem;

class SculptCliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(testing::fresh_temp_dir("sculpt"));
    auto c = read_corpus(TEST_CORPUS_DIR);
    ASSERT_TRUE(c.ok()) << c.error();
    BuildOptions o;
    o.patches = 80;
    auto m = build_model(*c, o);
    ASSERT_TRUE(m.ok()) << m.error();
    model_ = new Model(std::move(*m));
    ASSERT_TRUE(save_model(*model_, *dir_ / "m.fsm").ok());
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
    delete model_;
  }
  static std::string path(const std::string& name) { return (*dir_ / name).string(); }
  static void write(const std::string& name, const std::string& text) { std::ofstream(*dir_ / name) << text; }
  // The head export (--head-only: the model has a character, whose export character_test.cc
  // checks); sessions, reports and OBJ are the same either way.
  static CliRun sculpt(const std::string& args) {
    return facesculpt("sculpt --model " + path("m.fsm") + " --backend cpu --quiet --head-only " + args, *dir_);
  }
  static tinygltf::Model load_glb(const std::string& name) { return read_glb(path(name)); }
  static std::string fig8() { return std::string(FACESCULPT_SOURCE_DIR) + "/assets/examples/fig8.json"; }

  static fs::path* dir_;
  static Model* model_;
};
fs::path* SculptCliTest::dir_ = nullptr;
Model* SculptCliTest::model_ = nullptr;

TEST_F(SculptCliTest, Fig8WritesGltfAndObjThatReadBackAsTheFace) {
  auto r = sculpt("--script " + fig8() + " --out " + path("f.gltf") + " --report " + path("r.json"));
  ASSERT_EQ(r.status, 0) << r.err;
  ASSERT_EQ(sculpt("--script " + fig8() + " --out " + path("f.obj")).status, 0);
  auto script = nlohmann::json::parse(std::ifstream(fig8()));
  ASSERT_GT(script["ops"].size(), 10u);
  tinygltf::Model g;
  tinygltf::TinyGLTF loader;
  std::string err, warn;
  ASSERT_TRUE(loader.LoadASCIIFromFile(&g, &err, &warn, path("f.gltf"))) << err;
  ASSERT_EQ(g.meshes.size(), 8u);  // and the eyes, teeth and tongue after the bones
  EXPECT_EQ(g.meshes[0].name, "face");
  EXPECT_EQ(g.meshes[1].name, "skull");
  EXPECT_EQ(g.meshes[2].name, "jaw");
  EXPECT_EQ(g.asset.extras.Get("units").Get<std::string>(), "millimetres");
  const auto& prim = g.meshes[0].primitives[0];
  ASSERT_TRUE(prim.attributes.count("NORMAL"));
  const tinygltf::Accessor& a = g.accessors[prim.attributes.at("POSITION")];
  const tinygltf::BufferView& v = g.bufferViews[a.bufferView];
  const float* p = reinterpret_cast<const float*>(g.buffers[v.buffer].data.data() + v.byteOffset + a.byteOffset);
  auto obj = read_obj(path("f.obj"));
  ASSERT_TRUE(obj.ok()) << obj.error();
  ASSERT_EQ(a.count, obj->V.size());
  ASSERT_EQ(a.count, model_->mean_face.size());
  double worst = 0, moved = 0;
  for (size_t i = 0; i < a.count; ++i) {
    const Vec3 x(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
    worst = std::max(worst, (x - obj->V[i]).norm());
    moved = std::max(moved, (x - model_->mean_face[i]).norm());
  }
  EXPECT_LT(worst, 1e-4);  // float32 glTF against the 9-digit OBJ
  EXPECT_GT(moved, 1.0);   // and the script did sculpt
  EXPECT_EQ(obj->F, model_->faces);
  EXPECT_TRUE(fs::exists(path("f_skull.obj")) && fs::exists(path("f_jaw.obj")));
  auto report = nlohmann::json::parse(std::ifstream(path("r.json")));
  ASSERT_EQ(report["ops"].size(), script["ops"].size());
  EXPECT_EQ(report["ops"][1]["op"], "semantic");
  EXPECT_LT(report["ops"][1]["energy_after"].get<double>(), report["ops"][1]["energy_before"].get<double>());
}

// The Khronos validator (tools/gltf_validate.js). tools/setup always installs it, so its absence
// is a broken set-up, and fails the test rather than passing it unchecked.
TEST_F(SculptCliTest, ExportedGltfAndGlbPassTheKhronosValidator) {
  for (const char* name : {"v.gltf", "v.glb"}) {
    ASSERT_EQ(sculpt("--script " + fig8() + " --out " + path(name)).status, 0);
    const std::string cmd = "node " + std::string(FACESCULPT_SOURCE_DIR) + "/tools/gltf_validate.js " + path(name) +
                            " > " + path("validator.txt") + " 2>&1";
    const int st = std::system(cmd.c_str());
    const int rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    if (rc == 2 || rc == 127)
      FAIL() << "the glTF validator is not installed (tools/setup installs it): "
             << testing::slurp_file(path("validator.txt"));
    EXPECT_EQ(rc, 0) << testing::slurp_file(path("validator.txt"));
    EXPECT_NE(testing::slurp_file(path("validator.txt")).find(": 0 errors"), std::string::npos);
  }
}

// The game asset: texture coordinates and a skin material on the face; eyes, teeth and tongue as
// their own meshes; a skin whose jaw joint carries the chin and not the nose; one morph target
// per semantic slider; and the Khronos validator without errors or warnings.
TEST_F(SculptCliTest, GlbIsAGameAssetWithUvsHelpersSkinAndMorphTargets) {
  auto r = sculpt("--script " + fig8() + " --out " + path("game.glb"));
  ASSERT_EQ(r.status, 0) << r.err;
  const tinygltf::Model g = load_glb("game.glb");
  for (const char* n : {"face", "skull", "jaw", "eye_l", "eye_r", "teeth_upper", "teeth_lower", "tongue"})
    EXPECT_TRUE(mesh_named(g, n)) << n;
  EXPECT_EQ(g.meshes.size(), 8u);
  const tinygltf::Mesh& face = *mesh_named(g, "face");
  const tinygltf::Primitive& prim = face.primitives[0];
  ASSERT_TRUE(prim.attributes.count("TEXCOORD_0"));
  EXPECT_EQ(g.accessors[prim.attributes.at("TEXCOORD_0")].count, model_->mean_face.size());
  ASSERT_GE(prim.material, 0);
  const auto& pbr = g.materials[prim.material].pbrMetallicRoughness;
  EXPECT_EQ(g.materials[prim.material].name, "skin");
  EXPECT_EQ(pbr.metallicFactor, 0.0);
  EXPECT_NEAR(pbr.roughnessFactor, 0.5, 1e-9);
  EXPECT_GT(pbr.baseColorFactor[0], pbr.baseColorFactor[2]);  // warm, not grey
  for (const char* n : {"eye_l", "teeth_lower", "tongue"})
    EXPECT_TRUE(mesh_named(g, n)->primitives[0].attributes.count("TEXCOORD_0")) << n;

  ASSERT_EQ(g.skins.size(), 1u);
  const tinygltf::Skin& skin = g.skins[0];
  ASSERT_EQ(skin.joints.size(), 4u);
  const char* joint_names[] = {"head", "jaw", "eye_l", "eye_r"};
  for (int j = 0; j < 4; ++j) EXPECT_EQ(g.nodes[skin.joints[j]].name, joint_names[j]);
  EXPECT_EQ(g.accessors[skin.inverseBindMatrices].count, 4u);
  // The jaw joint sits at the condyles: behind and above the chin, below the eyes.
  const auto& jaw_t = g.nodes[skin.joints[1]].translation;
  ASSERT_EQ(jaw_t.size(), 3u);
  const Vec3 chin = model_->mean_face[model_->landmarks.at("lower_lip")];
  EXPECT_LT(jaw_t[2], chin.z() - 40);
  EXPECT_GT(jaw_t[1], chin.y());
  // Per vertex: the weight on the jaw, the lower lip's high and the nose tip's none.
  const auto joints = elements(g, prim.attributes.at("JOINTS_0"));
  const auto weights = elements(g, prim.attributes.at("WEIGHTS_0"));
  auto jaw_weight = [&](int v) {
    double w = 0;
    for (int k = 0; k < 4; ++k) w += joints[v][k] == 1 ? weights[v][k] : 0;
    return w;
  };
  const double lip = jaw_weight(model_->landmarks.at("lower_lip")), nose = jaw_weight(model_->landmarks.at("nose_tip"));
  std::printf("jaw weight: lower lip %.3f, nose tip %.3f\n", lip, nose);
  EXPECT_GT(lip, 0.5);
  EXPECT_LT(nose, 0.05);
  // The eye joints turn the eyes: each eye mesh whole on its own joint.
  const auto eye_joints = elements(g, mesh_named(g, "eye_l")->primitives[0].attributes.at("JOINTS_0"));
  EXPECT_EQ(eye_joints[0][0], 2.0);

  // One target per slider, then the 53 ARKit expressions by name; the jaw, lower teeth and
  // tongue turn with jawOpen (their own target of that name), the skull and upper teeth stay.
  const size_t S = model_->semantics.size(), E = model_->expressions.size();
  ASSERT_EQ(E, 53u);
  ASSERT_EQ(prim.targets.size(), S + E);
  ASSERT_EQ(face.weights.size(), S + E);
  const auto& names = face.extras.Get("targetNames");
  ASSERT_TRUE(names.IsArray());
  ASSERT_EQ(size_t(names.ArrayLen()), S + E);
  for (size_t k = 0; k < S + E; ++k) {
    EXPECT_EQ(names.Get(int(k)).Get<std::string>(),
              k < S ? model_->semantics[k].name : model_->expressions[k - S].name);
    const tinygltf::Accessor& a = g.accessors[prim.targets[k].at("POSITION")];
    EXPECT_EQ(a.minValues.size(), 3u);
    EXPECT_EQ(a.maxValues.size(), 3u);
  }
  for (const char* n : {"jaw", "teeth_lower", "tongue"}) {
    const tinygltf::Mesh& m = *mesh_named(g, n);
    ASSERT_EQ(m.primitives[0].targets.size(), 1u) << n;
    EXPECT_EQ(m.extras.Get("targetNames").Get(0).Get<std::string>(), "jawOpen") << n;
    double most = 0;
    for (const Vec3& d : vec3s(g, m.primitives[0].targets[0].at("POSITION"))) most = std::max(most, d.norm());
    EXPECT_GT(most, 5.0) << n;
  }
  for (const char* n : {"skull", "teeth_upper", "eye_l"})
    EXPECT_TRUE(mesh_named(g, n)->primitives[0].targets.empty()) << n;

  const Verdict v = validate_gltf(path("game.glb"), path("validator.txt"));
  std::printf("%s", v.said.c_str());
  EXPECT_TRUE(v.clean()) << v.said;
}

// A morph target dialled to 1 is the face the slider gives one unit further: for a slider at a
// value (age, in semantic mode) and for the others from 0, against the same script run with
// that slider op added (OBJ, 9 digits), within 0.5 mm RMS.
TEST_F(SculptCliTest, MorphTargetAtOneGivesTheSlidersUnitStep) {
  const std::string ops = R"({"op": "drag", "landmark": "nose_tip", "by": [0, 0, 3], "inner": 8, "outer": 25},
                              {"op": "mode", "mode": "semantic"}, {"op": "semantic", "feature": "age", "value": 10})";
  write("m.json", R"({"version": 1, "ops": [)" + ops + "]}");
  ASSERT_EQ(sculpt("--script " + path("m.json") + " --out " + path("m.glb")).status, 0);
  const tinygltf::Model g = load_glb("m.glb");
  const tinygltf::Mesh& face = *mesh_named(g, "face");
  const std::vector<Vec3> base = vec3s(g, face.primitives[0].attributes.at("POSITION"));
  for (size_t k = 0; k < model_->semantics.size(); ++k) {
    const std::string feature = model_->semantics[k].name;
    const double value = feature == "age" ? 11 : 1;
    write("step.json", R"({"version": 1, "ops": [)" + ops + R"(, {"op": "semantic", "feature": ")" + feature +
                           R"(", "value": )" + std::to_string(value) + "}]}");
    ASSERT_EQ(sculpt("--script " + path("step.json") + " --out " + path("step.obj")).status, 0);
    auto want = read_obj(path("step.obj"));
    ASSERT_TRUE(want.ok()) << want.error();
    const std::vector<Vec3> delta = vec3s(g, face.primitives[0].targets[k].at("POSITION"));
    ASSERT_EQ(delta.size(), want->V.size());
    double se = 0, moved = 0;
    for (size_t v = 0; v < delta.size(); ++v) {
      se += (base[v] + delta[v] - want->V[v]).squaredNorm();
      moved += delta[v].squaredNorm();
    }
    const double rms = std::sqrt(se / delta.size()), size = std::sqrt(moved / delta.size());
    std::printf("morph %-9s at 1: %.2e mm RMS from the slider's face (the target moves %.3f mm RMS)\n", feature.c_str(),
                rms, size);
    EXPECT_LT(rms, 0.5) << feature;
    EXPECT_GT(size, 1e-4) << feature;  // and the target does move the face
  }
}

// A second importer, independent of tinygltf: assimp (Debian's assimp-utils, tools/setup).
// `assimp info` counts the meshes and bones, its XML dump shows which meshes have texture
// coordinates, and its own glTF export of what it read shows the face's morph targets.
TEST_F(SculptCliTest, AssimpImportsTheGlbWithUvsBonesAndMorphTargets) {
  if (std::system("command -v assimp > /dev/null 2>&1") != 0) {
    std::printf("NOTICE: assimp is not installed (Debian package assimp-utils, tools/setup installs it): skipped\n");
    GTEST_SKIP() << "assimp not installed";
  }
  ASSERT_EQ(sculpt("--script " + fig8() + " --out " + path("a.glb")).status, 0);
  auto run = [&](const std::string& args, const std::string& out) {
    const std::string cmd = "assimp " + args + " > " + path(out) + " 2>&1";
    EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd << ": " << testing::slurp_file(path(out));
    return testing::slurp_file(path(out));
  };
  const std::string info = run("info " + path("a.glb"), "assimp_info.txt");
  auto count = [&](const std::string& text, const std::string& label) {
    const size_t at = text.find(label);
    return at == std::string::npos ? -1 : std::atoi(text.c_str() + at + label.size());
  };
  const int meshes = count(info, "\nMeshes:"), bones = count(info, "\nBones:");
  const int face_vertices = count(info, "(face): [");
  std::printf("assimp info: %d meshes, %d bones, face %d vertices\n", meshes, bones, face_vertices);
  EXPECT_EQ(meshes, 8) << info;
  EXPECT_EQ(bones, 4 * 8) << info;  // the four joints, in each mesh
  EXPECT_EQ(face_vertices, int(model_->mean_face.size())) << info;

  run("dump " + path("a.glb") + " " + path("a.assxml"), "assimp_dump.txt");
  const std::string xml = testing::slurp_file(path("a.assxml"));
  auto occurrences = [&](const std::string& what) {
    int n = 0;
    for (size_t at = xml.find(what); at != std::string::npos; at = xml.find(what, at + 1)) ++n;
    return n;
  };
  const int uv_meshes = occurrences("<TextureCoords"), bone_entries = occurrences("<Bone ");
  std::printf("assimp dump: %d meshes with texture coordinates, %d bone entries\n", uv_meshes, bone_entries);
  EXPECT_EQ(uv_meshes, 6);  // the face and the five helpers (the bones have none)
  EXPECT_EQ(bone_entries, 32);

  run("export " + path("a.glb") + " " + path("a_assimp.gltf"), "assimp_export.txt");
  const auto re = nlohmann::json::parse(std::ifstream(path("a_assimp.gltf")), nullptr, false);
  ASSERT_FALSE(re.is_discarded());
  size_t targets = 0;
  for (const auto& m : re["meshes"])
    if (m["name"] == "face") targets = m["primitives"][0].value("targets", nlohmann::json::array()).size();
  std::printf("assimp export: %zu morph targets on the face\n", targets);
  EXPECT_EQ(targets, model_->semantics.size() + model_->expressions.size());
}

// A third importer: Blender's own (headless, tests/blender_import.py) gets a shape key per slider
// on the face that moves it as the morph target does, an armature of the four joints and their
// vertex groups. Blender is not in tools/setup (about 300 MB) but in tools/test: without it the
// test fails.
TEST_F(SculptCliTest, BlenderImportsShapeKeysAndTheArmature) {
  ASSERT_EQ(std::system("command -v blender > /dev/null 2>&1"), 0)
      << "Blender is not installed (Debian package blender; tools/test installs it)";
  ASSERT_EQ(sculpt("--script " + fig8() + " --out " + path("b.glb")).status, 0);
  const std::string cmd = "cd " + path("") + " && blender -b --factory-startup --python-exit-code 1 --python " +
                          std::string(FACESCULPT_SOURCE_DIR) + "/tests/blender_import.py -- " + path("b.glb") + " > " +
                          path("blender.txt") + " 2>&1";
  const int status = std::system(cmd.c_str());
  const std::string said = testing::slurp_file(path("blender.txt"));  // what went wrong, if anything
  ASSERT_EQ(status, 0) << said;
  const size_t at = said.find("FACESCULPT ");
  ASSERT_NE(at, std::string::npos) << said;
  const auto j = nlohmann::json::parse(said.substr(at + 11, said.find('\n', at) - at - 11));
  const auto& face = j["meshes"]["face"];
  EXPECT_EQ(face["vertices"], model_->mean_face.size());
  EXPECT_EQ(face["uv_layers"], 1);
  EXPECT_EQ(face["vertex_groups"], nlohmann::json({"eye_l", "eye_r", "head", "jaw"}));
  EXPECT_EQ(j["armatures"].size(), 1u);
  for (const auto& [name, bones] : j["armatures"].items())
    EXPECT_EQ(bones, nlohmann::json({"eye_l", "eye_r", "head", "jaw"}));
  const tinygltf::Model g = load_glb("b.glb");
  const tinygltf::Primitive& p = mesh_named(g, "face")->primitives[0];
  ASSERT_EQ(face["shape_keys"].size(), model_->semantics.size() + model_->expressions.size() + 1);  // and the basis
  EXPECT_EQ(face["shape_keys"].back(), model_->expressions.back().name);
  for (size_t k = 0; k < model_->semantics.size(); ++k) {
    const std::string name = model_->semantics[k].name;
    EXPECT_EQ(face["shape_keys"][k + 1], name);
    double most = 0;
    for (const Vec3& d : vec3s(g, p.targets[k].at("POSITION"))) most = std::max(most, d.norm());
    const double blender = face["shape_key_max_move"][name];
    std::printf("blender shape key %-9s moves %.4f (the morph target %.4f)\n", name.c_str(), blender, most);
    EXPECT_NEAR(blender, most, 1e-4 * most + 1e-6) << name;
  }
}

Vec3 centroid_of(const std::vector<Vec3>& V) {
  Vec3 c = Vec3::Zero();
  for (const Vec3& v : V) c += v / double(V.size());
  return c;
}

// At rest the helpers are where the model holds them; opening the mouth (the jaw turned about
// its condyles) carries the lower teeth and the tongue with it, rigidly, and leaves the eyes and
// the upper teeth where they were; the jaw joint stays at the pivot it turned about.
TEST_F(SculptCliTest, HelpersFollowTheSkinAndTheJaw) {
  GaussNewtonSolver solver;
  Editor e(*model_, 1);
  e.set_solver(&solver);
  const ExportedHead rest = exported_head(e);
  ASSERT_EQ(rest.helpers.size(), model_->helpers.size());
  ASSERT_EQ(rest.helpers.size(), 5u);
  for (size_t i = 0; i < rest.helpers.size(); ++i)
    for (size_t v = 0; v < rest.helpers[i].V.size(); ++v)
      ASSERT_LT((rest.helpers[i].V[v] - model_->helpers[i].V[v]).norm(), 1e-6) << rest.helpers[i].name;
  auto r = e.apply(ops::BoneMove{Vec3::Zero(), Vec3(12, 0, 0)});
  ASSERT_TRUE(r.ok()) << r.error();
  const ExportedHead open = exported_head(e);
  EXPECT_LT((open.joint_position[int(Joint::kJaw)] - rest.joint_position[int(Joint::kJaw)]).norm(), 1e-6);
  const Vec3 pivot = rest.joint_position[int(Joint::kJaw)];
  for (size_t i = 0; i < open.helpers.size(); ++i) {
    const PlacedHelper &a = rest.helpers[i], &b = open.helpers[i];
    const double moved = (centroid_of(b.V) - centroid_of(a.V)).norm();
    std::printf("%-12s moved %.2f mm with the mouth opened 12 degrees\n", a.name.c_str(), moved);
    if (a.joint == Joint::kJaw) {
      EXPECT_GT(moved, 3.0) << a.name;
      EXPECT_LT(centroid_of(b.V).y(), centroid_of(a.V).y()) << a.name;  // down, with the chin
      for (size_t v = 0; v < a.V.size(); ++v)                           // a turn about the pivot keeps distances to it
        EXPECT_NEAR((b.V[v] - pivot).norm(), (a.V[v] - pivot).norm(), 1e-6) << a.name;
    } else {
      EXPECT_LT(moved, 1.0) << a.name;
    }
  }
}

// A morph target that moves few vertices is written sparse: indices and values of the moved
// ones only, the rest zero, with bounds over all of them; it reads back as written.
TEST_F(SculptCliTest, TargetsThatMoveFewVerticesAreSparse) {
  GaussNewtonSolver solver;
  Editor e(*model_, 1);
  e.set_solver(&solver);
  ExportedHead h = exported_head(e);
  FaceMorph few{"few", "mm", std::vector<Vec3>(h.face.size(), Vec3::Zero())};
  for (int v : {3, 40, 41, 500}) few.delta[v] = Vec3(v * 0.01, -1, 2);
  FaceMorph all{"all", "mm", std::vector<Vec3>(h.face.size(), Vec3(0, 0, 1))};
  h.morphs = {few, all};
  ASSERT_TRUE(export_head(path("sparse.glb"), h).ok());
  const tinygltf::Model g = load_glb("sparse.glb");
  const tinygltf::Primitive& prim = mesh_named(g, "face")->primitives[0];
  ASSERT_EQ(prim.targets.size(), 2u);
  const tinygltf::Accessor& a = g.accessors[prim.targets[0].at("POSITION")];
  EXPECT_TRUE(a.sparse.isSparse);
  EXPECT_EQ(a.sparse.count, 4);
  ASSERT_GE(a.bufferView, 0);  // on a view of zeros (Godot 3.2 needs one)
  EXPECT_EQ(g.bufferViews[a.bufferView].byteLength, 12 * h.face.size());
  EXPECT_NEAR(a.minValues[1], -1, 1e-6);
  EXPECT_NEAR(a.maxValues[1], 0, 1e-6);
  EXPECT_NEAR(a.maxValues[0], 5.0, 1e-6);
  const std::vector<Vec3> back = vec3s(g, prim.targets[0].at("POSITION"));
  for (size_t v = 0; v < back.size(); ++v) ASSERT_LT((back[v] - few.delta[v]).norm(), 1e-6) << v;
  EXPECT_FALSE(g.accessors[prim.targets[1].at("POSITION")].sparse.isSparse);
  const Verdict v = validate_gltf(path("sparse.glb"), path("validator_sparse.txt"));
  EXPECT_TRUE(v.clean()) << v.said;
}

TEST_F(SculptCliTest, SessionsContinueExactlyAndUndoRedoRoundTrips) {
  write("a.json", R"({"version": 1, "ops": [{"op": "semantic", "feature": "age", "value": 15},
                     {"op": "drag", "landmark": "nose_tip", "by": [0, 0, 4]}]})");
  write("b.json", R"({"version": 1, "ops": [{"op": "undo"}, {"op": "redo"},
                     {"op": "bone_move", "bone": "jaw", "translate": [0, 0, 3]}]})");
  write("ab.json", R"({"version": 1, "ops": [{"op": "semantic", "feature": "age", "value": 15},
                     {"op": "drag", "landmark": "nose_tip", "by": [0, 0, 4]}, {"op": "undo"}, {"op": "redo"},
                     {"op": "bone_move", "bone": "jaw", "translate": [0, 0, 3]}]})");
  ASSERT_EQ(sculpt("--script " + path("a.json") + " --save " + path("s.session")).status, 0);
  auto r = sculpt("--open " + path("s.session") + " --script " + path("b.json") + " --out " + path("s.obj"));
  ASSERT_EQ(r.status, 0) << r.err;
  ASSERT_EQ(sculpt("--script " + path("ab.json") + " --out " + path("ab.obj")).status, 0);
  EXPECT_EQ(testing::slurp_file(path("s.obj")), testing::slurp_file(path("ab.obj")));
}

// Levels of detail: on a model subdivided once, --lods 2 adds the base level as the face's
// MSFT_lod node, made of the base mesh's polygons over the first vertices, with the finest
// level's positions and morph targets there, skinned like it; the validator passes it.
TEST_F(SculptCliTest, LevelsOfDetailAreTheNestedSubdivisionLevels) {
  BuildOptions o;
  o.patches = 40;
  o.subdivide = 1;
  auto c = read_corpus(TEST_CORPUS_DIR);
  ASSERT_TRUE(c.ok()) << c.error();
  auto fine = build_model(*c, o);
  ASSERT_TRUE(fine.ok()) << fine.error();
  ASSERT_TRUE(save_model(*fine, *dir_ / "m1.fsm").ok());
  auto sculpt1 = [&](const std::string& args) {
    return facesculpt("sculpt --model " + path("m1.fsm") + " --backend cpu --quiet --head-only " + args, *dir_);
  };
  auto r = sculpt1("--script " + fig8() + " --lods 2 --out " + path("lod.glb"));
  ASSERT_EQ(r.status, 0) << r.err;
  const Verdict v = validate_gltf(path("lod.glb"), path("lod_validator.txt"));
  EXPECT_TRUE(v.clean()) << v.said;

  const tinygltf::Model g = load_glb("lod.glb");
  const tinygltf::Node* face = nullptr;
  for (const auto& n : g.nodes)
    if (n.name == "face") face = &n;
  ASSERT_NE(face, nullptr);
  ASSERT_TRUE(face->extensions.count("MSFT_lod"));
  const tinygltf::Value& ids = face->extensions.at("MSFT_lod").Get("ids");
  ASSERT_EQ(ids.ArrayLen(), 1u);
  const tinygltf::Node& lod = g.nodes[ids.Get(0).GetNumberAsInt()];
  EXPECT_EQ(lod.name, "face_lod1");
  EXPECT_EQ(lod.skin, 0);
  const tinygltf::Primitive& p0 = g.meshes[face->mesh].primitives[0];
  const tinygltf::Primitive& p1 = g.meshes[lod.mesh].primitives[0];
  const std::vector<Vec3> V0 = vec3s(g, p0.attributes.at("POSITION")), V1 = vec3s(g, p1.attributes.at("POSITION"));
  ASSERT_EQ(V0.size(), fine->mean_face.size());
  ASSERT_EQ(V1.size(), model_->mean_face.size());  // the same corpus unsubdivided
  for (size_t v = 0; v < V1.size(); ++v) ASSERT_EQ(V1[v], V0[v]) << v;
  std::vector<double> want;
  for (const Triangle& t : triangulate(model_->faces)) want.insert(want.end(), {double(t.a), double(t.b), double(t.c)});
  std::vector<double> got;
  for (const auto& e : elements(g, p1.indices)) got.push_back(e[0]);
  EXPECT_EQ(got, want);  // the base mesh's polygons
  for (const char* a : {"NORMAL", "TEXCOORD_0", "JOINTS_0", "WEIGHTS_0"}) EXPECT_TRUE(p1.attributes.count(a)) << a;
  ASSERT_EQ(p1.targets.size(), p0.targets.size());
  ASSERT_EQ(p1.targets.size(), fine->semantics.size() + fine->expressions.size());
  for (size_t k = 0; k < p1.targets.size(); ++k) {
    const std::vector<Vec3> d0 = vec3s(g, p0.targets[k].at("POSITION")), d1 = vec3s(g, p1.targets[k].at("POSITION"));
    for (size_t v = 0; v < d1.size(); ++v) ASSERT_EQ(d1[v], d0[v]) << "target " << k << " vertex " << v;
  }
  std::printf("levels of detail: %zu and %zu vertices, %zu morph targets each\n", V0.size(), V1.size(),
              p1.targets.size());

  r = sculpt1("--lods 3 --out " + path("lod3.glb"));
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("--lods must be between 1 and 2"), std::string::npos) << r.err;
  r = sculpt1("--lods 2 --out " + path("lod.obj"));
  EXPECT_EQ(r.status, 2);
  EXPECT_FALSE(fs::exists(path("lod3.glb")) || fs::exists(path("lod.obj")));
}

// The character code: a GLB from sculpt carries its session (asset.extras.facesculpt) and
// --open continues from it exactly as from the saved session: the same bytes on the same
// backend as the whole script run at once. A seed beyond 32 bits survives the glTF's numbers.
TEST_F(SculptCliTest, TheGlbsCharacterCodeReopensForEditing) {
  const std::string a = R"({"op": "random", "seed": 5000000001, "scale": 0.5},
                           {"op": "drag", "landmark": "nose_tip", "by": [0, 0, 4]})";
  const std::string b = R"({"op": "undo"}, {"op": "bone_move", "bone": "jaw", "translate": [0, 0, 2]})";
  write("c_a.json", R"({"version": 1, "ops": [)" + a + "]}");
  write("c_b.json", R"({"version": 1, "ops": [)" + b + "]}");
  write("c_ab.json", R"({"version": 1, "ops": [)" + a + ", " + b + "]}");
  ASSERT_EQ(
      sculpt("--script " + path("c_a.json") + " --out " + path("c_a.glb") + " --save " + path("c_a.session")).status,
      0);
  const tinygltf::Model g = load_glb("c_a.glb");
  ASSERT_TRUE(g.asset.extras.Has("facesculpt"));
  const tinygltf::Value& code = g.asset.extras.Get("facesculpt");
  EXPECT_EQ(code.Get("format").Get<std::string>(), "facesculpt-character");
  EXPECT_EQ(code.Get("version").GetNumberAsInt(), 1);
  EXPECT_EQ(code.Get("session").Get("ops").ArrayLen(), 2u);
  EXPECT_EQ(int(code.Get("sliders").Keys().size()), int(model_->semantics.size()));

  for (const std::string& from : {"c_a.glb", "c_a.session"}) {
    auto r = sculpt("--open " + path(from) + " --script " + path("c_b.json") + " --out " + path("c_" + from + ".obj"));
    ASSERT_EQ(r.status, 0) << r.err;
  }
  ASSERT_EQ(sculpt("--script " + path("c_ab.json") + " --out " + path("c_ab.obj")).status, 0);
  const std::string whole = testing::slurp_file(path("c_ab.obj"));
  EXPECT_EQ(testing::slurp_file(path("c_c_a.glb.obj")), whole);
  EXPECT_EQ(testing::slurp_file(path("c_c_a.session.obj")), whole);

  // Reopened, saved again: the same session, its face hash included (bit for bit).
  ASSERT_EQ(sculpt("--open " + path("c_a.glb") + " --save " + path("c_again.session")).status, 0);
  EXPECT_EQ(testing::slurp_file(path("c_again.session")), testing::slurp_file(path("c_a.session")));

  // A GLB that is not one of ours, cut short, or of another model: one line, nothing written.
  const std::string glb = testing::slurp_file(path("c_a.glb"));
  std::string other = glb;
  const size_t at = other.find(model_identity(path("m.fsm")));
  ASSERT_NE(at, std::string::npos);
  other.replace(at, 16, "0123456789abcdef");
  const std::vector<std::pair<std::string, std::string>> bad = {{glb.substr(0, glb.size() / 2), "the GLB header says"},
                                                                {glb.substr(0, 14), "shorter than its headers"},
                                                                {other, "was made with another model"}};
  for (const auto& [bytes, message] : bad) {
    std::ofstream(path("c_bad.glb"), std::ios::binary) << bytes;
    auto r = sculpt("--open " + path("c_bad.glb") + " --out " + path("c_bad.obj"));
    EXPECT_NE(r.status, 0) << message;
    EXPECT_NE(r.err.find(message), std::string::npos) << "wanted '" << message << "' in: " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(fs::exists(path("c_bad.obj")));
  }
  write("c_plain.gltf", R"({"asset": {"version": "2.0"}})");
  auto r = sculpt("--open " + path("c_plain.gltf"));
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.err.find("without a facesculpt character code"), std::string::npos) << r.err;
}

TEST_F(SculptCliTest, BadInputNamesTheOpAndWritesNothing) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"{\"version\": 1, \"ops\": [", "not JSON"},
      {R"({"version": 1, "ops": [{"op": "bake"}, {"op": "twist"}]})", "op 1: unknown op 'twist'"},
      {R"({"version": 1, "ops": [{"op": "drag", "landmark": "nose_tip", "by": [0, 0, 1], "speed": 2}]})",
       "op 0 (drag): unknown field 'speed'"},
      {R"({"version": 1, "ops": [{"op": "drag", "landmark": "third_eye", "by": [0, 0, 1]}]})",
       "unknown landmark 'third_eye'"},
      {R"({"version": 1, "ops": [{"op": "drag", "vertex": 99999999, "to": [0, 0, 1]}]})",
       "vertex 99999999 out of range"},
      {R"({"version": 1, "ops": [{"op": "semantic", "feature": "age", "value": "NaN"}]})",
       "\"value\" must be a finite number"},
      {R"({"version": 1, "ops": [{"op": "bone", "bone": "jaw", "pc": 99, "value": 1}]})",
       "op 0 (bone): pc 99 out of range"},
      // Finite but absurd: refused against the model, not "solved" with the face unchanged.
      {R"({"version": 1, "ops": [{"op": "drag", "vertex": 0, "to": [1e308, 1e308, 1e308]}]})",
       "op 0 (drag): the target is"},
      {R"({"version": 1, "ops": [{"op": "semantic", "feature": "age", "value": 1e9}]})",
       "op 0 (semantic): \"value\" out of range"},
      {R"({"version": 1, "ops": [{"op": "bone", "bone": "skull", "pc": 0, "value": 40}]})",
       "op 0 (bone): \"value\" (standard deviations) out of range"},
      {R"({"version": 2, "ops": []})", "needs {\"version\": 1"}};
  for (const auto& [text, message] : cases) {
    write("bad.json", text);
    auto r = sculpt("--script " + path("bad.json") + " --out " + path("bad.glb") + " --save " + path("bad.session"));
    EXPECT_NE(r.status, 0) << text;
    EXPECT_NE(r.err.find(message), std::string::npos) << "wanted '" << message << "' in: " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(fs::exists(path("bad.glb")) || fs::exists(path("bad.session"))) << text;
  }
  // A session from another model.
  write("other.session", R"({"format": "facesculpt-session", "version": 1, "model": "0000000000000000", "ops": []})");
  auto r = sculpt("--open " + path("other.session") + " --out " + path("bad.obj"));
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.err.find("was made with another model"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("bad.obj")));
}

}  // namespace
}  // namespace facesculpt

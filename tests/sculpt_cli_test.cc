// facesculpt sculpt as a user runs it: the Fig. 8 script, glTF and OBJ that read back as the
// face, sessions that continue exactly, and bad input that writes nothing.
#include <gtest/gtest.h>

#include <tiny_gltf.h>

#include <nlohmann/json.hpp>

#include "cli_run.h"
#include "model/corpus_reader.h"
#include "model/model_builder.h"
#include "model/model_io.h"
#include "obj_io.h"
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
  static CliRun sculpt(const std::string& args) {
    return facesculpt("sculpt --model " + path("m.fsm") + " --backend cpu --quiet " + args, *dir_);
  }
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
  ASSERT_EQ(g.meshes.size(), 3u);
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
      FAIL() << "the glTF validator is not installed (tools/setup installs it): " << testing::slurp_file(path("validator.txt"));
    EXPECT_EQ(rc, 0) << testing::slurp_file(path("validator.txt"));
    EXPECT_NE(testing::slurp_file(path("validator.txt")).find(": 0 errors"), std::string::npos);
  }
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

TEST_F(SculptCliTest, BadInputNamesTheOpAndWritesNothing) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"{\"version\": 1, \"ops\": [", "not JSON"},
      {R"({"version": 1, "ops": [{"op": "bake"}, {"op": "twist"}]})", "op 1: unknown op 'twist'"},
      {R"({"version": 1, "ops": [{"op": "drag", "landmark": "nose_tip", "by": [0, 0, 1], "speed": 2}]})",
       "op 0 (drag): unknown field 'speed'"},
      {R"({"version": 1, "ops": [{"op": "drag", "landmark": "third_eye", "by": [0, 0, 1]}]})", "unknown landmark 'third_eye'"},
      {R"({"version": 1, "ops": [{"op": "drag", "vertex": 99999999, "to": [0, 0, 1]}]})", "vertex 99999999 out of range"},
      {R"({"version": 1, "ops": [{"op": "semantic", "feature": "age", "value": "NaN"}]})", "\"value\" must be a finite number"},
      {R"({"version": 1, "ops": [{"op": "bone", "bone": "jaw", "pc": 99, "value": 1}]})", "op 0 (bone): pc 99 out of range"},
      // Finite but absurd: refused against the model, not "solved" with the face unchanged.
      {R"({"version": 1, "ops": [{"op": "drag", "vertex": 0, "to": [1e308, 1e308, 1e308]}]})",
       "op 0 (drag): the target is"},
      {R"({"version": 1, "ops": [{"op": "semantic", "feature": "age", "value": 1e9}]})", "op 0 (semantic): \"value\" out of range"},
      {R"({"version": 1, "ops": [{"op": "bone", "bone": "skull", "pc": 0, "value": 40}]})", "op 0 (bone): \"value\" (standard deviations) out of range"},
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

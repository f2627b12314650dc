// The exported character as two other tools import it (tools/import-check): Blender's glTF
// importer and Godot 3's, headless. Sculpts the Fig. 8 workflow on the test model into a GLB,
// runs both importers on it and holds what they made to what the GLB says: an armature and a
// skeleton of the skin's joints, every morph target a shape key / blend shape, UVs on the body,
// every skinned mesh bound to its skeleton, image textures where the GLB has them; and, where the
// GLB has the parts, that posing the arm moves the hand and that jawOpen moves the mesh. Parts
// the GLB lacks (today's head has no arm) are reported and not asserted.
//
// Fails, not skips, without blender or godot3 (Debian packages; tools/test installs them). The
// outputs stay in IMPORT_CHECK_OUT (build/tests/import-check): blender.json, godot.json,
// render.png, timings.json and the logs. FACESCULPT_IMPORT_CHECK_GLB=FILE.glb checks that file
// instead of the one sculpted here.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "cli_run.h"
#include "test_data.h"

namespace facesculpt {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// The JSON chunk of a GLB (the first chunk, type "JSON"), parsed; discarded on a malformed file.
json glb_json(const fs::path& path) {
  const std::string bytes = testing::slurp_file(path);
  auto u32 = [&](size_t at) {
    uint32_t v = 0;
    std::memcpy(&v, bytes.data() + at, 4);
    return v;
  };
  if (bytes.size() < 20 || bytes.compare(0, 4, "glTF") != 0 || u32(8) != bytes.size() || u32(16) != 0x4E4F534Au)
    return json(json::value_t::discarded);
  const uint32_t length = u32(12);
  if (20 + size_t(length) > bytes.size()) return json(json::value_t::discarded);
  return json::parse(bytes.substr(20, length), nullptr, false);
}

// Millimetres per unit of the GLB's positions: asset.extras.units when it says, else glTF's metre.
double mm_per_unit(const json& g) {
  const std::string u = g["asset"].value("extras", json::object()).value("units", std::string("metres"));
  if (u == "millimetres" || u == "millimeters" || u == "mm") return 1;
  if (u == "centimetres" || u == "centimeters" || u == "cm") return 10;
  if (u == "decimetres" || u == "decimeters" || u == "dm") return 100;
  return 1000;
}

// The meshes the default scene instances (the ones an importer makes objects of; nodes outside
// the scene, such as MSFT_lod's coarser levels, are not imported), and the skin of each.
std::map<int, int> scene_meshes(const json& g) {
  std::map<int, int> out;  // mesh -> skin (-1: none)
  const json& scene = g["scenes"][g.value("scene", 0)];
  std::vector<int> stack = scene["nodes"].get<std::vector<int>>();
  while (!stack.empty()) {
    const json& n = g["nodes"][stack.back()];
    stack.pop_back();
    if (n.contains("mesh")) out[n["mesh"].get<int>()] = n.value("skin", -1);
    for (int c : n.value("children", std::vector<int>{})) stack.push_back(c);
  }
  return out;
}

class ImportCheckTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testing::fresh_temp_dir("import-check"); }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(ImportCheckTest, BlenderAndGodotImportTheCharacter) {
  for (const char* tool : {"blender", "godot3"})
    ASSERT_EQ(std::system((std::string("command -v ") + tool + " > /dev/null 2>&1").c_str()), 0)
        << tool << " is not installed (Debian packages blender godot3; tools/test installs them)";
  fs::path glb = dir_ / "character.glb";
  if (const char* given = std::getenv("FACESCULPT_IMPORT_CHECK_GLB"); given && *given) {
    glb = given;
    std::printf("checking %s (FACESCULPT_IMPORT_CHECK_GLB)\n", given);
  } else {
    const std::string fig8 = std::string(FACESCULPT_SOURCE_DIR) + "/assets/examples/fig8.json";
    CliRun r = facesculpt("sculpt --model " + std::string(TEST_MODEL) + " --backend cpu --quiet --script " + fig8 +
                              " --out " + glb.string(),
                          dir_);
    ASSERT_EQ(r.status, 0) << r.err;
  }

  const fs::path out = IMPORT_CHECK_OUT;
  const std::string cmd = std::string(FACESCULPT_SOURCE_DIR) + "/tools/import-check " + glb.string() + " " +
                          out.string() + " > " + (dir_ / "import-check.txt").string() + " 2>&1";
  const int status = std::system(cmd.c_str());
  const std::string said = testing::slurp_file(dir_ / "import-check.txt");
  std::printf("%s", said.c_str());
  std::fflush(stdout);
  ASSERT_EQ(status, 0) << said;

  const json g = glb_json(glb);
  ASSERT_FALSE(g.is_discarded()) << glb << " is not a GLB";
  const json b = json::parse(testing::slurp_file(out / "blender.json"), nullptr, false);
  const json d = json::parse(testing::slurp_file(out / "godot.json"), nullptr, false);
  ASSERT_FALSE(b.is_discarded()) << "blender.json";
  ASSERT_FALSE(d.is_discarded()) << "godot.json";
  const double mm = mm_per_unit(g);
  const std::map<int, int> meshes = scene_meshes(g);

  // The skeleton: every joint of the skins a bone, in Blender's armatures and Godot's skeletons.
  std::set<int> joints;
  std::set<std::string> joint_names;
  for (const json& s : g.value("skins", json::array()))
    for (int j : s["joints"].get<std::vector<int>>()) {
      joints.insert(j);
      joint_names.insert(g["nodes"][j].value("name", ""));
    }
  size_t blender_bones = 0, godot_bones = 0;
  std::set<std::string> blender_names;
  for (const auto& [name, a] : b["armatures"].items()) {
    blender_bones += a["bone_count"].get<size_t>();
    for (const auto& n : a["bones"]) blender_names.insert(n);
  }
  std::set<std::string> godot_names;  // (Godot 3.2 renames them: upperarm01.L is upperarm_1_l)
  for (const json& s : d["skeletons"]) {
    godot_bones += s["bone_count"].get<size_t>();
    for (const auto& n : s["bones"]) godot_names.insert(n);
  }
  std::printf(
      "skeleton: %zu joints in %zu skin(s); Blender %zu bones in %zu armature(s), Godot %zu bones in %zu skeleton(s)\n",
      joints.size(), g.value("skins", json::array()).size(), blender_bones, b["armatures"].size(), godot_bones,
      d["skeletons"].size());
  // The suite's model has a character (sculpt exports it whole by default): MakeHuman's skeleton.
  if (!std::getenv("FACESCULPT_IMPORT_CHECK_GLB")) EXPECT_EQ(joints.size(), 163u);
  EXPECT_EQ(blender_bones, joints.size());
  EXPECT_EQ(godot_bones, joints.size());
  EXPECT_EQ(godot_names.size(), godot_bones) << "Godot's renaming made two bones one name";
  for (const std::string& n : joint_names)
    EXPECT_TRUE(blender_names.count(n)) << "joint " << n << " not a bone in Blender";

  // Per mesh of the scene: Blender's object(s) of it and Godot's MeshInstance(s) of it.
  auto target_names = [&](int m) {
    return g["meshes"][m].value("extras", json::object()).value("targetNames", std::vector<std::string>{});
  };
  // The body: the mesh named "body", else (a head only) the one with the most morph targets.
  std::string body;
  size_t most_targets = 0;
  for (const auto& [m, skin] : meshes) {
    const std::string name = g["meshes"][m].value("name", "");
    if (name == "body") {
      body = name;
      break;
    }
    if (body.empty() || target_names(m).size() > most_targets) body = name, most_targets = target_names(m).size();
  }
  for (const auto& [m, skin] : meshes) {
    const json& mesh = g["meshes"][m];
    const std::string name = mesh.value("name", "");
    const auto targets = target_names(m);
    std::vector<json> in_blender, in_godot;
    for (const auto& [o, x] : b["meshes"].items())
      if (x["mesh"] == name) in_blender.push_back(x);
    for (const json& x : d["meshes"])
      if (x["mesh"] == name) in_godot.push_back(x);
    ASSERT_FALSE(in_blender.empty()) << "mesh " << name << " has no Blender object";
    ASSERT_FALSE(in_godot.empty()) << "mesh " << name << " has no Godot MeshInstance";
    const json& bm = in_blender[0];
    size_t godot_shapes = 0;
    for (const json& x : in_godot) godot_shapes = std::max(godot_shapes, x["blend_shapes"].size());
    std::printf(
        "%-12s Blender: %6d vertices, %2zu shape keys, %d UV layer(s), %2d vertex groups, armature %s; "
        "Godot: %2zu blend shapes, skin %s\n",
        name.c_str(), bm["vertices"].get<int>(), bm["shape_keys"].size(), bm["uv_layers"].get<int>(),
        bm["vertex_groups"].get<int>(), bm["armature"].is_null() ? "none" : bm["armature"].get<std::string>().c_str(),
        godot_shapes, in_godot[0]["skin"].get<bool>() ? "bound" : "none");
    const json& prims = mesh["primitives"];
    if (prims.size() == 1)  // (primitives that share attributes would merge)
      EXPECT_EQ(bm["vertices"], g["accessors"][prims[0]["attributes"]["POSITION"].get<int>()]["count"]) << name;
    bool uvs = true;
    for (const json& p : prims) uvs = uvs && p["attributes"].contains("TEXCOORD_0");
    if (uvs) EXPECT_GE(bm["uv_layers"].get<int>(), 1) << name;
    for (const std::string& t : targets) {
      for (const json& x : in_blender) {
        const auto keys = x["shape_keys"].get<std::vector<std::string>>();
        EXPECT_NE(std::find(keys.begin(), keys.end(), t), keys.end())
            << name << ": morph target " << t << " no shape key in Blender";
      }
      for (const json& x : in_godot) {
        const auto shapes = x["blend_shapes"].get<std::vector<std::string>>();
        EXPECT_NE(std::find(shapes.begin(), shapes.end(), t), shapes.end())
            << name << ": morph target " << t << " no blend shape in Godot";
      }
    }
    if (skin >= 0) {
      const size_t skin_joints = g["skins"][skin]["joints"].size();
      for (const json& x : in_blender)
        EXPECT_FALSE(x["armature"].is_null()) << name << ": skinned, but no armature in Blender";
      for (const json& x : in_godot) {
        EXPECT_TRUE(x["skin"].get<bool>()) << name << ": skinned, but no Skin in Godot";
        EXPECT_FALSE(x["skeleton"].is_null()) << name << ": skinned, but no Skeleton in Godot";
        EXPECT_EQ(x["skin_binds"].get<size_t>(), skin_joints) << name;
      }
    }
  }
  ASSERT_FALSE(body.empty()) << "no mesh in the scene";
  std::printf("body mesh: %s\n", body.c_str());
  for (const auto& [o, x] : b["meshes"].items())
    if (x["mesh"] == body)
      EXPECT_GE(x["uv_layers"].get<int>(), 1) << "the body mesh " << body << " has no UVs in Blender";

  // Image textures: each image a material of the GLB samples is an image texture in Blender.
  std::set<int> used_images;
  for (const json& m : g.value("materials", json::array())) {
    const json pbr = m.value("pbrMetallicRoughness", json::object());
    for (const auto& [slot, v] : pbr.items())
      if (v.is_object() && v.contains("index"))
        used_images.insert(g["textures"][v["index"].get<int>()].value("source", -1));
  }
  used_images.erase(-1);
  std::set<std::string> blender_images;
  for (const auto& [o, x] : b["meshes"].items())
    for (const json& m : x["image_materials"])
      for (const json& i : m["images"]) {
        blender_images.insert(i["name"]);
        EXPECT_GT(i["size"][0].get<int>() * i["size"][1].get<int>(), 0) << "image " << i["name"] << " empty in Blender";
      }
  std::printf("images: %zu sampled by the GLB's materials, %zu image textures in Blender\n", used_images.size(),
              blender_images.size());
  EXPECT_GE(blender_images.size(), used_images.size());

  // Posing: where the rig has the arm, turning it 45 degrees at the shoulder carries the hand.
  if (joint_names.count("upperarm01.L")) {
    ASSERT_FALSE(b["pose"].is_null()) << "upperarm01.L is a joint, but Blender has no such bone";
    ASSERT_FALSE(b["pose"]["hand_max_move"].is_null()) << "no vertex weighted most to hand.L / wrist.L in Blender";
    const double hand = b["pose"]["hand_max_move"].get<double>() * mm;
    std::printf("pose: upperarm01.L turned 45 degrees moves the hand %.1f mm\n", hand);
    EXPECT_GT(hand, 100.0);  // a forearm's length turned 45 degrees: about 250 mm
  } else {
    EXPECT_TRUE(std::getenv("FACESCULPT_IMPORT_CHECK_GLB")) << "the character has no upperarm01.L";
    std::printf("pose: no upperarm01.L in the GLB (a head only): not checked\n");
  }
  // The jaw: where a mesh has jawOpen, setting it to 1 moves something.
  bool jaw = false;
  for (const auto& [m, skin] : meshes) {
    const auto t = target_names(m);
    jaw = jaw || std::find(t.begin(), t.end(), "jawOpen") != t.end();
  }
  if (jaw) {
    ASSERT_FALSE(b["jaw_open"].is_null()) << "jawOpen is a morph target, but no shape key of it in Blender";
    const double moved = b["jaw_open"]["max_move"].get<double>() * mm;
    std::printf("jawOpen at 1 moves a vertex %.1f mm\n", moved);
    EXPECT_GT(moved, 10.0);  // the chin drops about 40 mm
  } else {
    EXPECT_TRUE(std::getenv("FACESCULPT_IMPORT_CHECK_GLB")) << "the character has no jawOpen";
    std::printf("jawOpen: no such morph target in the GLB: not checked\n");
  }

  // The render: a PNG that Cycles wrote.
  const std::string png = testing::slurp_file(out / "render.png");
  EXPECT_GT(png.size(), 1000u);
  EXPECT_EQ(png.compare(0, 8, "\x89PNG\r\n\x1a\n"), 0);
  std::printf("render: %s (%zu bytes); timings %s", (out / "render.png").c_str(), png.size(),
              testing::slurp_file(out / "timings.json").c_str());
}

}  // namespace
}  // namespace facesculpt

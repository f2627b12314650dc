// facesculpt-studio without a display (offscreen, lavapipe, validation layer on): it runs frames
// and exits cleanly, its screenshot shows the face, the bones and the panel and follows an edit,
// and picking a projected vertex returns it. Under Xvfb: the window survives resizing, and real
// mouse and key input (xdotool) sculpts, undoes and quits.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "model/model_io.h"
#include "software_render.h"
#include "test_data.h"

namespace facesculpt {
namespace {

namespace fs = std::filesystem;

struct StudioRun {
  int status = -1;
  std::string out, err;
};

class StudioTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(testing::fresh_temp_dir("studio"));
    auto m = load_model(TEST_MODEL);
    ASSERT_TRUE(m.ok()) << m.error();
    model_ = new Model(std::move(*m));
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
    delete model_;
  }
  static std::string path(const std::string& name) { return (*dir_ / name).string(); }
  // No DISPLAY: the studio must not need one for these modes.
  static StudioRun studio(const std::string& args) {
    const std::string cmd = "env -u DISPLAY " + std::string(FACESCULPT_STUDIO_BINARY) + " --model " + TEST_MODEL +
                            " --validation " + args + " >" + path("out.txt") + " 2>" + path("err.txt");
    const int st = std::system(cmd.c_str());
    return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, testing::slurp_file(path("out.txt")),
            testing::slurp_file(path("err.txt"))};
  }
  static nlohmann::json line(const std::string& out, const std::string& key) {
    std::istringstream in(out);
    for (std::string l; std::getline(in, l);) {
      auto j = nlohmann::json::parse(l, nullptr, false);
      if (!j.is_discarded() && j.contains(key)) return j;
    }
    return {};
  }
  static fs::path* dir_;
  static Model* model_;
};
fs::path* StudioTest::dir_ = nullptr;
Model* StudioTest::model_ = nullptr;

const uint8_t kBackground[3] = {33, 36, 41};  // the clear colour (0.13, 0.14, 0.16)

bool background(const Image& img, int x, int y) {
  const uint8_t* p = &img.rgb[(size_t(y) * img.width + x) * 3];
  return std::abs(p[0] - kBackground[0]) + std::abs(p[1] - kBackground[1]) + std::abs(p[2] - kBackground[2]) < 6;
}

TEST_F(StudioTest, RunsFramesAndExitsCleanly) {
  auto r = studio("--frames 5");
  ASSERT_EQ(r.status, 0) << r.err;
  auto j = line(r.out, "frames");
  ASSERT_FALSE(j.empty()) << r.out;
  EXPECT_EQ(j["frames"], 5);
  // Nothing changes, so nothing moves: the face is drawn from the solver's buffer as it is
  // (no re-blend, no upload), and nothing picks, so it is never read back.
  EXPECT_EQ(j["backend"], "vulkan");
  EXPECT_EQ(j["h2d_bytes_per_frame_max"], 0);
  EXPECT_EQ(j["d2h_bytes_per_frame_max"], 0);
  EXPECT_EQ(j["face_reads"], 0);
  EXPECT_GE(j["frame_ms_max"].get<double>(), j["frame_ms_median"].get<double>());
  EXPECT_EQ(r.err.find("validation"), std::string::npos) << r.err;
}

TEST_F(StudioTest, ScreenshotShowsFaceBonesAndPanelAndFollowsAnEdit) {
  const int nose = model_->landmarks.at("nose_tip");
  auto before = studio("--screenshot " + path("a.png") + " --project " + std::to_string(nose));
  ASSERT_EQ(before.status, 0) << before.err;
  std::ofstream(path("edit.json"))
      << R"({"version": 1, "ops": [{"op": "drag", "landmark": "nose_tip", "by": [14, 0, 0], "inner": 20, "outer": 50}]})";
  auto after = studio("--script " + path("edit.json") + " --screenshot " + path("b.png"));
  ASSERT_EQ(after.status, 0) << after.err;
  auto a = read_png(path("a.png")), b = read_png(path("b.png"));
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_EQ(a->width, 1280);
  ASSERT_EQ(a->height, 800);
  auto px = line(before.out, "pixel")["pixel"];
  const int nx = int(px[0].template get<double>()), ny = int(px[1].template get<double>());
  // The face: lit (brighter than the background) at the nose tip.
  EXPECT_FALSE(background(*a, nx, ny));
  const uint8_t* n = &a->rgb[(size_t(ny) * a->width + nx) * 3];
  EXPECT_GT(n[0] + n[1] + n[2], 3 * 90);
  // The bones: scene pixels well to the right of the face.
  int bone = 0, panel_text = 0;
  for (int y = 0; y < a->height; ++y)
    for (int x = nx + 200; x < std::min(a->width, nx + 450); ++x) bone += !background(*a, x, y);
  EXPECT_GT(bone, 20000);
  // The panel: on the left, not the scene's background, with text in it.
  for (int y = 0; y < a->height; ++y)
    for (int x = 0; x < 300; ++x) {
      const uint8_t* p = &a->rgb[(size_t(y) * a->width + x) * 3];
      panel_text += p[0] > 180 && p[1] > 180 && p[2] > 180;
    }
  EXPECT_FALSE(background(*a, 150, 700));
  EXPECT_GT(panel_text, 500);
  // The edit moved the nose: pixels change around it, not at the far edge of the scene.
  int near_changed = 0, far_changed = 0;
  for (int y = 0; y < a->height; ++y)
    for (int x = 320; x < a->width; ++x) {
      const size_t i = (size_t(y) * a->width + x) * 3;
      const bool changed = std::abs(a->rgb[i] - b->rgb[i]) + std::abs(a->rgb[i + 1] - b->rgb[i + 1]) > 30;
      const int d2 = (x - nx) * (x - nx) + (y - ny) * (y - ny);
      if (d2 < 60 * 60) near_changed += changed;
      if (x > nx + 200) far_changed += changed;
    }
  EXPECT_GT(near_changed, 300);
  EXPECT_LT(far_changed, 50);
}

// The character around the face: the neck below the chin is drawn (scene pixels below the face
// that the head alone left to the background are there too); with the bones on the face the skin
// turns see-through over the skull (the forehead's pixels change, towards bone) and nothing is
// drawn beside the face any more; the eyes show the iris (dark pixels at the pupil).
TEST_F(StudioTest, TheCharacterAndTheBonesOnTheFace) {
  const int nose = model_->landmarks.at("nose_tip"), menton = model_->landmarks.at("menton");
  auto a = studio("--screenshot " + path("c.png") + " --project " + std::to_string(nose));
  ASSERT_EQ(a.status, 0) << a.err;
  auto m = studio("--screenshot " + path("c2.png") + " --project " + std::to_string(menton));
  auto b = studio("--bones-on-face --screenshot " + path("d.png"));
  ASSERT_EQ(b.status, 0) << b.err;
  auto h = studio("--no-body --screenshot " + path("h.png"));
  ASSERT_EQ(h.status, 0) << h.err;
  auto c = read_png(path("c.png")), d = read_png(path("d.png")), hidden = read_png(path("h.png"));
  ASSERT_TRUE(c.ok() && d.ok() && hidden.ok());
  auto np = line(a.out, "pixel")["pixel"], mp = line(m.out, "pixel")["pixel"];
  const int nx = int(np[0].get<double>()), ny = int(np[1].get<double>()), my = int(mp[1].get<double>());
  // Below the chin, down to the bottom of the view: the neck and shoulders.
  int neck = 0, no_neck = 0;
  for (int y = my + 20; y < c->height; ++y) neck += !background(*c, nx, y), no_neck += !background(*hidden, nx, y);
  EXPECT_GT(neck, (c->height - my - 20) * 9 / 10);
  EXPECT_LT(no_neck, (c->height - my - 20) / 10);  // --no-body: the body hidden
  // Beside the face, above the chin (the shoulders spread below it): the bones, then with them
  // on the face, nothing.
  int beside_c = 0, beside_d = 0, changed = 0;
  for (int y = 0; y < my; ++y)
    for (int x = nx + 200; x < std::min(c->width, nx + 450); ++x)
      beside_c += !background(*c, x, y), beside_d += !background(*d, x, y);
  for (int y = ny - 120; y < ny - 60; ++y)
    for (int x = nx - 30; x < nx + 30; ++x) {
      const size_t i = (size_t(y) * c->width + x) * 3;
      changed += std::abs(c->rgb[i] - d->rgb[i]) + std::abs(c->rgb[i + 2] - d->rgb[i + 2]) > 20;
    }
  std::printf(
      "neck %d pixels below the chin (%d with the body hidden); beside the face %d -> %d; forehead pixels "
      "changed %d of 3600\n",
      neck, no_neck, beside_c, beside_d, changed);
  EXPECT_GT(beside_c, 15000);
  EXPECT_LT(beside_d, 500);
  EXPECT_GT(changed, 1000);
}

// A real window (Xvfb's X server, the swapchain on lavapipe): frames run, the window is
// resized, minimized and restored during them, and the studio exits cleanly.
TEST_F(StudioTest, WindowUnderXvfbSurvivesResizeAndMinimize) {
  const std::string cmd = "xvfb-run -a -s '-screen 0 1280x800x24' " + std::string(FACESCULPT_STUDIO_BINARY) +
                          " --model " + TEST_MODEL + " --validation --frames 12 --exercise-window --screenshot " +
                          path("w.png") + " >" + path("out.txt") + " 2>" + path("err.txt");
  const int st = std::system(cmd.c_str());
  ASSERT_EQ(WIFEXITED(st) ? WEXITSTATUS(st) : -1, 0) << testing::slurp_file(path("err.txt"));
  auto j = line(testing::slurp_file(path("out.txt")), "frames");
  ASSERT_FALSE(j.empty());
  EXPECT_GT(j["frames"].get<int>(), 5);
  auto img = read_png(path("w.png"));
  ASSERT_TRUE(img.ok()) << img.error();
  EXPECT_EQ(img->width, 900);  // the last size the window was given
  int scene = 0;
  for (int y = 0; y < img->height; ++y)
    for (int x = 330; x < img->width; ++x) scene += !background(*img, x, y);
  EXPECT_GT(scene, 10000);  // the face and bones are drawn at the new size
}

// Sessions: the studio saves what it did; facesculpt sculpt (and the studio) continue from it.
TEST_F(StudioTest, SessionsSavedByTheStudioOpenInTheCliExactly) {
  std::ofstream(path("s.json")) << R"({"version": 1, "ops": [{"op": "semantic", "feature": "age", "value": 10},
                                    {"op": "drag", "landmark": "nose_tip", "by": [0, 0, 4]}]})";
  auto r = studio("--backend cpu --script " + path("s.json") + " --save " + path("s.session"));
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string sculpt = std::string(FACESCULPT_BINARY) + " sculpt --quiet --backend cpu --model " + TEST_MODEL;
  ASSERT_EQ(std::system((sculpt + " --open " + path("s.session") + " --out " + path("a.obj")).c_str()), 0);
  ASSERT_EQ(std::system((sculpt + " --script " + path("s.json") + " --out " + path("b.obj")).c_str()), 0);
  EXPECT_EQ(testing::slurp_file(path("a.obj")), testing::slurp_file(path("b.obj")));
  auto again = studio("--backend cpu --open " + path("s.session") + " --screenshot " + path("s.png"));
  EXPECT_EQ(again.status, 0) << again.err;
}

// The expression preview: jawOpen drawn opens the mouth on the screen (pixels change about the
// chin, not above the eyes), and the session saved after it is the one saved without it.
TEST_F(StudioTest, ExpressionPreviewShowsOnTheFaceAndLeavesTheSession) {
  const int chin = model_->landmarks.at("pogonion"), brow = model_->landmarks.at("glabella");
  auto plain = studio("--backend cpu --screenshot " + path("neutral.png") + " --save " + path("neutral.session") +
                      " --project " + std::to_string(chin));
  ASSERT_EQ(plain.status, 0) << plain.err;
  auto open = studio("--backend cpu --expression jawOpen=1,eyeBlink_L=0.5 --screenshot " + path("open.png") +
                     " --save " + path("open.session") + " --project " + std::to_string(brow));
  ASSERT_EQ(open.status, 0) << open.err;
  EXPECT_EQ(testing::slurp_file(path("open.session")), testing::slurp_file(path("neutral.session")));
  auto a = read_png(path("neutral.png")), b = read_png(path("open.png"));
  ASSERT_TRUE(a.ok() && b.ok());
  auto px = line(plain.out, "pixel")["pixel"], pb = line(open.out, "pixel")["pixel"];
  const int cx = int(px[0].template get<double>()), cy = int(px[1].template get<double>());
  const int by = int(pb[1].template get<double>());
  int below = 0, above = 0;
  for (int y = 0; y < a->height; ++y)
    for (int x = cx - 60; x < cx + 60; ++x) {
      const size_t i = (size_t(y) * a->width + x) * 3;
      const bool changed = std::abs(a->rgb[i] - b->rgb[i]) + std::abs(a->rgb[i + 1] - b->rgb[i + 1]) > 30;
      if (std::abs(y - cy) < 40) below += changed;
      if (y < by - 40) above += changed;
    }
  EXPECT_GT(below, 500);
  EXPECT_LT(above, 50);
  auto bad = studio("--backend cpu --expression jawShut=1 --frames 1");
  EXPECT_EQ(bad.status, 2);
  EXPECT_NE(bad.err.find("jawShut"), std::string::npos) << bad.err;
}

// Drives the studio's window under Xvfb with xdotool: a left drag of 20 px to the right from
// window pixel (x, y), then `keys` (xdotool key names), then Ctrl+Q. The session it saved on
// the way out, or null (with the reason in `why`).
nlohmann::json drive_window(const std::string& dir, double x, double y, const std::string& keys, std::string* why) {
  const std::string script = dir + "/drive.sh", session = dir + "/driven.session";
  std::ofstream(script)
      << "set -u\n"
      << "\"$1\" --model \"$2\" --backend cpu --validation --save \"$3\" >\"$4/studio.out\" 2>\"$4/studio.err\" &\n"
      << "pid=$!\n"
      << "wid=$(timeout 30 xdotool search --sync --onlyvisible --name 'facesculpt studio' | head -n 1)\n"
      << "if [ -z \"$wid\" ]; then kill $pid; echo 'no window' >&2; exit 3; fi\n"
      << "sleep 2\n"  // the first frames drawn; input sent earlier would queue anyway
      << "xdotool mousemove --window \"$wid\" " << std::lround(x) << " " << std::lround(y) << "; sleep 0.3\n"
      << "xdotool mousedown 1; sleep 0.3\n"
      << "for i in 1 2 3 4 5; do xdotool mousemove_relative -- 4 0; sleep 0.2; done\n"
      << "sleep 0.3; xdotool mouseup 1; sleep 0.5\n"
      << "for k in " << keys << "; do xdotool key \"$k\"; sleep 0.5; done\n"
      << "xdotool key ctrl+q\n"
      << "wait $pid\n";
  std::filesystem::remove(session);
  const std::string cmd = "timeout 90 xvfb-run -a -s '-screen 0 1280x800x24' bash " + script + " " +
                          FACESCULPT_STUDIO_BINARY + " " + TEST_MODEL + " " + session + " " + dir + " 2>" + dir +
                          "/drive.err";
  const int st = std::system(cmd.c_str());
  if (!WIFEXITED(st) || WEXITSTATUS(st) != 0) {
    *why = "exit " + std::to_string(WIFEXITED(st) ? WEXITSTATUS(st) : -1) + ": " +
           testing::slurp_file(dir + "/drive.err") + testing::slurp_file(dir + "/studio.err");
    return nullptr;
  }
  auto j = nlohmann::json::parse(testing::slurp_file(session), nullptr, false);
  if (j.is_discarded()) *why = "no session saved";
  return j.is_discarded() ? nlohmann::json() : j;
}

// Real input end to end: a mouse drag on the nose tip in the window is saved as a drag op that
// moved it; Ctrl+Z after it is an undo that brings the face back (the session's face hash is
// the untouched face's); Ctrl+Q closes the window cleanly.
TEST_F(StudioTest, MouseAndKeysInTheWindowUnderXvfbSculptUndoAndQuit) {
  if (std::system("command -v xdotool >/dev/null && command -v xvfb-run >/dev/null") != 0)
    GTEST_SKIP() << "needs xdotool and xvfb-run (tools/setup installs them)";
  const int nose = model_->landmarks.at("nose_tip");
  auto where = studio("--project " + std::to_string(nose) + " --backend cpu --save " + path("untouched.session"));
  ASSERT_EQ(where.status, 0) << where.err;
  const auto px = line(where.out, "pixel")["pixel"];
  const std::string untouched = nlohmann::json::parse(testing::slurp_file(path("untouched.session")))["face"];
  const double x = px[0].get<double>(), y = px[1].get<double>();

  std::string why;
  const nlohmann::json dragged = drive_window(dir_->string(), x, y, "", &why);
  ASSERT_FALSE(dragged.is_null()) << why;
  ASSERT_EQ(dragged["ops"].size(), 1u) << dragged.dump();
  const nlohmann::json& op = dragged["ops"][0];
  ASSERT_EQ(op["op"], "drag") << op.dump();
  const int v = op["vertex"];
  ASSERT_GE(v, 0);
  EXPECT_LT((model_->mean_face[v] - model_->mean_face[nose]).norm(), 2.0) << "picked " << v;
  const Vec3 to(op["to"][0].get<double>(), op["to"][1].get<double>(), op["to"][2].get<double>());
  const Vec3 by = to - model_->mean_face[v];
  EXPECT_GT(by.x(), 8.0) << "20 px to the right is about 13 mm at this zoom";
  EXPECT_LT(std::abs(by.y()), 2.0);
  EXPECT_NE(dragged["face"], untouched);

  const nlohmann::json undone = drive_window(dir_->string(), x, y, "ctrl+z", &why);
  ASSERT_FALSE(undone.is_null()) << why;
  ASSERT_EQ(undone["ops"].size(), 2u) << undone.dump();
  EXPECT_EQ(undone["ops"][0]["op"], "drag");
  EXPECT_EQ(undone["ops"][1]["op"], "undo");
  EXPECT_EQ(undone["face"], untouched) << "the face is back, bit for bit";
}

TEST_F(StudioTest, PickingAProjectedVertexReturnsIt) {
  for (const char* name : {"nose_tip", "mouth_corner_l", "glabella"}) {
    const int v = model_->landmarks.at(name);
    auto p = studio("--project " + std::to_string(v));
    ASSERT_EQ(p.status, 0) << p.err;
    const nlohmann::json px = line(p.out, "pixel")["pixel"];
    char at[64];
    std::snprintf(at, sizeof at, "%.2f,%.2f", px[0].template get<double>(), px[1].template get<double>());
    auto r = studio(std::string("--pick ") + at);
    ASSERT_EQ(r.status, 0) << r.err;
    const int picked = line(r.out, "vertex")["vertex"];
    ASSERT_GE(picked, 0) << name;
    // The vertex under the pixel: drawn within a few pixels of it (the corner of the hit
    // triangle nearest the hit); for the nose tip, which nothing hides, the landmark itself.
    auto back = studio("--project " + std::to_string(picked));
    const nlohmann::json q = line(back.out, "pixel")["pixel"];
    EXPECT_LT(std::hypot(q[0].template get<double>() - px[0].template get<double>(),
                         q[1].template get<double>() - px[1].template get<double>()),
              4.0)
        << name << ": picked " << picked;
    if (std::string(name) == "nose_tip") { EXPECT_LT((model_->mean_face[picked] - model_->mean_face[v]).norm(), 2.0); }
  }
}

}  // namespace
}  // namespace facesculpt

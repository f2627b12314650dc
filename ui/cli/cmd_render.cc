#include <cstdio>
#include <filesystem>
#include <sstream>

#include "args.h"
#include "commands.h"
#include "obj_io.h"
#include "software_render.h"

namespace facesculpt::cli {
namespace {

const Command kRender = {"render",
                         "Renders corpus subjects without a GPU: for each subject its face, then its skull and jaw in\n"
                         "the same pose, side by side, into one PNG.",
                         "--corpus DIR --subjects ID[,ID...] --out FILE.png [--size PIXELS] [--yaw DEGREES]",
                         {{"corpus", "DIR", "a corpus directory (facesculpt corpus --out)", ""},
                          {"subjects", "IDS", "comma-separated subject ids", "s0001,s0002,s0003"},
                          {"out", "FILE", "output PNG", ""},
                          {"size", "PIXELS", "size of one panel", "320"},
                          {"yaw", "DEGREES", "turn of the view about the vertical axis", "30"}}};

}  // namespace

int run_render(int argc, char** argv) {
  auto args = Args::parse(kRender, argc, argv, 2);
  if (!args) return std::fprintf(stderr, "%s\n", args.error().c_str()), 2;
  if (args->help()) return std::printf("%s", help_text(kRender).c_str()), 0;
  if (!args->has("corpus") || !args->has("out"))
    return std::fprintf(stderr, "facesculpt render: --corpus DIR and --out FILE are required\n"), 2;
  auto size = args->get_int("size", 32, 4096);
  if (!size) return std::fprintf(stderr, "%s\n", size.error().c_str()), 2;
  auto yaw = args->get_int("yaw", -180, 180);
  if (!yaw) return std::fprintf(stderr, "%s\n", yaw.error().c_str()), 2;
  const std::filesystem::path dir = args->get("corpus");
  std::vector<std::string> ids;
  std::stringstream ss(args->get("subjects"));
  for (std::string id; std::getline(ss, id, ',');)
    if (!id.empty()) ids.push_back(id);
  if (ids.empty()) return std::fprintf(stderr, "facesculpt render: --subjects lists no subject\n"), 2;

  std::vector<Image> panels;
  const RenderView view{static_cast<double>(*yaw), 5, {1, 1, 1}};
  for (const auto& id : ids) {
    Mesh parts[3];
    const char* names[3] = {"face.obj", "skull.obj", "jaw.obj"};
    for (int k = 0; k < 3; ++k) {
      auto m = read_obj(dir / id / names[k]);
      if (!m) return std::fprintf(stderr, "facesculpt render: %s\n", m.error().c_str()), 1;
      parts[k] = std::move(*m);
    }
    const Vec3 skin(0.86, 0.62, 0.52), bone(0.90, 0.86, 0.74);
    // Both panels are framed by the face so that the bones appear at the face's scale.
    Mesh frame{parts[0].V, {}};
    panels.push_back(render_meshes({{&parts[0].V, &parts[0].F, skin}}, *size, *size, view));
    panels.push_back(
        render_meshes({{&frame.V, &frame.F, bone}, {&parts[1].V, &parts[1].F, bone}, {&parts[2].V, &parts[2].F, bone}},
                      *size, *size, view));
  }
  Image sheet = tile_images(panels, 2 * std::min<int>(3, static_cast<int>(ids.size())), {1, 1, 1});
  auto st = write_png(args->get("out"), sheet);
  if (!st) return std::fprintf(stderr, "facesculpt render: %s\n", st.error().c_str()), 1;
  std::printf("render: %zu subjects -> %s (%dx%d)\n", ids.size(), args->get("out").c_str(), sheet.width, sheet.height);
  return 0;
}

}  // namespace facesculpt::cli

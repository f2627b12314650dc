// Writes a small GLB the way facesculpt exports one (a single quad for the face, so the file
// stays far under the fuzzer's input limit), carrying the character code of SCRIPT's ops checked
// against MODEL, with the model identity the character fuzzer passes: the seed of fuzz_character.
//
//   make_character_seed MODEL SCRIPT OUT.glb
#include <cstdio>

#include "editor/face_export.h"
#include "editor/session.h"
#include "model/model_io.h"

int main(int argc, char** argv) {
  using namespace facesculpt;
  if (argc != 4) return std::fprintf(stderr, "usage: make_character_seed MODEL SCRIPT OUT.glb\n"), 2;
  auto model = load_model(argv[1]);
  if (!model) return std::fprintf(stderr, "%s\n", model.error().c_str()), 1;
  auto ops = read_script(argv[2], *model);
  if (!ops) return std::fprintf(stderr, "%s\n", ops.error().c_str()), 1;
  Editor editor(std::move(*model));
  ExportedHead head;
  head.face = {{0, 0, 0}, {10, 0, 0}, {10, 10, 0}, {0, 10, 0}};
  head.faces = {{0, 1, 2, 3}};
  head.character = character_code({"0000000000000000", 1, "cpu", "", *ops}, editor);
  if (auto st = export_head(argv[3], head); !st) return std::fprintf(stderr, "%s\n", st.error().c_str()), 1;
  return 0;
}

#include "panel.h"

#include <imgui.h>

#include <algorithm>
#include <cstdio>

namespace facesculpt {

const char* const kKeyHelp =
    "Keys: Ctrl+Z undo, Ctrl+Shift+Z redo, B bake, S symmetry, Ctrl+Q or Esc quit. Left-drag on the skin "
    "drags it (the blue spheres: the region of influence, sized by the wheel; '2D drag': along the view ray, "
    "on release); left-drag on the jaw moves it; right-drag turns the view, middle-drag pans, Ctrl+wheel zooms.";

namespace {

// One slider's gesture (docs/design.md#undo): kBegin on its first change, kMove while it
// moves, kEnd with the final value on release.
void slider_gesture(const std::string& key, bool changed, bool released, const EditOp& op, PanelState* state,
                    std::vector<Action>* out) {
  if (changed) {
    out->push_back(EditRequest{op, state->active_slider == key ? Gesture::kMove : Gesture::kBegin});
    state->active_slider = key;
  }
  if (released) {
    out->push_back(EditRequest{op, Gesture::kEnd});
    state->active_slider.clear();
  }
}

bool slider(const char* label, double* v, double lo, double hi, const char* format) {
  return ImGui::SliderScalar(label, ImGuiDataType_Double, v, &lo, &hi, format);
}

void status_lines(const PanelInfo& info) {
  ImGui::Text("backend: %s", info.backend.c_str());
  ImGui::TextWrapped("%s", info.previewing       ? "expression preview uploaded (the face is unchanged)"
                           : info.face_on_device ? "face drawn from the solver's device buffer"
                                                 : "face uploaded each change (cpu backend)");
  ImGui::Text("last solve: %.1f ms, %d GN / %d CG iterations", info.last_solve.solve_ms, info.last_solve.gn_iterations,
              info.last_solve.pcg_iterations);
  ImGui::Text("frame: %.1f ms", info.frame_ms);
  if (!info.message.empty()) ImGui::TextColored(ImVec4(1, 0.4f, 0.3f, 1), "%s", info.message.c_str());
}

void mode_buttons(const Editor& editor, std::vector<Action>* out) {
  int mode = int(editor.mode());
  bool changed = ImGui::RadioButton("direct", &mode, 0);
  ImGui::SameLine();
  changed |= ImGui::RadioButton("semantic", &mode, 1);
  ImGui::SameLine();
  changed |= ImGui::RadioButton("anatomical", &mode, 2);
  if (changed) out->push_back(EditRequest{ops::Mode{EditMode(mode)}});
}

// The semantic sliders (relative to the baked face, the bones following) and the first three
// PCA modes of each bone; re-solved a little every frame while they move (docs/studio.md).
void sliders(const Editor& editor, PanelState* state, std::vector<Action>* out) {
  ImGui::Text("Semantic (relative to the baked face)");
  for (const SemanticDirection& s : editor.model().semantics) {
    double v = editor.slider(s.name);
    const double span = s.hi - s.lo;
    const bool changed = slider(s.name.c_str(), &v, -span, span, s.unit == "fraction" ? "%.2f" : "%.1f");
    slider_gesture("semantic:" + s.name, changed, ImGui::IsItemDeactivatedAfterEdit(),
                   ops::Semantic{s.name, v, std::nullopt}, state, out);
  }
  ImGui::Text("Bones (standard deviations)");
  for (int b = 0; b < 2; ++b)
    for (int k = 0; k < 3; ++k) {
      double v = editor.bone_coefficient(b, k);
      const std::string label = std::string(b == 0 ? "skull" : "jaw") + " pc " + std::to_string(k);
      const bool changed = slider(label.c_str(), &v, -3, 3, "%.2f");
      slider_gesture("bone:" + std::to_string(b) + ":" + std::to_string(k), changed,
                     ImGui::IsItemDeactivatedAfterEdit(), ops::Bone{b, k, v}, state, out);
    }
}

// The expression preview: one 0..1 slider per ARKit shape, grouped by the face part its name
// starts with; they change what is drawn, not the face (no op, no undo step).
void expressions(const Editor& editor, PanelState* state) {
  const auto& E = editor.model().expressions;
  if (E.empty()) return;
  state->expression_weights.resize(E.size(), 0.0);
  if (!ImGui::CollapsingHeader("Expressions (preview)")) return;
  if (ImGui::Button("neutral")) std::fill(state->expression_weights.begin(), state->expression_weights.end(), 0.0);
  for (const char* part : {"brow", "eye", "cheek", "nose", "jaw", "mouth"}) {
    if (!ImGui::TreeNode(part)) continue;
    for (size_t e = 0; e < E.size(); ++e)
      if (E[e].name.rfind(part, 0) == 0) slider(E[e].name.c_str(), &state->expression_weights[e], 0, 1, "%.2f");
    ImGui::TreePop();
  }
}

void drag_tool(const Editor& editor, const PanelInfo& info, DragTool* tool, std::vector<Action>* out) {
  slider("inner (mm)", &tool->inner, 1, 60, "%.3f");
  slider("outer (mm)", &tool->outer, 2, 120, "%.3f");
  tool->outer = std::max(tool->outer, tool->inner + 1);
  bool symmetry = editor.symmetry();
  if (ImGui::Checkbox("symmetry", &symmetry)) out->push_back(EditRequest{ops::Symmetry{symmetry}});
  ImGui::SameLine();
  ImGui::Checkbox("2D drag", &tool->two_d);
  if (ImGui::IsItemHovered())
    ImGui::SetTooltip("the vertex's projection follows the cursor (with symmetry, its mirror's mirror image too)");
  // The bone PCA sliders above show the inferred coefficients, and the bones are drawn as fitted.
  bool follow = editor.bones_follow();
  if (ImGui::Checkbox("bones follow the skin", &follow)) out->push_back(EditRequest{ops::BonesFollow{follow}});
  if (ImGui::IsItemHovered()) ImGui::SetTooltip("a drag also fits the skull and jaw PCA coefficients to the skin");
  if (ImGui::Button("bake")) out->push_back(EditRequest{ops::Bake{}});
  ImGui::SameLine();
  if (ImGui::Button("undo")) out->push_back(EditRequest{ops::Undo{}});
  ImGui::SameLine();
  if (ImGui::Button("redo")) out->push_back(EditRequest{ops::Redo{}});
  ImGui::SameLine();
  if (ImGui::Button("random")) out->push_back(EditRequest{ops::Random{uint64_t(info.frame) + 1, 1.0}});
}

void files(PanelState* state, std::vector<Action>* out) {
  ImGui::InputText("##session", state->session_path, sizeof state->session_path);
  ImGui::SameLine();
  if (ImGui::Button("open")) out->push_back(OpenSession{state->session_path});
  ImGui::SameLine();
  if (ImGui::Button("save session")) out->push_back(SaveSession{state->session_path});
  ImGui::InputText("##export", state->export_path, sizeof state->export_path);
  ImGui::SameLine();
  if (ImGui::Button("export")) out->push_back(ExportHead{state->export_path});
}

void overlay(const PanelInfo& info) {
  char text[160];
  std::snprintf(text, sizeof text, "frame %.1f ms   solve %.1f ms (%d GN its)", info.frame_ms, info.last_solve.solve_ms,
                info.last_solve.gn_iterations);
  ImGui::GetForegroundDrawList()->AddText(ImVec2(float(kPanelWidth + 12), 10), IM_COL32(230, 230, 230, 255), text);
}

}  // namespace

std::vector<Action> draw_panel(const Editor& editor, const PanelInfo& info, int height, PanelState* state,
                               DragTool* tool) {
  std::vector<Action> out;
  ImGui::SetNextWindowPos(ImVec2(0, 0));
  ImGui::SetNextWindowSize(ImVec2(float(kPanelWidth), float(height)));
  ImGui::Begin("facesculpt", nullptr,
               ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize | ImGuiWindowFlags_NoCollapse);
  status_lines(info);
  ImGui::Separator();
  mode_buttons(editor, &out);
  ImGui::Separator();
  sliders(editor, state, &out);
  expressions(editor, state);
  ImGui::Separator();
  drag_tool(editor, info, tool, &out);
  if (!editor.model().character.empty()) {
    ImGui::TextUnformatted("body:");
    for (const auto& [value, label] : {std::pair{0, "hidden"}, std::pair{1, "neck"}, std::pair{2, "whole"}}) {
      ImGui::SameLine();
      ImGui::RadioButton(label, &state->body, value);
    }
  }
  ImGui::Checkbox("bones on the face", &state->bones_on_face);
  if (ImGui::IsItemHovered())
    ImGui::SetTooltip("the skull and jaw see-through on the face; off: beside it, where the jaw drags");
  ImGui::Separator();
  files(state, &out);
  ImGui::Separator();
  ImGui::TextWrapped("%s", kKeyHelp);
  ImGui::Text("frame %ld", info.frame);
  ImGui::End();
  overlay(info);
  return out;
}

}  // namespace facesculpt

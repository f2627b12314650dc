#include "eval/edit_sequences.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <thread>

#include "eval/under_skin.h"
#include "eval/winding_number.h"
#include "mesh_folds.h"
#include "solver/gauss_newton.h"

namespace facesculpt {

OrdinaryEdits::OrdinaryEdits(const Model& model, uint64_t seed) : model_(model), rng_(seed) {
  for (const auto& [name, v] : model.landmarks) landmarks_.push_back(name);
}

EditOp OrdinaryEdits::next(const Editor& editor, std::string* kind) {
  switch (std::uniform_int_distribution<int>(0, 4)(rng_)) {
    case 0: {
      *kind = "drag";
      bake_if_leaving(editor, EditMode::kDirect);
      ops::Drag d;
      d.point.landmark = landmarks_[std::uniform_int_distribution<size_t>(0, landmarks_.size() - 1)(rng_)];
      Vec3 u(normal(), normal(), normal());
      d.by = uniform(2, 10) * u.normalized();
      return d;
    }
    case 1: {
      *kind = "semantic";
      bake_if_leaving(editor, EditMode::kSemantic);
      const SemanticDirection& s =
          model_.semantics[std::uniform_int_distribution<size_t>(0, model_.semantics.size() - 1)(rng_)];
      const double total = uniform(-0.25, 0.25) * (s.hi - s.lo);
      return ops::Semantic{s.name, total - baked_sliders_[s.name], std::nullopt};
    }
    case 2: {
      *kind = "bone";
      bake_if_leaving(editor, EditMode::kAnatomical);
      const int bone = std::uniform_int_distribution<int>(0, 1)(rng_);
      const int modes = int((bone == 0 ? model_.skull : model_.jaw).variance.size());
      const int pc = std::uniform_int_distribution<int>(0, std::max(0, std::min(kBoneModes, modes) - 1))(rng_);
      const double total = uniform(-2, 2);
      return ops::Bone{bone, pc, total - baked_pc_[bone][pc]};
    }
    case 3: {
      *kind = "jaw";
      bake_if_leaving(editor, EditMode::kAnatomical);
      Vec3 u(normal(), normal(), normal());
      const Vec3 translate = uniform(0, 3) * u.normalized();
      const double open = uniform(0, 10);
      // The baked pose composes exactly: rotations about the condyles' axis add, and so do the
      // translations (the pivot moves with the jaw).
      return ops::BoneMove{translate - baked_translate_, Vec3(open - baked_open_, 0, 0)};
    }
    default:
      *kind = "symmetry";
      symmetry_ = !symmetry_;
      return ops::Symmetry{symmetry_};
  }
}

void OrdinaryEdits::bake_if_leaving(const Editor& editor, EditMode mode) {
  if (editor.mode() == mode) return;
  for (const SemanticDirection& s : model_.semantics) baked_sliders_[s.name] += editor.slider(s.name);
  for (int bone = 0; bone < 2; ++bone)
    for (int pc = 0; pc < kBoneModes; ++pc) baked_pc_[bone][pc] += editor.bone_coefficient(bone, pc);
  baked_translate_ += editor.jaw_translate();
  baked_open_ += editor.jaw_rotate_deg().x();
}

double OrdinaryEdits::uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng_); }
double OrdinaryEdits::normal() { return std::normal_distribution<double>()(rng_); }

Result<std::vector<EditSequenceFigure>> edit_sequences(const Model& model, const EditSequenceOptions& options,
                                                       Solver* solver,
                                                       const std::function<void(const std::string&)>& progress) {
  if (options.sequences < 1 || options.ops < 1) return fail("edit sequences: at least one sequence of one op");
  if (model.landmarks.empty() || model.semantics.empty())
    return fail("edit sequences: the model has no landmarks or no semantic directions");
  GaussNewtonSolver cpu;
  if (!solver) solver = &cpu;
  const int threads = options.threads > 0 ? options.threads : std::max(1, int(std::thread::hardware_concurrency()));
  const std::vector<Triangle> T = triangulate(model.faces);
  std::vector<Vec3> mean_normal(T.size());
  const std::vector<Vec3>& X0 = model.mean_face;
  for (size_t t = 0; t < T.size(); ++t)
    mean_normal[t] = (X0[T[t].b] - X0[T[t].a]).cross(X0[T[t].c] - X0[T[t].a]).normalized();
  // The bone vertices under the skin at rest (those outside from the start are not counted).
  WindingNumber winding(X0, T);
  const UnderSkin under = under_skin(winding, rest_bones(model));
  // Triangles folded back on the mean face already are not counted.
  const std::vector<std::vector<int>> neighbours = triangle_neighbours(T);
  const std::vector<char> folded_at_rest = folded_triangles(T, neighbours, X0);
  // Where a triangle is: the landmark nearest its centre on the mean face.
  std::vector<std::string> landmark_names;
  for (const auto& [name, v] : model.landmarks) landmark_names.push_back(name);
  std::vector<int> near_landmark(T.size(), 0);
  for (size_t t = 0; t < T.size(); ++t) {
    const Vec3 centre = (X0[T[t].a] + X0[T[t].b] + X0[T[t].c]) / 3;
    double best = 1e300;
    int l = 0;
    for (const auto& [name, v] : model.landmarks) {
      if ((X0[v] - centre).norm() < best) best = (X0[v] - centre).norm(), near_landmark[t] = l;
      ++l;
    }
  }
  // "K KIND near A B": op k and the two landmarks nearest most of the triangles flagged.
  auto where = [&](const std::string& at, const std::vector<char>& flagged) {
    std::vector<int> votes(landmark_names.size(), 0);
    for (size_t t = 0; t < T.size(); ++t) votes[near_landmark[t]] += flagged[t];
    std::vector<std::pair<int, int>> ranked;  // -votes, landmark
    for (size_t l = 0; l < votes.size(); ++l)
      if (votes[l] > 0) ranked.push_back({-votes[l], int(l)});
    std::sort(ranked.begin(), ranked.end());
    std::string out = at + " near";
    for (size_t r = 0; r < std::min<size_t>(2, ranked.size()); ++r) out += " " + landmark_names[ranked[r].second];
    return out;
  };
  std::vector<char> turned_now(T.size());

  std::vector<EditSequenceFigure> out;
  for (int i = 0; i < options.sequences; ++i) {
    EditSequenceFigure f;
    f.seed = options.seed + uint64_t(i);
    if (progress) progress("edit sequence " + std::to_string(i + 1) + " of " + std::to_string(options.sequences));
    Editor editor(model, f.seed);
    editor.set_solver(solver);
    OrdinaryEdits edits(model, f.seed);
    for (int k = 0; k < options.ops; ++k) {
      std::string kind;
      const EditOp op = edits.next(editor, &kind);
      if (auto r = editor.apply(op); !r) {
        f.error = std::to_string(k) + " " + kind + ": " + r.error();
        break;
      }
      ++f.ops;
      const std::vector<Vec3>& X = editor.face();
      const std::string at = std::to_string(k) + " " + kind;
      int turned = 0;
      for (size_t t = 0; t < T.size(); ++t) {
        const Vec3 n = area_normal(X, T[t]);
        const double c = n.norm() > 1e-12 ? n.dot(mean_normal[t]) / n.norm() : -1;
        f.worst_cos = std::min(f.worst_cos, c);
        turned_now[t] = c <= 0;
        turned += c <= 0;
      }
      if (turned > f.most_turned) f.most_turned = turned, f.turned_at = where(at, turned_now);
      std::vector<char> folded = folded_triangles(T, neighbours, X);
      int newly = 0;
      for (size_t t = 0; t < T.size(); ++t) {
        folded[t] = folded[t] && !folded_at_rest[t];
        newly += folded[t];
      }
      if (newly > f.most_folded) f.most_folded = newly, f.folded_at = where(at, folded);
      winding.set_face(X);
      const double share = share_under_skin(winding, under, editor.bones(), threads);
      if (share < f.under_skin) f.under_skin = share, f.under_skin_at = at;
      char counts[96];
      std::snprintf(counts, sizeof counts, ": turned %d, folded %d, under the skin %.2f%%", turned, newly, 100 * share);
      f.steps.push_back(at + " " + edit_op_to_json(op).dump() + counts);
    }
    out.push_back(std::move(f));
  }
  return out;
}

}  // namespace facesculpt

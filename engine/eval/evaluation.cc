#include "eval/evaluation.h"

#include <Eigen/Sparse>
#include <map>
#include <random>
#include <set>

#include "editor/edit_mode.h"
#include "editor/editor.h"
#include "editor/region.h"
#include "model/model_builder.h"
#include "model/pca.h"
#include "model/subdivision.h"
#include "solver/bone_fit.h"
#include "solver/gauss_newton.h"

namespace facesculpt {
namespace {

double rms(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  double s = 0;
  for (size_t i = 0; i < a.size(); ++i) s += (a[i] - b[i]).squaredNorm();
  return std::sqrt(s / a.size());
}

// Global PCA face model (as in MakeHuman-style tools): all S - 1 modes of the training faces,
// fitted to the targets as a MAP estimate with the modes' own variances as the prior and 1 mm^2
// of target noise, so that few targets give a plausible face and many give a close fit.
class GlobalPca {
 public:
  explicit GlobalPca(const std::vector<std::vector<Vec3>>& faces) {
    Eigen::MatrixXd X(3 * faces[0].size(), faces.size());
    for (size_t s = 0; s < faces.size(); ++s)
      for (size_t v = 0; v < faces[s].size(); ++v) X.block<3, 1>(3 * v, s) = faces[s][v];
    pca_ = pca(X, static_cast<int>(faces.size()) - 1);
  }
  // `weights` (empty: all 1) divide a target's noise variance, as a handle's weight does.
  std::vector<Vec3> fit(const std::vector<int>& verts, const std::vector<Vec3>& targets,
                        const std::vector<double>& weights = {}) const {
    const int m = static_cast<int>(pca_.modes.cols());
    Eigen::MatrixXd A(3 * verts.size(), m);
    Eigen::VectorXd y(3 * verts.size());
    for (size_t i = 0; i < verts.size(); ++i) {
      const double w = weights.empty() ? 1.0 : std::sqrt(weights[i]);
      A.middleRows(3 * i, 3) = w * pca_.modes.middleRows(3 * verts[i], 3);
      y.segment<3>(3 * i) = w * (targets[i] - pca_.mean.segment<3>(3 * verts[i]));
    }
    // (A^T W A + diag(1 / var)) c = A^T W y   (noise variance 1 mm^2 / w)
    Eigen::MatrixXd N = A.transpose() * A;
    N.diagonal() += pca_.variance.cwiseInverse();
    Eigen::VectorXd c = N.ldlt().solve(A.transpose() * y);
    Eigen::VectorXd x = pca_.mean + pca_.modes * c;
    std::vector<Vec3> out(x.size() / 3);
    for (size_t v = 0; v < out.size(); ++v) out[v] = x.segment<3>(3 * v);
    return out;
  }

 private:
  Pca pca_;
};

// Laplacian surface editing of the mean face (a free-form sculpting tool's behaviour): keep
// the mean's uniform Laplacian coordinates while pulling the targets,
// min |L (x - mean)|^2 + mu sum |x_t - p_t|^2 with mu = 100.
class LaplacianEditor {
 public:
  LaplacianEditor(const std::vector<Vec3>& mean, const std::vector<std::vector<int>>& F) : mean_(mean) {
    const int n = static_cast<int>(mean.size());
    std::vector<std::set<int>> nb(n);
    for (const auto& f : F)
      for (size_t k = 0; k < f.size(); ++k) {
        nb[f[k]].insert(f[(k + 1) % f.size()]);
        nb[f[(k + 1) % f.size()]].insert(f[k]);
      }
    std::vector<Eigen::Triplet<double>> t;
    for (int v = 0; v < n; ++v) {
      t.emplace_back(v, v, 1.0);
      for (int u : nb[v]) t.emplace_back(v, u, -1.0 / nb[v].size());
    }
    L_.resize(n, n);
    L_.setFromTriplets(t.begin(), t.end());
    LtL_ = (L_.transpose() * L_).pruned();
  }
  std::vector<Vec3> fit(const std::vector<int>& verts, const std::vector<Vec3>& targets) const {
    const int n = static_cast<int>(mean_.size());
    const double mu = 100;
    Eigen::SparseMatrix<double> A = LtL_;
    for (int v : verts) A.coeffRef(v, v) += mu;
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(A);
    Eigen::MatrixXd M(n, 3), B(n, 3);
    for (int v = 0; v < n; ++v) M.row(v) = mean_[v].transpose();
    B = LtL_ * M;
    for (size_t i = 0; i < verts.size(); ++i) B.row(verts[i]) += mu * targets[i].transpose();
    Eigen::MatrixXd X = ldlt.solve(B);
    std::vector<Vec3> out(n);
    for (int v = 0; v < n; ++v) out[v] = X.row(v).transpose();
    return out;
  }

 private:
  std::vector<Vec3> mean_;
  Eigen::SparseMatrix<double> L_, LtL_;
};

// The faces (at the model's resolution) and bones that the measures compare against.
struct EvalFaces {
  std::vector<std::vector<Vec3>> training, held;  // #V each
  std::vector<BoneState> held_bones;              // the held-out subjects' own skulls and jaws
};

Result<EvalFaces> eval_faces(const Model& model, const CorpusData& corpus) {
  if (model.holdout_ids.empty()) return fail("eval: the model has no held-out subjects (build it with --holdout H)");
  std::map<std::string, const CorpusSubject*> by_id;
  for (const auto& s : corpus.subjects) by_id[s.id] = &s;
  const Subdivision sub =
      catmull_clark(static_cast<int>(corpus.subjects[0].face.size()), corpus.face_F, model.subdivisions);
  EvalFaces out;
  for (const auto* ids : {&model.training_ids, &model.holdout_ids})
    for (const auto& id : *ids) {
      auto it = by_id.find(id);
      if (it == by_id.end())
        return fail("eval: subject " + id + " is not in this corpus (was the model built from it?)");
      auto f = subdivide_positions(sub, it->second->face);
      if (f.size() != model.mean_face.size())
        return fail("eval: the corpus's face topology does not match the model's");
      (ids == &model.training_ids ? out.training : out.held).push_back(std::move(f));
      if (ids == &model.holdout_ids) out.held_bones.push_back({it->second->skull, it->second->jaw});
    }
  return out;
}

// One subject's error e into a row's mean over `count` subjects and its max.
void accumulate(EvalRow* row, double e, size_t count) {
  row->rms_mm_mean += e / count;
  row->rms_mm_max = std::max(row->rms_mm_max, e);
}

Status check_bone_rounds(int rounds) {
  if (rounds >= 1 && rounds <= kMaxEvalBoneRounds) return Ok{};
  return fail("eval: --bone-rounds must be 1 to " + std::to_string(kMaxEvalBoneRounds) + ", not " +
              std::to_string(rounds));
}

}  // namespace

Result<std::vector<EvalRow>> evaluate_model(const Model& model, const CorpusData& corpus,
                                            const std::function<void(const std::string&)>& progress, int bone_rounds) {
  if (auto st = check_bone_rounds(bone_rounds); !st) return st;
  auto faces = eval_faces(model, corpus);
  if (!faces) return faces;
  const std::vector<std::vector<Vec3>>&training = faces->training, &held = faces->held;
  const std::vector<BoneState>& held_bones = faces->held_bones;
  if (progress) progress("baselines from " + std::to_string(training.size()) + " training subjects");
  const GlobalPca gpca(training);
  const LaplacianEditor lap(model.mean_face, model.faces);

  // Tasks: which vertices get targets.
  std::vector<std::pair<std::string, std::vector<int>>> tasks;
  std::vector<int> all(model.mean_face.size());
  for (size_t v = 0; v < all.size(); ++v) all[v] = static_cast<int>(v);
  tasks.push_back({"dense", all});
  std::vector<int> lm;
  for (const auto& [name, v] : model.landmarks) lm.push_back(v);
  tasks.push_back({"landmarks", lm});
  std::mt19937_64 rng(7);
  std::vector<int> shuffled = all;
  std::shuffle(shuffled.begin(), shuffled.end(), rng);
  tasks.push_back(
      {"random50", std::vector<int>(shuffled.begin(), shuffled.begin() + std::min<size_t>(50, all.size()))});

  const std::vector<std::string> methods = {"alm", "alm_inferred_bones", "alm_no_anatomy", "global_pca", "laplacian"};
  std::vector<EvalRow> rows;
  GaussNewtonSolver solver;
  const Eigen::VectorXd skull0 = Eigen::VectorXd::Zero(model.skull.variance.size());
  const Eigen::VectorXd jaw0 = Eigen::VectorXd::Zero(model.jaw.variance.size());
  // Per held-out subject, the bones fitted to its skin itself, not to a method's fill-in of it.
  std::vector<BoneState> skin_bones;
  for (const auto& face : held) {
    auto fit = fit_bones(model, params_of_face(model, face), rest_pose(model), skull0, jaw0, {});
    if (!fit) return fit;
    skin_bones.push_back(posed_bones(model, rest_pose(model), fit->skull_pc, fit->jaw_pc));
  }
  for (const auto& [task, verts] : tasks) {
    if (progress) progress("task " + task + " (" + std::to_string(verts.size()) + " target vertices)");
    // Per held-out subject, the bones inferred with the skin (alm_inferred_bones), for the
    // bone rows below: RMS from the subject's own skull and jaw.
    std::vector<BoneState> inferred(held.size());
    for (const auto& method : methods) {
      EvalRow row{method, task, static_cast<int>(held.size()), 0, 0, static_cast<int>(training.size())};
      for (size_t h = 0; h < held.size(); ++h) {
        const std::vector<Vec3>& truth = held[h];
        std::vector<Vec3> targets(verts.size());
        for (size_t i = 0; i < verts.size(); ++i) targets[i] = truth[verts[i]];
        std::vector<Vec3> result;
        if (method == "global_pca") {
          result = gpca.fit(verts, targets);
        } else if (method == "laplacian") {
          result = lap.fit(verts, targets);
        } else {
          ConstraintSet c;
          for (size_t i = 0; i < verts.size(); ++i) c.positions.push_back({verts[i], targets[i], 1.0});
          c.weights = mode_weights(EditMode::kDirect);
          c.weights.projection = 0;
          if (method == "alm_no_anatomy") c.weights.anatomy = 0;
          auto params = rest_params(model);
          auto rep = solver.solve(model, rest_bones(model), c, &params, {});
          if (!rep) return rep;
          // As the editor's bones_follow (docs/design.md#bone-inference).
          if (method == "alm_inferred_bones") {
            BoneFitOptions fo;
            fo.anatomy = c.weights.anatomy;
            Eigen::VectorXd skull = skull0, jaw = jaw0;
            auto found = solve_with_bones(model, rest_pose(model), c, fo, bone_rounds, &skull, &jaw,
                                          [&](const BoneState& b, const ConstraintSet& joint) {
                                            return solver.solve(model, b, joint, &params, {});
                                          });
            if (!found) return found;
            inferred[h] = std::move(*found);
          }
          result = blend(model, params);
        }
        accumulate(&row, rms(result, truth), held.size());
      }
      rows.push_back(row);
    }
    for (const bool skull : {true, false}) {
      const std::string bone = skull ? "skull" : "jaw";
      auto of = [skull](const BoneState& b) -> const std::vector<Vec3>& { return skull ? b.skull : b.jaw; };
      EvalRow mean{
          "mean_bones", bone + "_from_" + task, static_cast<int>(held.size()), 0, 0, static_cast<int>(training.size())};
      EvalRow fit{"inferred_bones", mean.task, mean.subjects, 0, 0, mean.train_size};
      EvalRow skin{"inferred_bones", bone + "_from_skin", mean.subjects, 0, 0, mean.train_size};
      for (size_t h = 0; h < held.size(); ++h) {
        accumulate(&mean, rms(skull ? model.skull.mean : model.jaw.mean, of(held_bones[h])), held.size());
        accumulate(&fit, rms(of(inferred[h]), of(held_bones[h])), held.size());
        accumulate(&skin, rms(of(skin_bones[h]), of(held_bones[h])), held.size());
      }
      rows.push_back(mean);
      rows.push_back(fit);
      if (task == "dense") rows.push_back(skin);  // once: it is no task's
    }
  }
  return rows;
}

Result<std::vector<EvalRow>> learning_curve(const Model& model, const CorpusData& corpus, const std::vector<int>& sizes,
                                            const std::function<void(const std::string&)>& progress, int bone_rounds) {
  if (auto st = check_bone_rounds(bone_rounds); !st) return st;  // before the first model is built
  std::map<std::string, const CorpusSubject*> by_id;
  for (const auto& s : corpus.subjects) by_id[s.id] = &s;
  for (size_t i = 0; i < sizes.size(); ++i)  // all checked before the first model is built
    if (sizes[i] < 2 || (i > 0 && sizes[i] <= sizes[i - 1]))
      return fail("eval: --train-sizes must be ascending counts of at least 2");
  std::vector<EvalRow> rows;
  for (int n : sizes) {
    if (n >= static_cast<int>(model.training_ids.size())) break;
    // The first n training subjects, then the held-out ones: the builder keeps the last H out.
    // (Every field but the subjects, which are chosen below, and the expressions, which no
    // measure of it uses, rather than a copy of them all; the character gives the mirror map.)
    CorpusData part{corpus.face_F,    corpus.skull_F, corpus.jaw_F,   {},
                    corpus.landmarks, corpus.face_uv, corpus.helpers, {},
                    corpus.character};
    std::vector<std::string> ids(model.training_ids.begin(), model.training_ids.begin() + n);
    ids.insert(ids.end(), model.holdout_ids.begin(), model.holdout_ids.end());
    for (const auto& id : ids) {
      auto it = by_id.find(id);
      if (it == by_id.end())
        return fail("eval: subject " + id + " is not in this corpus (was the model built from it?)");
      part.subjects.push_back(*it->second);
    }
    BuildOptions o;
    o.patches = static_cast<int>(model.patches.size());
    o.modes = std::min(model.modes, n - 1);
    o.subdivide = model.subdivisions;
    o.seed = model.seed;
    o.symmetric = !model.patch_mirror.empty();
    o.holdout = static_cast<int>(model.holdout_ids.size());
    if (progress) progress("model from the first " + std::to_string(n) + " training subjects");
    auto m = build_model(part, o);
    if (!m) return fail("eval: " + std::to_string(n) + " training subjects: " + m.error());
    auto r = evaluate_model(*m, part, progress, bone_rounds);
    if (!r) return r;
    rows.insert(rows.end(), r->begin(), r->end());
  }
  if (progress) progress("the model itself (" + std::to_string(model.training_ids.size()) + " training subjects)");
  auto r = evaluate_model(model, corpus, progress, bone_rounds);
  if (!r) return r;
  rows.insert(rows.end(), r->begin(), r->end());
  return rows;
}

Result<std::vector<EvalRow>> edit_plausibility(const Model& model, const CorpusData& corpus,
                                               const std::function<void(const std::string&)>& progress) {
  auto faces = eval_faces(model, corpus);
  if (!faces) return faces;
  // The space of real faces: every subject of the corpus, training and held out, all modes.
  const size_t subjects = faces->training.size() + faces->held.size();
  Eigen::MatrixXd X(3 * model.mean_face.size(), subjects);
  for (size_t s = 0; s < subjects; ++s) {
    const auto& f = s < faces->training.size() ? faces->training[s] : faces->held[s - faces->training.size()];
    for (size_t v = 0; v < f.size(); ++v) X.block<3, 1>(3 * v, s) = f[v];
  }
  const Pca space = pca(X, static_cast<int>(subjects) - 1);
  auto off_space = [&](const std::vector<Vec3>& f) {  // RMS over the vertices of the projection residual
    Eigen::VectorXd x(3 * f.size());
    for (size_t v = 0; v < f.size(); ++v) x.segment<3>(3 * v) = f[v];
    x -= space.mean;
    x -= space.modes * (space.modes.transpose() * x);
    return std::sqrt(x.squaredNorm() / f.size());
  };
  struct Edit {
    const char* name;
    const char* landmark;
    Vec3 by;
  };
  const Edit edits[] = {{"edit_nose", "nose_tip", {0, 0, 6}},
                        {"edit_chin", "pogonion", {0, 0, 8}},
                        {"edit_cheek", "zygomatic_l", {6, 0, 0}},
                        {"edit_mouth", "mouth_corner_l", {5, 0, 0}},
                        {"edit_lip", "upper_lip", {0, 0, 5}}};
  const GlobalPca gpca(faces->training);
  GaussNewtonSolver solver;
  const EditorOptions editor;  // the editor's handle weight and holds
  const ops::Drag drag;        // and a drag's default region
  std::vector<EvalRow> rows;
  const int train = static_cast<int>(faces->training.size()), held = static_cast<int>(faces->held.size());
  // Per held-out face, the ALM's parameters of it and the bones fitted to its skin.
  std::vector<std::vector<PatchParams>> start_params;
  std::vector<BoneState> start_bones;
  for (const auto& f : faces->held) {
    start_params.push_back(params_of_face(model, f));
    auto fit =
        fit_bones(model, start_params.back(), rest_pose(model), Eigen::VectorXd::Zero(model.skull.variance.size()),
                  Eigen::VectorXd::Zero(model.jaw.variance.size()), {});
    if (!fit) return fit;
    start_bones.push_back(posed_bones(model, rest_pose(model), fit->skull_pc, fit->jaw_pc));
  }
  for (const Edit& e : edits) {
    auto lm = model.landmarks.find(e.landmark);
    if (lm == model.landmarks.end()) continue;
    if (progress) progress(std::string(e.name) + ": " + e.landmark + " dragged " + std::to_string(e.by.norm()) + " mm");
    for (const char* method : {"alm", "global_pca", "laplacian"}) {
      EvalRow row{method, e.name, held, 0, 0, train};
      row.reach = 0;
      for (int h = 0; h < held; ++h) {
        const std::vector<Vec3>& start = faces->held[h];
        const int v = lm->second;
        // The method's face for the drag by `by`: the editor's drag on the held-out face (the
        // handle, the falloff holds, 5% held beyond).
        auto edited = [&](const Vec3& by) -> Result<std::vector<Vec3>> {
          const auto targets =
              drag_targets(start, v, start[v] + by, drag.inner, drag.outer, editor.hold_fraction, 1 + h);
          std::vector<int> verts;
          std::vector<Vec3> where;
          std::vector<double> weight;  // the handle's, as the editor gives it; the holds' 1
          for (const PositionTarget& t : targets)
            verts.push_back(t.vertex), where.push_back(t.target), weight.push_back(1);
          weight[0] = editor.handle_weight;
          if (std::string(method) == "global_pca") return gpca.fit(verts, where, weight);
          if (std::string(method) == "laplacian") return LaplacianEditor(start, model.faces).fit(verts, where);
          // From the face's own parameters over bones fitted to its skin, E_A released in the
          // region as the editor does.
          auto params = start_params[h];
          ConstraintSet c;
          c.positions = targets;
          c.positions[0].weight = editor.handle_weight;
          c.weights = mode_weights(EditMode::kDirect);
          const Region region{start[v], drag.inner, drag.outer};
          for (const AnatomicalSample& a : model.samples)
            c.anatomy_scale.push_back(1 - region_weight(region, start[a.vertex]));
          auto rep = solver.solve(model, start_bones[h], c, &params, {});
          if (!rep) return rep;
          return blend(model, params);
        };
        // Against the method's own face for a drag of nothing, so that a method's error in
        // reproducing the held-out face is not counted as the edit's.
        auto out = edited(e.by), base = edited(Vec3::Zero());
        if (!out) return out;
        if (!base) return base;
        accumulate(&row, off_space(*out) - off_space(*base), held);  // what the edit added
        row.reach += ((*out)[v] - (*base)[v]).dot(e.by.normalized()) / e.by.norm() / held;
      }
      rows.push_back(row);
    }
  }
  return rows;
}

}  // namespace facesculpt

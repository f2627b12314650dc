#include "corpus/corpus_builder.h"

#include <Eigen/Dense>
#include <atomic>
#include <cmath>
#include <fstream>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>

#include "atomic_output.h"
#include "bvh.h"
#include "corpus/closed_skin.h"
#include "corpus/makehuman_body.h"
#include "corpus/makehuman_head.h"
#include "obj_io.h"
#include "parallel_for.h"
#include "rigid_align.h"

namespace facesculpt {
namespace {

constexpr double kSubjectClearanceMm = 1.0;
// Smoothing sweeps of the thickness directions: about 5 mm of the mesh at the mouth and eyes.
constexpr int kThicknessDirectionSweeps = 10;

// A bone vertex follows the skin over it: its displacement is the Gaussian-weighted mean of the
// displacements of the skin vertices whose distance is within a few sigma of the nearest one.
// Near the surface that is the skin right above (so thin tissue keeps its thickness under
// scaling); deep bone averages over a wide patch (smooth, no jumps).
struct SkinToBoneWarp {
  std::vector<int> start;  // #B + 1 offsets into skin/weight
  std::vector<int> skin;
  std::vector<double> weight;  // sums to 1 per bone vertex
};

SkinToBoneWarp make_warp(const std::vector<Vec3>& bone, const std::vector<Vec3>& skin, double sigma) {
  SkinToBoneWarp w;
  w.start.push_back(0);
  const double inv2s2 = 1.0 / (2 * sigma * sigma);
  std::vector<double> dist(skin.size());
  for (const Vec3& b : bone) {
    double dmin = 1e300;
    for (size_t k = 0; k < skin.size(); ++k) dmin = std::min(dmin, dist[k] = (skin[k] - b).norm());
    double total = 0;
    size_t first = w.skin.size();
    for (size_t k = 0; k < skin.size(); ++k) {
      double x = std::exp(-(dist[k] - dmin) * (dist[k] - dmin) * inv2s2);
      if (x < 1e-4) continue;
      w.skin.push_back(static_cast<int>(k));
      w.weight.push_back(x);
      total += x;
    }
    for (size_t k = first; k < w.weight.size(); ++k) w.weight[k] /= total;
    w.start.push_back(static_cast<int>(w.skin.size()));
  }
  return w;
}

// The direction in which each skin vertex moves when its soft tissue thickens or thins: away
// from the nearest bone point, smoothed over the skin. The skin's own normal turns by 180
// degrees across the mouth slit and the lids' margins, so offsets along it drive the two lips
// (or lids) through each other; the bone-to-skin direction is the tissue's own, and the smoothing
// takes out its jumps where the nearest bone point changes (skull to jaw).
//   V  #V mean skin positions, F its faces
// Returns #V unit directions.
std::vector<Vec3> thickness_directions(const std::vector<Vec3>& V, const std::vector<std::vector<int>>& F,
                                       const TriangleBvh& bone) {
  const std::vector<Vec3> normal = vertex_normals(V, F);
  std::vector<Vec3> u(V.size());
  for (size_t v = 0; v < V.size(); ++v) {
    const Vec3 away = V[v] - bone.closest(V[v]).point;
    u[v] = away.norm() > 1e-9 ? Vec3(away.normalized()) : normal[v];
  }
  std::vector<std::vector<int>> adjacent(V.size());
  for (const auto& f : F)
    for (size_t k = 0; k < f.size(); ++k) {
      adjacent[f[k]].push_back(f[(k + 1) % f.size()]);
      adjacent[f[(k + 1) % f.size()]].push_back(f[k]);
    }
  for (int sweep = 0; sweep < kThicknessDirectionSweeps; ++sweep) {
    std::vector<Vec3> next(u.size());
    for (size_t v = 0; v < u.size(); ++v) {
      Vec3 sum = u[v];
      for (int w : adjacent[v]) sum += u[w];
      next[v] = sum.norm() > 1e-9 ? Vec3(sum.normalized()) : u[v];
    }
    u = std::move(next);
  }
  return u;
}

// The template's helpers moved onto the mean head: each by the similarity that best carries its
// anchors (the skin vertices nearest to it) from the template skin to the mean, so that the eyes
// stay behind the mean's eyelids. The teeth and tongue, which the bones carry, are then moved
// straight back (-z) until every vertex lies kHelperDepthMm inside the closed skin: the
// similarity of the lips' anchors left the lower incisors' tips 0.8 mm through the skin under
// the lower lip of the default model's mean face, where every render showed them.
std::vector<HelperMesh> helpers_on(const MakeHumanHead& head, const std::vector<Vec3>& mean) {
  constexpr double kHelperDepthMm = 1.0;
  std::vector<HelperMesh> out = head.helpers;
  const int nv = static_cast<int>(head.skin.V.size());
  const ClosedSkin skin(mean, head.skin.F);
  for (HelperMesh& h : out) {
    const std::vector<int> anchors = nearest_skin_vertices(head.skin.V, nv, h.V, kHelperAnchorCount);
    h.V = transformed(similarity_fit(gather(head.skin.V, anchors), gather(mean, anchors)), h.V);
    if (h.bone == kFollowsSkin) continue;
    for (int round = 0; round < 10; ++round) {  // the surface is not square to z: a few rounds
      double need = 0;
      for (const Vec3& p : h.V) need = std::max(need, kHelperDepthMm - skin.signed_depth(p));
      if (need <= 1e-6) break;
      for (Vec3& p : h.V) p.z() -= need;
    }
  }
  return out;
}

// "u v" per line, 6 decimals (a millionth of the texture).
std::string uv_text(const std::vector<Vec2>& uv) {
  std::string s;
  char buf[64];
  for (const Vec2& t : uv) {
    std::snprintf(buf, sizeof buf, "%.6f %.6f\n", t.x() + 0.0, t.y() + 0.0);
    s += buf;
  }
  return s;
}

}  // namespace

Result<nlohmann::json> load_corpus_config(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return fail(path.string() + ": cannot open corpus configuration");
  nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return fail(path.string() + ": not valid JSON");
  for (const char* key : {"detail_groups", "detail_sigma", "labels", "bmi_targets", "soft_tissue_thickness",
                          "published_thickness_mm", "bone_warp_sigma_mm"})
    if (!j.contains(key)) return fail(path.string() + ": missing key '" + key + "'");
  return j;
}

Result<Corpus> build_corpus(const CorpusOptions& opt) {
  if (opt.subjects <= 0) return fail("--subjects must be at least 1 (got " + std::to_string(opt.subjects) + ")");
  if (!(opt.ict_identity_sd >= 0 && opt.ict_identity_sd <= 3))
    return fail("--ict-identity must be between 0 and 3 (got " + std::to_string(opt.ict_identity_sd) + ")");
  std::error_code ec;
  if (!std::filesystem::is_directory(opt.data_dir, ec))
    return fail("data directory " + opt.data_dir.string() + " does not exist");
  std::mutex progress_mutex;
  auto report = [&](const std::string& stage, int done, int total) {
    if (!opt.progress) return;
    std::lock_guard<std::mutex> lock(progress_mutex);
    opt.progress(stage, done, total);
  };
  try {
    report("cropping the MakeHuman head", 0, 1);
    auto head = crop_makehuman_head(opt.data_dir);
    if (!head) return fail(head.error());
    report("cropping the MakeHuman head", 1, 1);
    report("loading morph targets", 0, 1);
    auto cat = load_catalog(opt.data_dir, *head, opt.config);
    if (!cat) return fail(cat.error());
    report("loading morph targets", 1, 1);
    // The whole character around the head (optional data: without the rig, models export the
    // head alone).
    CharacterRig character;
    if (std::filesystem::exists(opt.data_dir / "makehuman/rigs/default.mhskel", ec)) {
      report("loading the MakeHuman character", 0, 1);
      auto rig = load_makehuman_character(opt.data_dir, *head, opt.config);
      if (!rig) return fail(rig.error());
      character = std::move(*rig);
      report("loading the MakeHuman character", 1, 1);
    }
    auto bones = load_artisynth_bones(opt.data_dir);
    if (!bones) return fail(bones.error());

    const int S = opt.subjects;
    const size_t nv = head->skin.V.size();
    Corpus c;
    c.character = std::move(character);
    // Landmarks are found on the symmetric MakeHuman base head (robust for any subject count) and
    // used by index on the mean head: for the ICT face's correspondence and the bones.
    auto landmarks = find_skin_landmarks(head->skin);
    if (!landmarks) return fail(landmarks.error());
    // The ICT face's correspondence with the template skin (optional data: without DATA/ict the
    // corpus has no expressions, and --ict-identity is refused).
    std::optional<IctFace> ict;
    if (std::filesystem::exists(opt.data_dir / "ict" / "model.json", ec)) {
      report("registering the ICT face", 0, 1);
      auto loaded = load_ict_face(opt.data_dir / "ict", opt.ict_identity_sd > 0);
      if (!loaded) return fail(loaded.error());
      auto corr = register_ict(*loaded, head->skin, *landmarks);
      if (!corr) return fail(corr.error());
      ict = std::move(*loaded);
      c.ict = std::move(*corr);
      c.has_ict = true;
      report("registering the ICT face", 1, 1);
    } else if (opt.ict_identity_sd > 0) {
      return fail("--ict-identity: " + (opt.data_dir / "ict" / "model.json").string() + " does not exist");
    }
    c.ict_identity_sd = opt.ict_identity_sd;
    c.seed = opt.seed;
    c.data_dir = opt.data_dir;
    c.removed_interior = head->removed_interior;
    c.face_F = head->skin.F;
    for (const auto& t : cat->targets) c.target_names.push_back(t.name);
    if (opt.ict_identity_sd > 0)
      for (size_t k = 0; k < ict->identity.size(); ++k) c.target_names.push_back("ict-identity-" + std::to_string(k));
    c.draws.resize(S);
    c.face.resize(S);
    std::vector<std::vector<Vec3>> bone_driven(S);

    // Skin of each subject: base + sum of weighted targets; the bone-driven skin uses only the
    // targets that move bone. Both are then put in the template's frame by the rigid motion
    // that best aligns the full skin (head pose and placement are not shape).
    std::atomic<int> done{0};
    parallel_for(S, opt.threads, [&](int s) {
      SubjectDraw d = draw_subject(*cat, opt.seed, s);
      std::vector<Vec3> full = head->skin.V, bd = head->skin.V;
      // A measured identity on top of the labelled targets. The ICT modes change the face's
      // shape as scans of different people do, bone and soft tissue together, so they count as
      // bone-driven: the bones below follow them as they follow the macro targets.
      if (opt.ict_identity_sd > 0) {
        const int K = static_cast<int>(ict->identity.size());
        const std::vector<double> w = draw_identity_weights(opt.seed, s, K, opt.ict_identity_sd);
        std::vector<Vec3> sum(ict->skin.V.size(), Vec3::Zero());
        for (int k = 0; k < K; ++k)
          for (size_t v = 0; v < sum.size(); ++v) sum[v] += w[k] * ict->identity[k][v];
        const std::vector<Vec3> id = skin_offsets(c.ict, sum);
        for (size_t v = 0; v < nv; ++v) {
          full[v] += id[v];
          bd[v] += id[v];
        }
        d.weights.insert(d.weights.end(), w.begin(), w.end());
      }
      for (size_t t = 0; t < cat->targets.size(); ++t) {
        double w = d.weights[t];
        if (w == 0 || !cat->targets[t].touches_crop) continue;
        const auto& D = cat->targets[t].delta;
        for (size_t v = 0; v < nv; ++v) full[v] += w * D[v];
        if (cat->bone_driven[t])
          for (size_t v = 0; v < nv; ++v) bd[v] += w * D[v];
      }
      Eigen::Matrix3d R;
      Vec3 tr;
      rigid_align(full, head->skin.V, &R, &tr);
      for (size_t v = 0; v < nv; ++v) {
        full[v] = R * full[v] + tr;
        bd[v] = R * bd[v] + tr;
      }
      c.draws[s] = std::move(d);
      c.face[s] = std::move(full);
      bone_driven[s] = std::move(bd);
      report("composing skins", ++done, S);
    });

    Mesh mean{std::vector<Vec3>(nv, Vec3::Zero()), head->skin.F};
    std::vector<Vec3> mean_bd(nv, Vec3::Zero());
    for (int s = 0; s < S; ++s)
      for (size_t v = 0; v < nv; ++v) {
        mean.V[v] += c.face[s][v] / S;
        mean_bd[v] += bone_driven[s][v] / S;
      }

    c.face_uv = head->uv;
    c.helpers = helpers_on(*head, mean.V);
    if (ict) {
      report("transferring the ICT expressions", 0, 1);
      std::vector<std::vector<Vec3>> mapped;
      auto shapes = transfer_expressions(*ict, c.ict, mean.V, &mapped);
      if (!shapes) return fail(shapes.error());
      for (size_t e = 0; e < shapes->size(); ++e) {
        double sq = 0;
        for (size_t v = 0; v < nv; ++v) sq += ((*shapes)[e][v] - mapped[e][v]).squaredNorm();
        c.expression_vs_mapped_rms_mm.push_back(std::sqrt(sq / nv));
        c.expressions.push_back({ict->expression_names[e], std::move((*shapes)[e])});
      }
      report("transferring the ICT expressions", 1, 1);
    }

    report("registering the bones to the mean head", 0, 1);
    std::map<std::string, double> published;
    for (const auto& [k, v] : opt.config.at("published_thickness_mm").items())
      if (v.is_number()) published[k] = v.get<double>();
    std::map<std::string, double> placement = published;
    if (opt.config.contains("registration_only_thickness_mm"))
      for (const auto& [k, v] : opt.config.at("registration_only_thickness_mm").items())
        if (v.is_number()) placement[k] = v.get<double>();
    auto reg = register_bones(&*bones, mean, &*landmarks, placement,
                              opt.config.value("registration_rbf_sigma_mm", 18.0), opt.threads);
    if (!reg) return fail(reg.error());
    report("registering the bones to the mean head", 1, 1);
    c.landmarks = *landmarks;
    c.registration = *reg;
    c.skull_F = bones->skull.F;
    c.jaw_F = bones->jaw.F;
    c.cranium_vertices = bones->cranium_vertices;
    c.maxilla_vertices = bones->maxilla_vertices;
    c.frontal_vertices = bones->frontal_vertices;
    c.completion_icp_rms_mm = bones->completion_icp_rms_mm;

    // Template soft-tissue thickness t0 at each skin vertex, used to thicken or thin the soft
    // tissue with BMI, sex and age along the skin normal (bone stays).
    std::vector<Vec3> BV;
    std::vector<Triangle> BT;
    bone_soup(bones->skull, bones->jaw, &BV, &BT);
    TriangleBvh bone_bvh(BV, BT);
    const std::vector<Vec3> N = thickness_directions(mean.V, mean.F, bone_bvh);
    const auto& TH = opt.config.at("soft_tissue_thickness");
    const double cap = TH.at("cap_mm").get<double>();
    const double max_compression = TH.value("max_compression", 0.5);
    const double max_thickening = TH.value("max_thickening", 1.0);
    std::vector<double> t0_mm(nv), t_eff(nv);
    for (size_t v = 0; v < nv; ++v) {
      double t0 = t0_mm[v] = bone_bvh.closest(mean.V[v]).distance;
      // Full effect up to the cap, fading to none at 1.5 x cap (nose tip, ears: no bone).
      double ramp = std::clamp((1.5 * cap - t0) / (0.5 * cap), 0.0, 1.0);
      t_eff[v] = t0 * ramp;
    }
    c.thickness_basis.resize(nv);
    for (size_t v = 0; v < nv; ++v) c.thickness_basis[v] = N[v] * t_eff[v];

    report("warping bones", 0, S);
    const SkinToBoneWarp warp = make_warp(BV, mean.V, opt.config.at("bone_warp_sigma_mm").get<double>());
    const size_t nskull = bones->skull.V.size();
    c.skull.resize(S);
    c.jaw.resize(S);
    c.pushed.assign(S, 0);
    c.relaxed.assign(S, {});
    const std::vector<Triangle> face_T = triangulate(head->skin.F);
    done = 0;
    parallel_for(S, opt.threads, [&](int s) {
      // Soft-tissue targets may not squeeze the tissue below (1 - max_compression) of its
      // mean-head thickness (a slider that pulls skin in is stopped by the bone under it), nor
      // thicken it beyond (1 + max_thickening).
      const double f = c.draws[s].thickness_factor;
      for (size_t v = 0; v < nv; ++v) {
        double outward = (c.face[s][v] - bone_driven[s][v]).dot(N[v]);
        double lo = -max_compression * t0_mm[v], hi = max_thickening * t0_mm[v];
        if (t0_mm[v] < 1.5 * cap) c.face[s][v] += N[v] * (std::clamp(outward, lo, hi) - outward);
        c.face[s][v] += N[v] * (t_eff[v] * f);
      }
      // Last, the folds the targets and the thickness offsets left are relaxed out against
      // the mean of the composed skins (fold_relaxation.h): the skin is final from here on.
      c.relaxed[s] = relax_folds(face_T, mean.V, &c.face[s]);
      std::vector<Vec3> delta(nv);
      for (size_t v = 0; v < nv; ++v) delta[v] = bone_driven[s][v] - mean_bd[v];
      std::vector<Vec3> B(BV.size());
      for (size_t b = 0; b < BV.size(); ++b) {
        Vec3 d = Vec3::Zero();
        for (int k = warp.start[b]; k < warp.start[b + 1]; ++k) d += warp.weight[k] * delta[warp.skin[k]];
        B[b] = BV[b] + d;
      }
      // Where a subject's soft tissue ends up thinner than the bone warp allows for, bone
      // would show through; the same smooth push as the template's keeps it 1 mm behind the
      // skin. The count is reported per subject (report.json, bone_vertices_pushed).
      const ClosedSkin closed(c.face[s], c.face_F);
      std::vector<Vec3> skull(B.begin(), B.begin() + nskull), jaw(B.begin() + nskull, B.end());
      c.pushed[s] =
          push_behind_skin(&skull, closed, kSubjectClearanceMm) + push_behind_skin(&jaw, closed, kSubjectClearanceMm);
      c.skull[s] = std::move(skull);
      c.jaw[s] = std::move(jaw);
      report("warping bones", ++done, S);
    });
    return c;
  } catch (const nlohmann::json::exception& e) { return fail(std::string("corpus configuration: ") + e.what()); }
}

Status write_corpus(const Corpus& c, const nlohmann::json& report, const std::filesystem::path& out, bool replace,
                    const Progress& progress) {
  auto staged = StagedDirectory::create(out, replace);
  if (!staged) return fail(staged.error());
  const auto& dir = staged->path();
  const int S = static_cast<int>(c.draws.size());
  auto put = [&](const std::filesystem::path& p, const std::string& text) -> Status {
    std::ofstream f(p, std::ios::binary);
    f << text;
    f.close();
    if (!f) return fail("cannot write " + (out / std::filesystem::relative(p, dir)).string());
    return Ok{};
  };

  std::ostringstream csv;
  csv << "id,age,gender,ethnicity,bmi,african,asian,caucasian,gender_value,thickness_factor\n";
  char buf[256];
  for (const auto& d : c.draws) {
    const auto& l = d.labels;
    std::snprintf(buf, sizeof buf, "%s,%.2f,%s,%s,%.2f,%.4f,%.4f,%.4f,%.4f,%.5f\n", l.id.c_str(), l.age,
                  l.male ? "male" : "female", ethnicity_name(l.dominant), l.bmi, l.ethnic[0], l.ethnic[1], l.ethnic[2],
                  l.gender, d.thickness_factor);
    csv << buf;
  }
  if (auto st = put(dir / "subjects.csv", csv.str()); !st) return st;

  // The generator's ground truth: every target weight of every subject.
  std::ostringstream tcsv;
  tcsv << "id";
  for (const auto& n : c.target_names) tcsv << ',' << n;
  tcsv << '\n';
  for (const auto& d : c.draws) {
    tcsv << d.labels.id;
    for (double w : d.weights) {
      std::snprintf(buf, sizeof buf, ",%.5f", w);
      tcsv << buf;
    }
    tcsv << '\n';
  }
  if (auto st = put(dir / "targets.csv", tcsv.str()); !st) return st;

  const int nf = static_cast<int>(c.face.front().size());
  const int ns = static_cast<int>(c.skull.front().size());
  const int nj = static_cast<int>(c.jaw.front().size());
  for (int s = 0; s < S; ++s) {
    const auto sub = dir / c.draws[s].labels.id;
    std::error_code ec;
    std::filesystem::create_directory(sub, ec);
    if (ec) return fail("cannot create " + (out / c.draws[s].labels.id).string() + ": " + ec.message());
    const std::string who = "facesculpt stand-in corpus, subject " + c.draws[s].labels.id + ", mm";
    if (auto st = put(sub / "face.obj", obj_text({c.face[s], c.face_F}, who + ", skin")); !st) return st;
    if (auto st = put(sub / "skull.obj", obj_text({c.skull[s], c.skull_F}, who + ", skull (cranium + maxilla)")); !st)
      return st;
    if (auto st = put(sub / "jaw.obj", obj_text({c.jaw[s], c.jaw_F}, who + ", mandible")); !st) return st;
    if (progress) progress("writing subjects", s + 1, S);
  }

  // The template's texture coordinates and helpers (optional in the format: docs/corpus.md).
  nlohmann::ordered_json helpers = nlohmann::ordered_json::array();
  if (!c.face_uv.empty())
    if (auto st = put(dir / "face_uv.txt", uv_text(c.face_uv)); !st) return st;
  if (!c.helpers.empty()) {
    std::error_code ec;
    std::filesystem::create_directory(dir / "helpers", ec);
    if (ec) return fail("cannot create " + (out / "helpers").string() + ": " + ec.message());
  }
  for (const HelperMesh& h : c.helpers) {
    const std::string mesh = "helpers/" + h.name + ".obj", uv = "helpers/" + h.name + "_uv.txt";
    if (auto st =
            put(dir / mesh, obj_text({h.V, h.F}, "facesculpt stand-in corpus, " + h.name + " at the mean head, mm"));
        !st)
      return st;
    if (auto st = put(dir / uv, uv_text(h.uv)); !st) return st;
    helpers.push_back({{"name", h.name},
                       {"mesh", mesh},
                       {"uv", uv},
                       {"follows", h.bone == kFollowsJaw     ? "jaw"
                                   : h.bone == kFollowsSkull ? "skull"
                                                             : "skin"}});
  }

  if (c.has_ict) {
    if (auto st = write_png(dir / "ict_overlay.png", correspondence_picture(c.ict, c.face_F)); !st) return st;
    if (auto st = put(dir / "ict_map.txt", correspondence_text(c.ict)); !st) return st;
  }
  if (!c.character.empty())
    if (auto st = write_character(dir, c.character); !st) return st;
  if (!c.expressions.empty())
    if (auto st =
            put(dir / "expressions.txt",
                expressions_text(c.expressions,
                                 "facesculpt stand-in corpus: the ICT expressions at weight 1 on the mean head, mm"));
        !st)
      return st;

  nlohmann::ordered_json j;
  j["format"] = "facesculpt-corpus";
  j["format_version"] = 1;
  j["subjects"] = S;
  j["units"] = "mm";
  j["frame"] = {{"up", "+Y"}, {"forward", "+Z"}, {"left_of_subject", "+X"}};
  auto part = [](int nv, const std::vector<std::vector<int>>& F) {
    char h[32];
    std::snprintf(h, sizeof h, "%016llx", static_cast<unsigned long long>(topology_hash(nv, F)));
    return nlohmann::ordered_json{{"vertices", nv}, {"faces", F.size()}, {"topology_hash", h}};
  };
  j["parts"] = {{"face", part(nf, c.face_F)}, {"skull", part(ns, c.skull_F)}, {"jaw", part(nj, c.jaw_F)}};
  j["parts"]["skull"]["pieces"] = {{"artisynth_cranium", c.cranium_vertices},
                                   {"artisynth_maxilla_without_teeth", c.maxilla_vertices},
                                   {"odedstein_frontal_completion", c.frontal_vertices}};
  uint64_t combined =
      topology_hash(nf, c.face_F) ^ (topology_hash(ns, c.skull_F) * 31) ^ (topology_hash(nj, c.jaw_F) * 1009);
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(combined));
  j["topology_hash"] = buf;
  nlohmann::ordered_json lm = nlohmann::ordered_json::object();
  for (const auto& l : c.landmarks) lm[l.name] = l.vertex;
  j["landmarks"] = lm;
  if (!c.face_uv.empty()) j["face_uv"] = "face_uv.txt";
  if (!c.helpers.empty()) j["helpers"] = helpers;
  if (!c.expressions.empty()) j["expressions"] = "expressions.txt";
  if (!c.character.empty()) j["character"] = "character/rig.json";
  j["labels"] = {{"file", "subjects.csv"},
                 {"columns",
                  {"id", "age", "gender", "ethnicity", "bmi", "african", "asian", "caucasian", "gender_value",
                   "thickness_factor"}}};
  j["generator"] = {
      {"kind", "stand-in (MakeHuman hm08 head + ArtiSynth bones)"},
      {"seed", c.seed},
      {"targets_file", "targets.csv"},
      {"mouth_interior_vertices_removed", c.removed_interior},
      {"bone_registration",
       {{"pitch_deg", c.registration.pitch_deg},
        {"translation_mm",
         {c.registration.translation.x(), c.registration.translation.y(), c.registration.translation.z()}},
        {"scale", {c.registration.scale.x(), c.registration.scale.y(), c.registration.scale.z()}},
        {"jaw_pitch_deg", c.registration.jaw_pitch_deg},
        {"jaw_translation_mm", {0.0, c.registration.jaw_translation.y(), c.registration.jaw_translation.z()}},
        {"frontal_completion_icp_rms_mm", c.completion_icp_rms_mm},
        {"template_vertices_pushed_behind_skin", c.registration.pushed_vertices}}}};
  nlohmann::ordered_json fits = nlohmann::ordered_json::object();
  for (const auto& f : c.registration.fits)
    fits[f.name] = {{"target_mm", f.published_mm},
                    {"after_rigid_mm", f.rigid_mm},
                    {"after_smooth_mm", f.smooth_mm},
                    {"final_mm", f.final_mm}};
  j["generator"]["bone_registration"]["template_landmark_depths"] = fits;
  if (c.has_ict) {
    nlohmann::ordered_json vs = nlohmann::ordered_json::object();
    for (size_t e = 0; e < c.expressions.size(); ++e) vs[c.expressions[e].name] = c.expression_vs_mapped_rms_mm[e];
    j["generator"]["ict"] = {{"identity_sd", c.ict_identity_sd},
                             {"identity_modes", c.ict_identity_sd > 0 ? 100 : 0},
                             {"similarity_scale", c.ict.scale},
                             {"similarity_landmark_rms_mm", c.ict.similarity_rms_mm},
                             {"fit_rms_mm", c.ict.fit_rms_mm},
                             {"fit_max_mm", c.ict.fit_max_mm},
                             {"fit_vertices", c.ict.fit_vertices},
                             {"landmark_rms_mm", c.ict.landmark_rms_mm},
                             {"expression_transfer_vs_mapped_rms_mm", vs}};
  }
  // The sources' notices travel with what is made from them (ArtiSynth's licence asks for it).
  std::error_code ec;
  std::filesystem::create_directory(dir / "licenses", ec);
  const std::pair<const char*, const char*> notices[] = {{"makehuman/LICENSE.ASSETS.md", "makehuman-CC0.md"},
                                                         {"bones/artisynth/LICENSE", "artisynth-LICENSE.txt"},
                                                         {"bones/odedstein/README.md", "odedstein-skull-CC-BY-3.0.md"},
                                                         {"ict/LICENSE", "ict-facekit-MIT.txt"}};
  for (const auto& [from, to] : notices) {
    if (!c.has_ict && std::string(to).rfind("ict", 0) == 0) continue;
    std::filesystem::copy_file(c.data_dir / from, dir / "licenses" / to, ec);
    if (ec) return fail("cannot copy the licence notice " + (c.data_dir / from).string() + ": " + ec.message());
  }
  j["licenses"] = {"licenses/makehuman-CC0.md", "licenses/artisynth-LICENSE.txt",
                   "licenses/odedstein-skull-CC-BY-3.0.md"};
  if (c.has_ict) j["licenses"].push_back("licenses/ict-facekit-MIT.txt");
  std::string corpus_json = j.dump(2) + "\n";
  if (auto st = put(dir / "corpus.json", corpus_json); !st) return st;
  if (auto st = put(dir / "report.json", report.dump(2) + "\n"); !st) return st;
  return staged->commit();
}

}  // namespace facesculpt

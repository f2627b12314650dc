#include "corpus/subject_draw.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>

namespace facesculpt {
namespace {

// SplitMix64: a tiny generator whose output is fixed by its seed on every platform
// (std::normal_distribution is not), so corpora are byte-identical everywhere.
class Rng {
 public:
  explicit Rng(uint64_t seed) : s_(seed) {}
  uint64_t next() {
    uint64_t z = (s_ += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }
  double uniform() { return (next() >> 11) * (1.0 / 9007199254740992.0); }  // [0, 1)
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  double normal() {  // Box-Muller
    double u = std::max(uniform(), 1e-300), v = uniform();
    return std::sqrt(-2 * std::log(u)) * std::cos(2 * M_PI * v);
  }

 private:
  uint64_t s_;
};

bool contains(const nlohmann::json& list, const std::string& s) {
  for (const auto& x : list)
    if (x.get<std::string>() == s) return true;
  return false;
}

// "l-cheek-bones" -> "cheek-bones"; other names unchanged.
std::string strip_side(const std::string& s) {
  if (s.rfind("l-", 0) == 0 || s.rfind("r-", 0) == 0) return s.substr(2);
  return s;
}

// Splits a target into the similarity transform (scale, rotation, translation) that best
// explains it over the crop (Umeyama) and the remaining deformation.
void split_similarity(const std::vector<Vec3>& V, const MorphTarget& t, MorphTarget* sim, MorphTarget* rest) {
  const size_t n = V.size();
  Eigen::Matrix3Xd P(3, n), Q(3, n);
  for (size_t v = 0; v < n; ++v) {
    P.col(v) = V[v];
    Q.col(v) = V[v] + t.delta[v];
  }
  Eigen::Matrix4d T = Eigen::umeyama(P, Q, true);
  *sim = t;
  *rest = t;
  sim->name += "#similarity";
  rest->name += "#shape";
  for (size_t v = 0; v < n; ++v) {
    Vec3 moved = T.topLeftCorner<3, 3>() * V[v] + T.topRightCorner<3, 1>();
    sim->delta[v] = moved - V[v];
    rest->delta[v] = t.delta[v] - sim->delta[v];
  }
}

}  // namespace

const char* ethnicity_name(int e) {
  static const char* names[] = {"african", "asian", "caucasian"};
  return names[e];
}

Result<TargetCatalog> load_catalog(const std::filesystem::path& data_dir, const MakeHumanHead& head,
                                   const nlohmann::json& config) {
  TargetCatalog cat;
  cat.config = config;
  std::map<std::string, int> index;
  auto add = [&](const std::string& name, bool bone) -> Result<int> {
    auto it = index.find(name);
    if (it != index.end()) return it->second;
    auto t = load_crop_target(data_dir, name, head);
    if (!t) return fail(t.error());
    int id = static_cast<int>(cat.targets.size());
    cat.targets.push_back(std::move(*t));
    cat.bone_driven.push_back(bone);
    index[name] = id;
    return id;
  };

  // Macro targets: sex, age and ethnicity shape the skull as much as the skin, so they are
  // bone-driven; the universal body-weight targets are soft tissue.
  const char* ages[] = {"baby", "child", "young", "old"};
  const char* genders[] = {"female", "male"};
  const char* weights[] = {"minweight", "averageweight", "maxweight"};
  for (int e = 0; e < 3; ++e)
    for (int g = 0; g < 2; ++g)
      for (int a = 0; a < 4; ++a) {
        auto id = add(std::string("macrodetails/") + ethnicity_name(e) + "-" + genders[g] + "-" + ages[a], true);
        if (!id) return fail(id.error());
        cat.macro[e][g][a] = *id;
      }
  // The universal (body weight) targets also move and scale the whole head with the body;
  // that similarity part is placement and size, so it moves bone; the rest is soft tissue.
  for (int g = 0; g < 2; ++g)
    for (int a = 0; a < 4; ++a)
      for (int w = 0; w < 3; ++w) {
        std::string name =
            std::string("macrodetails/universal-") + genders[g] + "-" + ages[a] + "-averagemuscle-" + weights[w];
        auto t = load_crop_target(data_dir, name, head);
        if (!t) return fail(t.error());
        MorphTarget sim, rest;
        split_similarity(head.skin.V, *t, &sim, &rest);
        cat.universal[g][a][w] = {static_cast<int>(cat.targets.size()), static_cast<int>(cat.targets.size()) + 1};
        cat.targets.push_back(std::move(sim));
        cat.bone_driven.push_back(true);
        cat.targets.push_back(std::move(rest));
        cat.bone_driven.push_back(false);
      }

  // Face-detail sliders, from MakeHuman's own modifier list.
  const auto mod_path = data_dir / "makehuman/modifiers/modeling_modifiers.json";
  std::ifstream in(mod_path);
  if (!in) return fail(mod_path.string() + ": cannot open file");
  nlohmann::json mods = nlohmann::json::parse(in, nullptr, false);
  if (mods.is_discarded() || !mods.is_array())
    return fail(mod_path.string() + ": not a valid modifier list (JSON parse error)");
  const auto& groups = config.at("detail_groups");
  const auto& skip = config.at("skip_modifiers");
  const auto& bone = config.at("bone_driven_modifiers");
  std::map<std::string, const nlohmann::json*> bmi_mods;
  for (const auto& b : config.at("bmi_targets").at("targets")) bmi_mods[b.at("modifier").get<std::string>()] = &b;
  for (const auto& g : mods) {
    if (!g.contains("group") || !g.contains("modifiers")) continue;
    std::string group = g["group"].get<std::string>();
    if (!contains(groups, group)) continue;
    for (const auto& m : g["modifiers"]) {
      if (!m.contains("target")) continue;
      std::string name = m["target"].get<std::string>();
      bool is_bmi = bmi_mods.count(name) > 0;
      if (!is_bmi && contains(skip, strip_side(name))) continue;
      Slider s;
      s.name = group + "/" + name;
      s.bone_driven = contains(bone, strip_side(name));
      if (m.contains("min")) {
        std::string lo = m["min"].get<std::string>(), hi = m["max"].get<std::string>();
        s.pair_key = strip_side(name) + ":" + lo + "/" + hi;
        auto a = add(group + "/" + name + "-" + lo, s.bone_driven);
        auto b = add(group + "/" + name + "-" + hi, s.bone_driven);
        if (!a) return fail(a.error());
        if (!b) return fail(b.error());
        s.lo = *a;
        s.hi = *b;
        s.name += ":" + lo + "/" + hi;
      } else {
        s.pair_key = strip_side(name);
        auto a = add(group + "/" + name, s.bone_driven);
        if (!a) return fail(a.error());
        s.hi = *a;
      }
      if (is_bmi) {
        const auto& b = *bmi_mods[name];
        cat.bmi_gain.push_back({static_cast<int>(cat.bmi_sliders.size()), b.at("above_per_unit").get<double>(),
                                b.at("below_per_unit").get<double>()});
        cat.bmi_sliders.push_back(s);
      } else {
        cat.detail.push_back(s);
      }
    }
  }
  if (cat.detail.empty()) return fail(mod_path.string() + ": no face-detail modifiers found");

  // Asymmetry targets (one weight each, drawn independently per side).
  const auto asym_dir = data_dir / "makehuman/targets/asym";
  std::vector<std::string> asym_names;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(asym_dir, ec))
    if (e.path().extension() == ".target") asym_names.push_back(e.path().stem().string());
  if (ec) return fail(asym_dir.string() + ": cannot list directory");
  std::sort(asym_names.begin(), asym_names.end());  // directory order is not deterministic
  for (const auto& n : asym_names) {
    bool b = false;
    for (const auto& p : config.at("asymmetry").at("bone_driven_prefixes"))
      b = b || n.rfind(p.get<std::string>(), 0) == 0;
    auto id = add("asym/" + n, b);
    if (!id) return fail(id.error());
    cat.asymmetry.push_back(*id);
  }
  return cat;
}

void add_macro_weights(const TargetCatalog& cat, const SubjectLabels& s, std::vector<double>* weights) {
  std::vector<double>& W = *weights;
  // Macro mix, as MakeHuman does it: ethnic x gender x age (x weight for universal targets).
  auto aw = makehuman_age_weights(makehuman_age_parameter(s.age));
  const double gw[2] = {1 - s.gender, s.gender};
  const auto& B = cat.config.at("bmi_targets");
  const double ref = B.at("reference_bmi").get<double>();
  double w = std::clamp(0.5 + B.at("universal_weight_per_unit").get<double>() * (s.bmi - ref), 0.0, 1.0);
  const std::array<double, 3> ww = makehuman_body_weight_weights(w);
  for (int g = 0; g < 2; ++g)
    for (int a = 0; a < 4; ++a) {
      for (int e = 0; e < 3; ++e) W[cat.macro[e][g][a]] += s.ethnic[e] * gw[g] * aw[a];
      for (int k = 0; k < 3; ++k)
        for (int part : cat.universal[g][a][k]) W[part] += gw[g] * aw[a] * ww[k];
    }
}

void add_bmi_weights(const TargetCatalog& cat, const SubjectLabels& s, std::vector<double>* weights) {
  std::vector<double>& W = *weights;
  const double ref = cat.config.at("bmi_targets").at("reference_bmi").get<double>();
  // BMI drives the fat and volume targets (soft tissue only).
  for (const auto& g : cat.bmi_gain) {
    const Slider& sl = cat.bmi_sliders[g.slider];
    double v = s.bmi >= ref ? g.above * (s.bmi - ref) : -g.below * (ref - s.bmi);
    v = std::clamp(v, -1.0, 1.0);
    if (v >= 0) W[sl.hi] += v;
    else if (sl.lo >= 0) W[sl.lo] += -v;
  }
}

SubjectDraw draw_subject(const TargetCatalog& cat, uint64_t seed, int index) {
  Rng rng(seed * 0x100000001b3ull + static_cast<uint64_t>(index) * 0x9e3779b97f4a7c15ull + 1);
  const auto& L = cat.config.at("labels");
  SubjectDraw d;
  d.weights.assign(cat.targets.size(), 0.0);
  SubjectLabels& s = d.labels;
  char id[16];
  std::snprintf(id, sizeof id, "s%04d", index + 1);
  s.id = id;

  // Balanced by construction: gender alternates, ethnicity cycles every two subjects.
  s.male = index % 2 == 1;
  s.dominant = (index / 2) % 3;
  double jitter = L.at("gender_jitter").get<double>() * rng.uniform();
  s.gender = s.male ? 1 - jitter : jitter;
  s.age = rng.uniform(L.at("age_min").get<double>(), L.at("age_max").get<double>());
  double bmi_min = L.at("bmi_min").get<double>(), bmi_max = L.at("bmi_max").get<double>();
  do {
    s.bmi = L.at("bmi_mean").get<double>() + L.at("bmi_sd").get<double>() * rng.normal();
  } while (s.bmi < bmi_min || s.bmi > bmi_max);
  double dom = rng.uniform(L.at("dominant_ethnic_weight_min").get<double>(), 1.0);
  double split = rng.uniform();
  for (int e = 0, k = 0; e < 3; ++e) {
    if (e == s.dominant) s.ethnic[e] = dom;
    else s.ethnic[e] = (1 - dom) * (k++ == 0 ? split : 1 - split);
  }

  add_macro_weights(cat, s, &d.weights);

  // Face detail: one value per slider, shared by left/right pairs, plus a little asymmetry.
  const double sigma = cat.config.at("detail_sigma").get<double>();
  const double pair_asym = cat.config.at("pair_asymmetry_sigma").get<double>();
  std::map<std::string, double> shared;
  for (const Slider& sl : cat.detail) {
    double v;
    auto it = shared.find(sl.pair_key);
    if (it == shared.end()) {
      v = sigma * rng.normal();
      shared[sl.pair_key] = v;
    } else {
      v = it->second;
    }
    v += pair_asym * rng.normal();
    if (sl.lo < 0) {
      d.weights[sl.hi] += std::clamp(v, 0.0, 1.0);
    } else {
      v = std::clamp(v, -1.0, 1.0);
      d.weights[v < 0 ? sl.lo : sl.hi] += std::abs(v);
    }
  }
  const double asym_sigma = cat.config.at("asymmetry").at("sigma").get<double>();
  for (int t : cat.asymmetry) d.weights[t] += std::clamp(std::abs(asym_sigma * rng.normal()), 0.0, 1.0);

  add_bmi_weights(cat, s, &d.weights);

  const auto& T = cat.config.at("soft_tissue_thickness");
  d.thickness_factor = T.at("per_bmi_unit").get<double>() * (s.bmi - 25) +
                       T.at("male").get<double>() * (s.gender - 0.5) + T.at("per_year").get<double>() * (s.age - 50);
  return d;
}

std::vector<double> draw_identity_weights(uint64_t seed, int index, int count, double sd) {
  Rng rng(seed * 0x100000001b3ull + static_cast<uint64_t>(index) * 0x9e3779b97f4a7c15ull + 0x1c7ull);
  std::vector<double> w(count);
  for (double& x : w) x = sd * rng.normal();
  return w;
}

}  // namespace facesculpt

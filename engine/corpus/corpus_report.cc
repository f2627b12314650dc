#include "corpus/corpus_report.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>
#include <thread>

#include "bvh.h"
#include "corpus/closed_skin.h"
#include "mesh_folds.h"
#include "parallel_for.h"

namespace facesculpt {

CorpusSanity measure_corpus(const Corpus& c, const std::map<std::string, double>& published, int threads,
                            const Progress& progress) {
  CorpusSanity out;
  out.published = published;
  const int S = static_cast<int>(c.draws.size());
  out.subjects.resize(S);
  const size_t nv = c.face.empty() ? 0 : c.face[0].size();
  std::vector<Vec3> mean(nv, Vec3::Zero());
  for (int s = 0; s < S; ++s)
    for (size_t v = 0; v < nv; ++v) mean[v] += c.face[s][v] / S;
  const std::vector<Triangle> T = triangulate(c.face_F);
  const std::vector<std::vector<int>> neighbours = triangle_neighbours(T);
  const std::vector<char> folded_on_mean = folded_triangles(T, neighbours, mean);
  std::atomic<int> done{0};
  std::mutex m;
  parallel_for(S, threads, [&](int s) {
    SubjectSanity& r = out.subjects[s];
    r.id = c.draws[s].labels.id;
    if (!c.relaxed.empty()) r.relaxed = c.relaxed[s];
    const std::vector<char> turned = turned_triangles(T, c.face[s], mean);
    const std::vector<char> folded = folded_triangles(T, neighbours, c.face[s]);
    for (size_t t = 0; t < T.size(); ++t) {
      r.triangles_turned += turned[t];
      r.triangles_folded += folded[t] && !folded_on_mean[t];
    }
    r.bone_vertices_pushed = c.pushed.empty() ? 0 : c.pushed[s];
    std::vector<Vec3> B = c.skull[s];
    B.insert(B.end(), c.jaw[s].begin(), c.jaw[s].end());
    const ClosedSkin closed(c.face[s], c.face_F);
    r.bone_vertices = static_cast<int>(B.size());
    for (const Vec3& p : B) r.bone_vertices_inside += closed.inside(p);
    std::vector<Vec3> BV;
    std::vector<Triangle> BT;
    bone_soup({c.skull[s], c.skull_F}, {c.jaw[s], c.jaw_F}, &BV, &BT);
    TriangleBvh bvh(BV, BT);
    for (const auto& [name, mm] : published) {
      int v = landmark_vertex(c.landmarks, name);
      if (v >= 0) r.thickness[name] = bvh.closest(c.face[s][v]).distance;
    }
    if (progress) {
      std::lock_guard<std::mutex> lock(m);
      progress("measuring anatomy", ++done, S);
    }
  });

  out.min_inside_fraction = 1;
  std::vector<double> rel(S), bmi(S);
  for (int s = 0; s < S; ++s) {
    const auto& r = out.subjects[s];
    double f = r.bone_vertices ? double(r.bone_vertices_inside) / r.bone_vertices : 0;
    out.min_inside_fraction = std::min(out.min_inside_fraction, f);
    out.subjects_all_inside += r.bone_vertices_inside == r.bone_vertices;
    double sum = 0;
    for (const auto& [name, t] : r.thickness) sum += t / published.at(name);
    rel[s] = r.thickness.empty() ? 0 : sum / r.thickness.size();
    bmi[s] = c.draws[s].labels.bmi;
  }
  // Pearson correlation of mean relative thickness with BMI.
  double mr = 0, mb = 0;
  for (int s = 0; s < S; ++s) {
    mr += rel[s] / S;
    mb += bmi[s] / S;
  }
  double sxy = 0, sxx = 0, syy = 0;
  for (int s = 0; s < S; ++s) {
    sxy += (rel[s] - mr) * (bmi[s] - mb);
    sxx += (rel[s] - mr) * (rel[s] - mr);
    syy += (bmi[s] - mb) * (bmi[s] - mb);
  }
  out.thickness_bmi_correlation = sxx > 0 && syy > 0 ? sxy / std::sqrt(sxx * syy) : 0;

  std::vector<double> moves;
  for (const auto& r : out.subjects) {
    if (r.relaxed.vertices_moved > 0) moves.push_back(r.relaxed.largest_move_mm);
    out.subjects_turned += r.triangles_turned > 0;
    out.most_turned = std::max(out.most_turned, r.triangles_turned);
    out.subjects_folded += r.triangles_folded > 0;
    out.most_folded = std::max(out.most_folded, r.triangles_folded);
  }
  std::sort(moves.begin(), moves.end());
  out.subjects_relaxed = int(moves.size());
  out.median_relaxation_mm = moves.empty() ? 0 : moves[moves.size() / 2];
  out.largest_relaxation_mm = moves.empty() ? 0 : moves.back();
  return out;
}

nlohmann::ordered_json sanity_json(const CorpusSanity& s) {
  nlohmann::ordered_json j;
  const int S = static_cast<int>(s.subjects.size());
  nlohmann::ordered_json lm = nlohmann::ordered_json::object();
  for (const auto& [name, pub] : s.published) {
    double mean = 0, lo = 1e300, hi = -1e300;
    int n = 0;
    for (const auto& r : s.subjects) {
      auto it = r.thickness.find(name);
      if (it == r.thickness.end()) continue;
      mean += it->second;
      lo = std::min(lo, it->second);
      hi = std::max(hi, it->second);
      ++n;
    }
    if (n == 0) continue;
    lm[name] = {{"published_mm", pub},
                {"mean_mm", mean / n},
                {"min_mm", lo},
                {"max_mm", hi},
                {"mean_over_published", mean / n / pub}};
  }
  j["summary"] = {{"subjects", S},
                  {"bone_inside_skin_min_fraction", s.min_inside_fraction},
                  {"subjects_with_all_bone_inside", s.subjects_all_inside},
                  {"thickness_bmi_correlation", s.thickness_bmi_correlation},
                  {"subjects_fold_relaxed", s.subjects_relaxed},
                  {"fold_relaxation_median_largest_move_mm", s.median_relaxation_mm},
                  {"fold_relaxation_largest_move_mm", s.largest_relaxation_mm},
                  {"subjects_with_triangles_turned_against_mean", s.subjects_turned},
                  {"most_triangles_turned_against_mean", s.most_turned},
                  {"subjects_with_triangles_folded_back", s.subjects_folded},
                  {"most_triangles_folded_back", s.most_folded},
                  {"thickness_source", "Stephan & Simpson 2008, pooled adult means (see docs/corpus.md)"},
                  {"landmark_thickness", lm}};
  nlohmann::ordered_json subs = nlohmann::ordered_json::array();
  for (const auto& r : s.subjects) {
    nlohmann::ordered_json t = nlohmann::ordered_json::object();
    for (const auto& [name, mm] : r.thickness) t[name] = mm;
    subs.push_back({{"id", r.id},
                    {"bone_vertices", r.bone_vertices},
                    {"bone_vertices_inside_skin", r.bone_vertices_inside},
                    {"bone_vertices_pushed", r.bone_vertices_pushed},
                    {"fold_relaxation",
                     {{"bad_triangles", r.relaxed.bad_before},
                      {"vertices_moved", r.relaxed.vertices_moved},
                      {"largest_move_mm", r.relaxed.largest_move_mm}}},
                    {"triangles_turned_against_mean", r.triangles_turned},
                    {"triangles_folded_back", r.triangles_folded},
                    {"inside_fraction", r.bone_vertices ? double(r.bone_vertices_inside) / r.bone_vertices : 0},
                    {"thickness_mm", t}});
  }
  j["subjects"] = subs;
  return j;
}

}  // namespace facesculpt

// The stand-in corpus, built in memory: anatomy, labels, variation and determinism, with numbers.
#include "corpus/corpus_builder.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "corpus/corpus_report.h"
#include "test_data.h"

namespace facesculpt {
namespace {

constexpr int kSubjects = 12;

std::map<std::string, double> published(const nlohmann::json& config) {
  std::map<std::string, double> p;
  for (const auto& [k, v] : config.at("published_thickness_mm").items())
    if (v.is_number()) p[k] = v.get<double>();
  return p;
}

CorpusOptions options(int subjects, uint64_t seed) {
  auto config = load_corpus_config(std::filesystem::path(FACESCULPT_ASSETS_DIR) / "stand_in_corpus.json");
  EXPECT_TRUE(config.ok()) << config.error();
  CorpusOptions o;
  o.data_dir = testing::data_dir();
  o.subjects = subjects;
  o.seed = seed;
  o.config = *config;
  return o;
}

double rms(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  double s = 0;
  for (size_t i = 0; i < a.size(); ++i) s += (a[i] - b[i]).squaredNorm();
  return std::sqrt(s / a.size());
}

class CorpusTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    opt_ = new CorpusOptions(options(kSubjects, 5));
    auto c = build_corpus(*opt_);
    ASSERT_TRUE(c.ok()) << c.error();
    corpus_ = new Corpus(std::move(*c));
    sanity_ = new CorpusSanity(measure_corpus(*corpus_, published(opt_->config), 2, {}));
  }
  static void TearDownTestSuite() {
    delete corpus_;
    delete sanity_;
    delete opt_;
  }
  static CorpusOptions* opt_;
  static Corpus* corpus_;
  static CorpusSanity* sanity_;
};
CorpusOptions* CorpusTest::opt_ = nullptr;
Corpus* CorpusTest::corpus_ = nullptr;
CorpusSanity* CorpusTest::sanity_ = nullptr;

TEST_F(CorpusTest, EverySubjectHasEveryPartInOneTopology) {
  const Corpus& c = *corpus_;
  ASSERT_EQ(c.face.size(), size_t(kSubjects));
  for (int s = 0; s < kSubjects; ++s) {
    EXPECT_EQ(c.face[s].size(), c.face[0].size());
    EXPECT_EQ(c.skull[s].size(), c.skull[0].size());
    EXPECT_EQ(c.jaw[s].size(), c.jaw[0].size());
  }
  // The face is a head, not a fragment: thousands of vertices, mm scale (a head is ~15-20 cm).
  EXPECT_GT(c.face[0].size(), 3000u);
  Vec3 lo, hi;
  bounds(c.face[0], &lo, &hi);
  EXPECT_GT(hi.x() - lo.x(), 140);
  EXPECT_LT(hi.x() - lo.x(), 220);
  // Registered landmarks cover what the model needs.
  for (const char* name : {"nose_tip", "nasion", "glabella", "pogonion", "menton", "subnasale", "mouth_corner_l",
                           "mouth_corner_r", "eye_outer_l", "eye_inner_r", "zygion_l", "gonion_r", "upper_lip",
                           "lower_lip"})
    EXPECT_GE(landmark_vertex(c.landmarks, name), 0) << name;
  // Left is +X: the left eye's outer corner lies at positive x.
  EXPECT_GT(c.face[0][landmark_vertex(c.landmarks, "eye_outer_l")].x(), 20);
}

// The template's texture coordinates (one per skin vertex, inside the texture, not all equal)
// and MakeHuman's eyes, teeth and tongue, each a closed-ish mesh of its own with its own UVs,
// on the mean head: the left eye on the subject's left (+x), the lower teeth below the upper.
TEST_F(CorpusTest, TemplateHasUvsAndHelpersOnTheMeanHead) {
  const Corpus& c = *corpus_;
  ASSERT_EQ(c.face_uv.size(), c.face.front().size());
  Vec2 lo = Vec2::Constant(1e9), hi = Vec2::Constant(-1e9);
  for (const Vec2& t : c.face_uv) {
    lo = lo.cwiseMin(t);
    hi = hi.cwiseMax(t);
  }
  EXPECT_GE(lo.minCoeff(), 0.0);
  EXPECT_LE(hi.maxCoeff(), 1.0);
  EXPECT_GT((hi - lo).minCoeff(), 0.05);
  std::map<std::string, Vec3> centre;
  for (const HelperMesh& h : c.helpers) {
    EXPECT_GT(h.F.size(), 40u) << h.name;
    EXPECT_EQ(h.uv.size(), h.V.size()) << h.name;
    Vec3 m = Vec3::Zero();
    for (const Vec3& v : h.V) m += v / double(h.V.size());
    centre[h.name] = m;
  }
  ASSERT_EQ(centre.size(), 5u);
  EXPECT_GT(centre.at("eye_l").x(), 10);
  EXPECT_LT(centre.at("eye_r").x(), -10);
  EXPECT_NEAR(centre.at("eye_l").y(), centre.at("eye_r").y(), 1.0);
  EXPECT_LT(centre.at("teeth_lower").y(), centre.at("teeth_upper").y());
  EXPECT_GT(centre.at("eye_l").y(), centre.at("teeth_upper").y() + 30);
}

TEST_F(CorpusTest, LabelsAreInRangeAndBalanced) {
  int male = 0, eth[3] = {0, 0, 0};
  for (const auto& d : corpus_->draws) {
    const auto& l = d.labels;
    EXPECT_GE(l.age, 18);
    EXPECT_LE(l.age, 85);
    EXPECT_GE(l.bmi, 17);
    EXPECT_LE(l.bmi, 40);
    EXPECT_NEAR(l.ethnic[0] + l.ethnic[1] + l.ethnic[2], 1.0, 1e-12);
    EXPECT_EQ(std::max_element(l.ethnic.begin(), l.ethnic.end()) - l.ethnic.begin(), l.dominant);
    EXPECT_EQ(l.male, l.gender > 0.5);
    male += l.male;
    eth[l.dominant]++;
  }
  EXPECT_EQ(male, kSubjects / 2);
  for (int e = 0; e < 3; ++e) EXPECT_EQ(eth[e], kSubjects / 3);
}

TEST_F(CorpusTest, AllBoneLiesInsideTheSkinForEverySubject) {
  EXPECT_EQ(sanity_->subjects_all_inside, kSubjects);
  EXPECT_DOUBLE_EQ(sanity_->min_inside_fraction, 1.0);
  for (const auto& s : sanity_->subjects) EXPECT_EQ(s.bone_vertices_inside, s.bone_vertices) << s.id;
}

TEST_F(CorpusTest, LandmarkThicknessIsNearPublishedMeans) {
  for (const auto& [name, pub] : sanity_->published) {
    double mean = 0;
    for (const auto& s : sanity_->subjects) mean += s.thickness.at(name) / kSubjects;
    EXPECT_NEAR(mean, pub, 0.5 * pub) << name << ": corpus mean " << mean << " mm, published " << pub << " mm";
    for (const auto& s : sanity_->subjects) EXPECT_GT(s.thickness.at(name), 0.5) << name << " in " << s.id;
  }
  // The template registration itself fits every landmark to within 35%.
  for (const auto& f : corpus_->registration.fits)
    EXPECT_NEAR(f.final_mm, f.published_mm, 0.35 * f.published_mm) << f.name;
}

TEST_F(CorpusTest, SoftTissueThickensWithBmi) { EXPECT_GT(sanity_->thickness_bmi_correlation, 0.3); }

TEST_F(CorpusTest, SubjectsDifferInSkinAndBone) {
  // Two subjects' faces differ by millimetres, not micrometres, and so do their bones.
  double face = 0, skull = 0, jaw = 0;
  for (int s = 1; s < kSubjects; ++s) {
    face += rms(corpus_->face[s], corpus_->face[0]) / (kSubjects - 1);
    skull += rms(corpus_->skull[s], corpus_->skull[0]) / (kSubjects - 1);
    jaw += rms(corpus_->jaw[s], corpus_->jaw[0]) / (kSubjects - 1);
  }
  EXPECT_GT(face, 2.0);
  EXPECT_GT(skull, 1.0);
  EXPECT_GT(jaw, 1.0);
  EXPECT_LT(face, 25.0);  // and remain heads of one population
}

TEST(CorpusDeterminismTest, SameSeedSameCorpusOtherSeedOther) {
  auto a = build_corpus(options(3, 11));
  auto b = build_corpus(options(3, 11));
  auto c = build_corpus(options(3, 12));
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  for (int s = 0; s < 3; ++s) {
    EXPECT_EQ(a->face[s], b->face[s]);
    EXPECT_EQ(a->skull[s], b->skull[s]);
    EXPECT_EQ(a->jaw[s], b->jaw[s]);
    EXPECT_GT(rms(a->face[s], c->face[s]), 1.0);
  }
}

TEST(CorpusErrorsTest, BadOptionsAreRejected) {
  auto o = options(0, 1);
  auto r = build_corpus(o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("--subjects"), std::string::npos);
  o = options(2, 1);
  o.data_dir = "/nonexistent/facesculpt-data";
  r = build_corpus(o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("/nonexistent/facesculpt-data"), std::string::npos);
}

}  // namespace
}  // namespace facesculpt

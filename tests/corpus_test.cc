// The stand-in corpus, built in memory: anatomy, labels, variation and determinism, with numbers.
#include <gtest/gtest.h>
#include <unistd.h>
#include <zlib.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>

#include "corpus/corpus_builder.h"
#include "corpus/corpus_report.h"
#include "corpus/ict_face.h"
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
  for (const char* name :
       {"nose_tip", "nasion", "glabella", "pogonion", "menton", "subnasale", "mouth_corner_l", "mouth_corner_r",
        "eye_outer_l", "eye_inner_r", "zygion_l", "gonion_r", "upper_lip", "lower_lip"})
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

// MakeHuman's targets and the thickness offsets fold the crease walls at the eye and mouth
// corners (before the relaxation, 231 of the default corpus' 240 subjects had triangles turned
// against its mean, up to 344); a model of folded faces reproduces the folds.
TEST_F(CorpusTest, NoSubjectsSkinFoldsOrTurnsAgainstTheMean) {
  int relaxed = 0;
  for (const auto& s : sanity_->subjects) {
    EXPECT_EQ(s.triangles_turned, 0) << s.id;
    EXPECT_EQ(s.triangles_folded, 0) << s.id;
    EXPECT_EQ(s.relaxed.bad_after, 0) << s.id;
    relaxed += s.relaxed.vertices_moved > 0;
  }
  // The relaxation changes the subjects only where they folded: a few millimetres at most.
  EXPECT_GT(relaxed, 0);
  EXPECT_LT(sanity_->largest_relaxation_mm, 10.0);
  EXPECT_LT(sanity_->median_relaxation_mm, 2.0);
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

// The ICT face registered onto the template skin: the landmarks' similarity, then non-rigid ICP,
// with its fit measured; and the maps agree with the named landmarks.
TEST_F(CorpusTest, TheIctFaceIsRegisteredOntoTheSkinWithinAMillimetre) {
  ASSERT_TRUE(corpus_->has_ict);
  const IctCorrespondence& c = corpus_->ict;
  EXPECT_GT(c.fit_vertices, 2000);  // most of the face: not fitted by dropping it
  EXPECT_LT(c.fit_rms_mm, 0.6);
  EXPECT_LT(c.fit_max_mm, 6.0);
  EXPECT_LT(c.landmark_rms_mm, 1.0);
  EXPECT_LT(c.landmark_rms_mm, 0.5 * c.similarity_rms_mm);  // the non-rigid part did the work
  EXPECT_NEAR(c.scale, 1.0, 0.1);                           // two adult heads
  // ICT -> skin: ICT's nasion, nose tip, subnasale and upper lip (iBUG 27, 30, 33, 51) land on
  // the skin within 2 mm of the skin's own landmarks (on the mean head; measured 0.03-1.3). Not
  // the lower lip and the eye and mouth corners: the fit lays the skin's lip and lid folds, which
  // turn into the openings there, onto the ICT surface, and those points land on a fold 3.6-9 mm
  // from the landmark vertex.
  std::vector<Vec3> mean(corpus_->face[0].size(), Vec3::Zero());
  for (const auto& f : corpus_->face)
    for (size_t v = 0; v < mean.size(); ++v) mean[v] += f[v] / double(corpus_->face.size());
  const int ict_vertex[] = {978, 4857, 1147, 0};  // model.json landmarks_68[27, 30, 33, 51]
  const char* skin_name[] = {"nasion", "nose_tip", "subnasale", "upper_lip"};
  for (int k = 0; k < 4; ++k) {
    const int t = c.ict_to_skin.triangle[ict_vertex[k]];
    ASSERT_GE(t, 0);
    const Triangle& T = c.skin_triangles[t];
    const Vec3& b = c.ict_to_skin.barycentric[ict_vertex[k]];
    const Vec3 p = b[0] * mean[T.a] + b[1] * mean[T.b] + b[2] * mean[T.c];
    EXPECT_LT((p - mean[landmark_vertex(corpus_->landmarks, skin_name[k])]).norm(), 2.0) << skin_name[k];
  }
}

TEST_F(CorpusTest, TheExpressionsAreTheIctShapesOnTheMeanHead) {
  ASSERT_EQ(corpus_->expressions.size(), 53u);
  EXPECT_EQ(corpus_->expressions.front().name, "browDown_L");
  ASSERT_EQ(corpus_->expression_vs_mapped_rms_mm.size(), 53u);
  // Deformation transfer keeps each shape within a millimetre RMS of the ICT offsets read
  // through the correspondence (it changes them where the two faces' geometry differs).
  for (size_t e = 0; e < 53; ++e)
    EXPECT_LT(corpus_->expression_vs_mapped_rms_mm[e], 1.0) << corpus_->expressions[e].name;
}

// --ict-identity adds measured variation to each subject and leaves the labels, the targets'
// weights and the anatomy's checks as they were (against the suite's corpus: same subjects and
// seed, no identity).
TEST_F(CorpusTest, IctIdentityModesChangeTheFacesAndKeepTheBonesInside) {
  CorpusOptions ict = *opt_;
  ict.ict_identity_sd = 1.0;
  auto b = build_corpus(ict);
  ASSERT_TRUE(b.ok()) << b.error();
  const Corpus& a = *corpus_;
  ASSERT_EQ(b->target_names.size(), a.target_names.size() + 100);
  EXPECT_EQ(b->target_names.back(), "ict-identity-99");
  const auto sanity = measure_corpus(*b, published(ict.config), 2, {});
  EXPECT_EQ(sanity.subjects_all_inside, kSubjects);
  double face = 0, skull = 0;
  for (int s = 0; s < kSubjects; ++s) {
    EXPECT_EQ(a.draws[s].labels.age, b->draws[s].labels.age);
    EXPECT_EQ(std::vector<double>(b->draws[s].weights.begin(), b->draws[s].weights.begin() + a.draws[s].weights.size()),
              a.draws[s].weights);
    face += rms(a.face[s], b->face[s]) / kSubjects;
    skull += rms(a.skull[s], b->skull[s]) / kSubjects;
  }
  std::printf("ICT identity (s = 1): faces move %.2f mm RMS, skulls %.2f mm (mean over subjects)\n", face, skull);
  EXPECT_GT(face, 1.0);
  EXPECT_LT(face, 10.0);
  EXPECT_GT(skull, 0.3);  // the bones follow the identity
}

// A damaged ICT directory is refused with a one-line error naming the file: a delta file that
// ends early, one that is not gzip, a model.json that is not JSON.
TEST(IctFaceTest, DamagedFilesAreRefusedWithTheirNames) {
  const std::filesystem::path src = testing::data_dir() / "ict";
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("fs_ict_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  for (const char* f : {"model.json", "neutral.obj"}) std::filesystem::create_symlink(src / f, dir / f);
  {
    gzFile g = gzopen((dir / "expression_deltas.i16.gz").c_str(), "wb");
    const int16_t few[6] = {1, 2, 3, 4, 5, 6};
    gzwrite(g, few, sizeof few);
    gzclose(g);
  }
  auto r = load_ict_face(dir, false);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("expression_deltas.i16.gz: ends inside mode 0"), std::string::npos) << r.error();
  std::ofstream(dir / "expression_deltas.i16.gz") << "not gzip at all";
  r = load_ict_face(dir, false);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("expression_deltas.i16.gz"), std::string::npos) << r.error();
  std::filesystem::remove(dir / "model.json");
  std::ofstream(dir / "model.json") << "{\"vertices\": ";
  r = load_ict_face(dir, false);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("model.json: not valid JSON"), std::string::npos) << r.error();
  EXPECT_EQ(r.error().find('\n'), std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST(CorpusIctIdentityTest, AnIdentitySpreadOutOfRangeIsRefused) {
  auto bad = options(2, 1);
  for (double sd : {-1.0, 4.0, std::nan("")}) {
    bad.ict_identity_sd = sd;
    auto r = build_corpus(bad);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.error().find("--ict-identity"), std::string::npos);
  }
}

// Determinism (same seed, same bytes; another seed, other shapes) is held on the files the
// corpus command writes: CliTest.SameSeedGivesIdenticalBytesOtherSeedOtherShapes.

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

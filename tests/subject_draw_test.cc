#include "corpus/subject_draw.h"

#include <gtest/gtest.h>

#include "corpus/corpus_builder.h"
#include "test_data.h"

namespace facesculpt {
namespace {

TEST(SubjectDrawTest, MakeHumanAgeMapping) {
  EXPECT_DOUBLE_EQ(makehuman_age_parameter(25), 0.5);
  EXPECT_DOUBLE_EQ(makehuman_age_parameter(11), 0.1875);
  EXPECT_DOUBLE_EQ(makehuman_age_parameter(90), 1.0);
  for (double age : {18.0, 30.0, 57.5, 85.0}) {
    auto w = makehuman_age_weights(makehuman_age_parameter(age));
    EXPECT_NEAR(w[0] + w[1] + w[2] + w[3], 1.0, 1e-12);
  }
  auto old = makehuman_age_weights(makehuman_age_parameter(85));
  EXPECT_GT(old[3], 0.9);  // 85 is nearly all "old"
}

class CatalogTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto config = load_corpus_config(std::filesystem::path(FACESCULPT_ASSETS_DIR) / "stand_in_corpus.json");
    ASSERT_TRUE(config.ok());
    auto head = crop_makehuman_head(testing::data_dir());
    ASSERT_TRUE(head.ok()) << head.error();
    auto cat = load_catalog(testing::data_dir(), *head, *config);
    ASSERT_TRUE(cat.ok()) << cat.error();
    cat_ = new TargetCatalog(std::move(*cat));
  }
  static void TearDownTestSuite() { delete cat_; }
  static bool bone(const std::string& name) {
    for (size_t t = 0; t < cat_->targets.size(); ++t)
      if (cat_->targets[t].name == name) return cat_->bone_driven[t];
    ADD_FAILURE() << "no target " << name;
    return false;
  }
  static TargetCatalog* cat_;
};
TargetCatalog* CatalogTest::cat_ = nullptr;

TEST_F(CatalogTest, SoftTissueTargetsDoNotMoveBone) {
  // docs/design.md#corpus: fat, lips, nose tip and ears move skin, not bone; chin, cheekbones
  // and head shape move both.
  EXPECT_FALSE(bone("head/head-fat-incr"));
  EXPECT_FALSE(bone("cheek/l-cheek-volume-incr"));
  EXPECT_FALSE(bone("mouth/mouth-upperlip-volume-incr"));
  EXPECT_FALSE(bone("nose/nose-point-up"));
  EXPECT_FALSE(bone("ears/l-ear-lobe-incr"));
  EXPECT_TRUE(bone("chin/chin-prominent-incr"));
  EXPECT_TRUE(bone("cheek/r-cheek-bones-incr"));
  EXPECT_TRUE(bone("head/head-scale-horiz-incr"));
  EXPECT_TRUE(bone("macrodetails/asian-male-young"));
}

TEST_F(CatalogTest, DrawsAreDeterministicAndBalanced) {
  SubjectDraw a = draw_subject(*cat_, 3, 7), b = draw_subject(*cat_, 3, 7), c = draw_subject(*cat_, 4, 7);
  EXPECT_EQ(a.weights, b.weights);
  EXPECT_EQ(a.labels.age, b.labels.age);
  EXPECT_NE(a.weights, c.weights);
  int male = 0, eth[3] = {0, 0, 0};
  double age_lo = 100, age_hi = 0;
  for (int i = 0; i < 240; ++i) {
    SubjectDraw d = draw_subject(*cat_, 1, i);
    male += d.labels.male;
    eth[d.labels.dominant]++;
    age_lo = std::min(age_lo, d.labels.age);
    age_hi = std::max(age_hi, d.labels.age);
  }
  EXPECT_EQ(male, 120);
  for (int e = 0; e < 3; ++e) EXPECT_EQ(eth[e], 80);
  EXPECT_LT(age_lo, 25);  // the whole adult range is used
  EXPECT_GT(age_hi, 78);
}

TEST_F(CatalogTest, BmiDrivesFatTargets) {
  // Across many subjects, the head-fat-incr weight rises with BMI.
  int fat = -1;
  for (size_t t = 0; t < cat_->targets.size(); ++t)
    if (cat_->targets[t].name == "head/head-fat-incr") fat = static_cast<int>(t);
  ASSERT_GE(fat, 0);
  for (int i = 0; i < 60; ++i) {
    SubjectDraw d = draw_subject(*cat_, 9, i);
    if (d.labels.bmi > 30) EXPECT_GT(d.weights[fat], 0.2) << d.labels.bmi;
    if (d.labels.bmi < 21.5) EXPECT_EQ(d.weights[fat], 0.0) << d.labels.bmi;
  }
}

}  // namespace
}  // namespace facesculpt

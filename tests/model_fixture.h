// The model the model and bone-fit suites share (model_tests): 40 patches of 5 modes over the
// fixture corpus that ctest's make_test_corpus writes to TEST_CORPUS_DIR, its last kHoldout
// subjects held out; built once for the whole binary.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "model/corpus_reader.h"
#include "model/model_builder.h"

namespace facesculpt {

inline constexpr int kHoldout = 4;

inline double rms(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  double s = 0;
  for (size_t i = 0; i < a.size(); ++i) s += (a[i] - b[i]).squaredNorm();
  return std::sqrt(s / a.size());
}

class ModelTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto c = read_corpus(TEST_CORPUS_DIR);
    ASSERT_TRUE(c.ok()) << c.error();
    corpus_ = new CorpusData(std::move(*c));
    auto m = build_model(*corpus_, fixture_options());
    ASSERT_TRUE(m.ok()) << m.error();
    model_ = new Model(std::move(*m));
  }
  static void TearDownTestSuite() {
    delete model_;
    delete subspace_model_;
    delete corpus_;
    model_ = subspace_model_ = nullptr;
    corpus_ = nullptr;
  }
  // The fixture model's options: 40 patches of 5 modes, the last kHoldout subjects held out.
  static BuildOptions fixture_options() {
    BuildOptions o;
    o.patches = 40;
    o.modes = 5;
    o.holdout = kHoldout;
    return o;
  }
  // The same model built with the bone-point subspace (BuildOptions::bone_point_subspace), for
  // the tests that show what it does; built on first use, once.
  static const Model& bone_point_subspace_model() {
    if (!subspace_model_) {
      BuildOptions o = fixture_options();
      o.bone_point_subspace = true;
      auto m = build_model(*corpus_, o);
      EXPECT_TRUE(m.ok()) << m.error();
      subspace_model_ = new Model(m.ok() ? std::move(*m) : Model{});
    }
    return *subspace_model_;
  }
  static inline CorpusData* corpus_ = nullptr;
  static inline Model* model_ = nullptr;
  static inline Model* subspace_model_ = nullptr;
};

}  // namespace facesculpt

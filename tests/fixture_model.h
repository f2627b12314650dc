// The model the Vulkan backend's suites share: `patches` patches over the fixture corpus that
// ctest's make_test_corpus writes to TEST_CORPUS_DIR.
#pragma once

#include "model/corpus_reader.h"
#include "model/model_builder.h"

namespace facesculpt::testing {

inline Result<Model> fixture_model(int patches = 60) {
  auto corpus = read_corpus(TEST_CORPUS_DIR);
  if (!corpus) return corpus;
  BuildOptions o;
  o.patches = patches;
  return build_model(*corpus, o);
}

}  // namespace facesculpt::testing

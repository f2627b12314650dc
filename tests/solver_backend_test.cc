// The backend choice shared by the CLI and the studio, on the paths that need no device: the
// CPU reference, a name not known, and vulkan without a context (or without Vulkan in the build).
#include "solver_backend.h"

#include <gtest/gtest.h>

namespace facesculpt {
namespace {

TEST(SolverBackendTest, CpuIsTheReferenceWithNoNote) {
  Model model;
  auto b = make_solver_backend(model, "cpu");
  ASSERT_TRUE(b.ok()) << b.error();
  ASSERT_NE(b->solver, nullptr);
  EXPECT_EQ(b->name, "cpu");
  EXPECT_EQ(b->description, "cpu");
  EXPECT_TRUE(b->fallback_note.empty());
  EXPECT_EQ(b->vulkan, nullptr);
}

TEST(SolverBackendTest, AnUnknownNameIsTheOnlyError) {
  Model model;
  auto b = make_solver_backend(model, "gpu");
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.error().find("vulkan or cpu"), std::string::npos) << b.error();
  EXPECT_FALSE(make_solver_backend(model, "gpu", static_cast<VulkanContext*>(nullptr)).ok());
}

TEST(SolverBackendTest, VulkanWithoutAContextFallsBackToCpuAndSaysWhy) {
  Model model;
  auto b = make_solver_backend(model, "vulkan", static_cast<VulkanContext*>(nullptr));
  ASSERT_TRUE(b.ok()) << b.error();
  EXPECT_EQ(b->name, "cpu");
  EXPECT_EQ(b->vulkan, nullptr);
  EXPECT_NE(b->fallback_note.find("using the cpu backend"), std::string::npos) << b->fallback_note;
}

#if !FACESCULPT_HAVE_VULKAN
TEST(SolverBackendTest, ABuildWithoutVulkanAlwaysGivesCpu) {
  Model model;
  auto b = make_solver_backend(model, "vulkan", "", true);
  ASSERT_TRUE(b.ok()) << b.error();
  EXPECT_EQ(b->name, "cpu");
  EXPECT_NE(b->fallback_note.find("no Vulkan"), std::string::npos) << b->fallback_note;
}
#endif

}  // namespace
}  // namespace facesculpt

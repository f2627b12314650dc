// The C ABI (libfacesculpt.so) on a device that a host hands over through its own
// vkGetInstanceProcAddr, which stands between the library and the driver
// (tests/vulkan_interposer.h): a device lost in a submission, a fence wait or a fence poll
// costs the host no op, and the editor says that it went on on the CPU.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "facesculpt.h"
#include "vulkan/vulkan_context.h"
#include "vulkan_interposer.h"

namespace facesculpt {
namespace {

using Host = testing::Interposer<1>;

const char* const kAge = "{\"op\": \"semantic\", \"feature\": \"age\", \"value\": 10}";
const char* const kBegin =
    "{\"op\": \"drag\", \"landmark\": \"nose_tip\", \"by\": [0, 0, 3], \"inner\": 15, \"outer\": 40}";
const char* const kMove =
    "{\"op\": \"drag\", \"landmark\": \"nose_tip\", \"by\": [0, 2, 7], \"inner\": 15, \"outer\": 40}";
const char* const kEnd =
    "{\"op\": \"drag\", \"landmark\": \"nose_tip\", \"by\": [0, 2, 9], \"inner\": 15, \"outer\": 40}";

std::vector<float> face_of(fs_editor* e, uint32_t V) {
  std::vector<float> x(3 * V);
  EXPECT_EQ(fs_editor_face(e, x.data(), nullptr, V), FS_OK) << fs_editor_last_error(e);
  return x;
}

double rms(const std::vector<float>& a, const std::vector<float>& b) {
  double s = 0;
  for (size_t i = 0; i < a.size(); ++i) s += double(a[i] - b[i]) * (a[i] - b[i]);
  return std::sqrt(3 * s / a.size());
}

TEST(CAbiDeviceTest, ALostDeviceCostsTheHostNoOp) {
  ContextOptions co;
  co.validation = std::getenv("FACESCULPT_NO_VALIDATION") == nullptr;
  auto ctx = VulkanContext::create(co);  // the host's own device
  ASSERT_TRUE(ctx.ok()) << ctx.error();
  fs_model* model = nullptr;
  ASSERT_EQ(fs_model_load(TEST_MODEL, &model), FS_OK) << fs_last_error();
  const uint32_t V = fs_model_vertex_count(model);
  for (testing::LostAt at : {testing::LostAt::kSubmit, testing::LostAt::kWait, testing::LostAt::kStatus}) {
    SCOPED_TRACE("lost at " + std::to_string(int(at)));
    Host::reset();
    const fs_vulkan_device device{(*ctx)->instance(), (*ctx)->physical_device(),
                                  (*ctx)->device(),   (*ctx)->queue_family(),
                                  (*ctx)->queue(),    reinterpret_cast<fs_get_instance_proc_addr>(Host::proc_addr())};
    fs_editor *gpu = nullptr, *cpu = nullptr;
    ASSERT_EQ(fs_editor_create_vulkan(model, 3, &device, &gpu), FS_OK) << fs_last_error();
    ASSERT_EQ(fs_editor_create_cpu(model, 3, &cpu), FS_OK) << fs_last_error();
    for (fs_editor* e : {gpu, cpu}) {
      ASSERT_EQ(fs_editor_apply(e, kAge, FS_GESTURE_WHOLE, nullptr), FS_OK) << fs_editor_last_error(e);
      ASSERT_EQ(fs_editor_apply(e, kBegin, FS_GESTURE_BEGIN, nullptr), FS_OK) << fs_editor_last_error(e);
    }
    EXPECT_EQ(fs_editor_device_lost(gpu), 0);
    EXPECT_EQ(std::string(fs_editor_backend(gpu)).rfind("vulkan", 0), 0u) << fs_editor_backend(gpu);
    EXPECT_GT(Host::state().submits, 0);
    Host::arm(at, 1);
    fs_report report{};
    if (at == testing::LostAt::kStatus) {
      ASSERT_EQ(fs_editor_submit(gpu, kMove), FS_OK) << fs_editor_last_error(gpu);
      fs_result r;
      while ((r = fs_editor_poll(gpu, 0, &report)) == FS_NOT_READY) {}
      EXPECT_EQ(r, FS_OK) << fs_editor_last_error(gpu);
    } else {
      EXPECT_EQ(fs_editor_apply(gpu, kMove, FS_GESTURE_MOVE, &report), FS_OK) << fs_editor_last_error(gpu);
    }
    EXPECT_EQ(report.solved, 1);
    EXPECT_TRUE(Host::state().lost);
    EXPECT_EQ(fs_editor_device_lost(gpu), 1);
    EXPECT_STREQ(fs_editor_backend(gpu), "cpu");
    ASSERT_EQ(fs_editor_apply(cpu, kMove, FS_GESTURE_MOVE, nullptr), FS_OK);
    for (fs_editor* e : {gpu, cpu}) {
      ASSERT_EQ(fs_editor_apply(e, kEnd, FS_GESTURE_END, nullptr), FS_OK) << fs_editor_last_error(e);
      ASSERT_EQ(fs_editor_apply(e, "{\"op\": \"undo\"}", FS_GESTURE_WHOLE, nullptr), FS_OK);
      ASSERT_EQ(fs_editor_apply(e, "{\"op\": \"redo\"}", FS_GESTURE_WHOLE, nullptr), FS_OK);
    }
    const std::vector<float> on_gpu = face_of(gpu, V), on_cpu = face_of(cpu, V);
    EXPECT_LT(rms(on_gpu, on_cpu), 0.05);
    fs_face_buffer fb{};
    EXPECT_EQ(fs_editor_face_buffer(gpu, &fb), FS_ERROR_DEVICE);
    EXPECT_NE(std::string(fs_editor_last_error(gpu)).find("device failed"), std::string::npos)
        << fs_editor_last_error(gpu);
    fs_editor_destroy(gpu);
    fs_editor_destroy(cpu);
  }
  fs_model_destroy(model);
  EXPECT_EQ((*ctx)->validation_messages(), 0) << (*ctx)->last_validation_message();
}

}  // namespace
}  // namespace facesculpt

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>

#include "dlsd/error.hpp"
#include "dlsd/runtime/runtime.hpp"
#include "vk_test.hpp"

namespace dlsd::test {
namespace {

rt::DeviceInfo fake(uint32_t index, const char* name, VkPhysicalDeviceType type) {
  rt::DeviceInfo d;
  d.index = index;
  d.name = name;
  d.type = type;
  d.has_compute_queue = true;
  return d;
}

TEST(Devices, ListHasACapableDevice) {
  const auto devices = rt::list_devices();
  ASSERT_FALSE(devices.empty());
  const auto& d = rt::select_device(devices, "");
  EXPECT_TRUE(d.has_compute_queue);
  EXPECT_GT(d.subgroup_size, 0u);
  EXPECT_GE(d.limits.max_workgroup_invocations, 128u);  // Vulkan minimum
  EXPECT_GE(d.limits.max_push_constants_size, 128u);
  EXPECT_FALSE(d.heaps.empty());
  EXPECT_NE(rt::describe(d).find(d.name), std::string::npos);
}

TEST(Devices, DefaultOrderPrefersDiscreteThenIntegratedThenVirtualThenCpu) {
  std::vector<rt::DeviceInfo> v = {fake(0, "llvmpipe", VK_PHYSICAL_DEVICE_TYPE_CPU),
                                   fake(1, "virt", VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU),
                                   fake(2, "igpu", VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU),
                                   fake(3, "dgpu", VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU)};
  EXPECT_EQ(rt::select_device(v, "").name, "dgpu");
  v.pop_back();
  EXPECT_EQ(rt::select_device(v, "").name, "igpu");
  v.pop_back();
  EXPECT_EQ(rt::select_device(v, "").name, "virt");
  v.pop_back();
  EXPECT_EQ(rt::select_device(v, "").name, "llvmpipe");
  v[0].has_compute_queue = false;
  EXPECT_THROW(rt::select_device(v, ""), Error);
}

TEST(Devices, OverrideByIndexAndCaseInsensitiveSubstring) {
  std::vector<rt::DeviceInfo> v = {fake(0, "NVIDIA H100", VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU),
                                   fake(1, "llvmpipe (LLVM 15)", VK_PHYSICAL_DEVICE_TYPE_CPU)};
  EXPECT_EQ(rt::select_device(v, "1").name, "llvmpipe (LLVM 15)");
  EXPECT_EQ(rt::select_device(v, "LLVMpipe").index, 1u);
  EXPECT_EQ(rt::select_device(v, "h100").index, 0u);
}

TEST(Devices, MissingDeviceIsAClearDeviceError) {
  const auto devices = rt::list_devices();
  try {
    rt::select_device(devices, "no-such-gpu-xyz");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::Device);
    EXPECT_NE(std::string(e.what()).find("no-such-gpu-xyz"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(devices[0].name), std::string::npos) << e.what();
  }
  try {
    rt::select_device(devices, "97");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::Device);
    EXPECT_NE(std::string(e.what()).find("index 97"), std::string::npos) << e.what();
  }
  // Through the Context as a user of --device would meet it.
  rt::ContextOptions o;
  o.device = "no-such-gpu-xyz";
  EXPECT_THROW(rt::Context{o}, Error);
}

TEST(Devices, NoDriverIsAClearDeviceError) {
  // Point the loader at a driver manifest that does not exist, then restore the environment.
  const char* old = std::getenv("VK_ICD_FILENAMES");
  const std::string saved = old ? old : "";
  setenv("VK_ICD_FILENAMES", "/nonexistent/dlsd_no_icd.json", 1);
  bool threw = false;
  try {
    rt::Context ctx;
  } catch (const Error& e) {
    threw = true;
    EXPECT_EQ(e.kind(), ErrorKind::Device);
    EXPECT_NE(std::string(e.what()).find("VK_ERROR_INCOMPATIBLE_DRIVER"), std::string::npos) << e.what();
  }
  if (old)
    setenv("VK_ICD_FILENAMES", saved.c_str(), 1);
  else
    unsetenv("VK_ICD_FILENAMES");
  EXPECT_TRUE(threw);
}

TEST(Devices, ResultNamesAreText) {
  EXPECT_EQ(rt::result_name(VK_ERROR_OUT_OF_DEVICE_MEMORY), "VK_ERROR_OUT_OF_DEVICE_MEMORY");
  try {
    rt::check(VK_ERROR_DEVICE_LOST, "vkQueueSubmit");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::Device);
    EXPECT_STREQ(e.what(), "vkQueueSubmit failed: VK_ERROR_DEVICE_LOST");
  }
}

TEST_F(VkTest, ValidationIsOnWhenInstalled) {
  // The package vulkan-validationlayers is a dependency: when its manifest is installed the
  // tests must really run with the layer.
  if (!validation_wanted()) GTEST_SKIP() << "DLSD_VK_VALIDATION=0";
  if (!std::filesystem::exists("/usr/share/vulkan/explicit_layer.d/VkLayer_khronos_validation.json"))
    GTEST_SKIP() << "VK_LAYER_KHRONOS_validation not installed";
  EXPECT_TRUE(ctx.validation_enabled());
}

}  // namespace
}  // namespace dlsd::test

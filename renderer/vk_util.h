// Internal: thin helpers over plain Vulkan handles (niagara's resources.h style).
#pragma once

#include <vulkan/vulkan.h>

#include <cstddef>
#include <cstdint>
#include <string>

#include "renderer/renderer.h"

namespace prosody::render {

const char* vkResultName(VkResult result);

// Throws RenderError naming the call, file and line, and the result.
[[noreturn]] void throwVk(VkResult result, const char* call, const char* file, int line);

#define VK_CHECK(call)                                                              \
  do {                                                                              \
    const VkResult vkCheckResult_ = (call);                                         \
    if (vkCheckResult_ != VK_SUCCESS) throwVk(vkCheckResult_, #call, __FILE__, __LINE__); \
  } while (false)

struct Buffer {
  VkBuffer buffer = VK_NULL_HANDLE;
  VkDeviceMemory memory = VK_NULL_HANDLE;
  void* mapped = nullptr;  // every buffer here is host-visible and persistently mapped
  VkDeviceSize size = 0;
};

struct Image {
  VkImage image = VK_NULL_HANDLE;
  VkDeviceMemory memory = VK_NULL_HANDLE;
  VkImageView view = VK_NULL_HANDLE;
  VkImageView rawView = VK_NULL_HANDLE;  // the same texels in another format of the class (createImage's rawFormat)
  std::byte* mapped = nullptr;            // createHostImage's: its texels, rows rowPitch bytes apart
  VkDeviceSize rowPitch = 0;
};

// The device and what every resource needs from it.
struct Context {
  VkInstance instance = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger = VK_NULL_HANDLE;
  VkPhysicalDevice physicalDevice = VK_NULL_HANDLE;
  VkPhysicalDeviceMemoryProperties memoryProperties{};
  VkDevice device = VK_NULL_HANDLE;
  uint32_t queueFamily = 0;
  VkQueue queue = VK_NULL_HANDLE;
  VkCommandPool commandPool = VK_NULL_HANDLE;
  DeviceInfo info;
  uint32_t validationMessages = 0;  // written by the debug callback
};

void createContext(Context& ctx, const RendererOptions& options);
void destroyContext(Context& ctx);

uint32_t findMemoryType(const Context& ctx, uint32_t typeBits, VkMemoryPropertyFlags required,
                        VkMemoryPropertyFlags preferred);

// Host-visible, coherent, mapped. preferCached: for readback.
Buffer createBuffer(const Context& ctx, VkDeviceSize size, VkBufferUsageFlags usage, bool preferCached = false);
void destroyBuffer(const Context& ctx, Buffer& buffer);

// rawFormat, when given, adds rawView: for an sRGB image its UNORM view, which stores what a shader
// writes without encoding it.
Image createImage(const Context& ctx, uint32_t width, uint32_t height, VkFormat format, VkImageUsageFlags usage,
                  VkSampleCountFlagBits samples, VkImageAspectFlags aspect, VkFormat rawFormat = VK_FORMAT_UNDEFINED);
// A linear single-sample image in host-visible, coherent memory, mapped, which the host reads in
// place (in VK_IMAGE_LAYOUT_GENERAL) instead of a copy into a buffer. For CPU devices, whose device
// memory is host memory; hostImageSupported() says whether the device can make one. rawFormat: as
// createImage's.
bool hostImageSupported(const Context& ctx, VkFormat format, VkImageUsageFlags usage, VkFormat rawFormat = VK_FORMAT_UNDEFINED);
Image createHostImage(const Context& ctx, uint32_t width, uint32_t height, VkFormat format, VkImageUsageFlags usage,
                      VkFormat rawFormat = VK_FORMAT_UNDEFINED);
void destroyImage(const Context& ctx, Image& image);

// Barrier builders: return filled structs for vkCmdPipelineBarrier2.
VkImageMemoryBarrier2 imageBarrier(VkImage image, VkImageAspectFlags aspect, VkPipelineStageFlags2 srcStage,
                                   VkAccessFlags2 srcAccess, VkImageLayout oldLayout, VkPipelineStageFlags2 dstStage,
                                   VkAccessFlags2 dstAccess, VkImageLayout newLayout);
// The whole of `buffer`, written at `srcStage`, made visible to the host's reads.
VkBufferMemoryBarrier2 hostReadBarrier(VkBuffer buffer, VkPipelineStageFlags2 srcStage, VkAccessFlags2 srcAccess);
void pipelineBarrier(VkCommandBuffer cmd, const VkImageMemoryBarrier2* images, uint32_t imageCount,
                     const VkBufferMemoryBarrier2* buffers = nullptr, uint32_t bufferCount = 0);

// A descriptor write for one buffer or one image (pass the other as nullptr).
VkWriteDescriptorSet descriptorWrite(VkDescriptorSet set, uint32_t binding, VkDescriptorType type,
                                     const VkDescriptorBufferInfo* buffer, const VkDescriptorImageInfo* image = nullptr);

// Submits one command buffer; signals `fence` (may be VK_NULL_HANDLE).
void submit(const Context& ctx, VkCommandBuffer cmd, VkFence fence);

// Records into a fresh command buffer, submits and waits. For uploads at load time.
template <typename Fn>
void submitNow(const Context& ctx, Fn&& record);
VkCommandBuffer beginOneShot(const Context& ctx);
void endOneShot(const Context& ctx, VkCommandBuffer cmd);

template <typename Fn>
void submitNow(const Context& ctx, Fn&& record) {
  VkCommandBuffer cmd = beginOneShot(ctx);
  record(cmd);
  endOneShot(ctx, cmd);
}

}  // namespace prosody::render

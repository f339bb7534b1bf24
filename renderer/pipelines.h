// Internal: descriptor layouts and the pipelines (backdrop; character per alpha mode; Y'CbCr planes).
#pragma once

#include "renderer/vk_util.h"

namespace prosody::render {

// Interleaved vertex as the character pipeline reads it (72 bytes).
struct Vertex {
  glm::vec3 position;
  glm::vec3 normal;
  glm::vec2 uv;
  glm::u16vec4 joints;
  glm::vec4 weights;
  glm::vec4 color;  // COLOR_0, linear; white when the mesh has none
  uint32_t morphIndex;  // its row in the mesh's packed morph deltas; PROSODY_UNMORPHED when no target moves it
};
static_assert(sizeof(Vertex) == 76);

struct Pipelines {
  VkDescriptorSetLayout frameLayout = VK_NULL_HANDLE;
  VkDescriptorSetLayout meshLayout = VK_NULL_HANDLE;
  VkPipelineLayout layout = VK_NULL_HANDLE;
  VkPipeline backdrop = VK_NULL_HANDLE;
  VkPipeline character = VK_NULL_HANDLE;      // alphaMode OPAQUE: no discard, so depth is tested before shading
  VkPipeline characterPlain = VK_NULL_HANDLE;  // OPAQUE for meshes with no texture and no vertex colour
  VkPipeline characterMask = VK_NULL_HANDLE;  // alphaMode MASK: fragments under the cutoff are discarded
  VkPipeline characterBlend = VK_NULL_HANDLE;  // alphaMode BLEND: blended over what is drawn, no depth writes
  // What the pipelines draw into: characterPipeline() makes each character pipeline when a mesh first
  // needs it, so a character without such materials never compiles their shaders.
  VkFormat colorFormat = VK_FORMAT_UNDEFINED;
  VkFormat depthFormat = VK_FORMAT_UNDEFINED;
  VkSampleCountFlagBits samples = VK_SAMPLE_COUNT_1_BIT;
  // Not VK_FORMAT_UNDEFINED: the backdrop, OPAQUE and MASK pipelines draw into this view of the
  // colour attachment (UNORM for an sRGB colorFormat) and their shaders encode sRGB themselves.
  VkFormat encodedFormat = VK_FORMAT_UNDEFINED;
  bool encodes() const { return encodedFormat != VK_FORMAT_UNDEFINED; }
  // The Y'CbCr 4:2:0 conversion (yuv420.comp), made by createPlanesPipeline for a renderer whose
  // frames go to H.264: its own set (the frame, the planes) and push constants.
  VkDescriptorSetLayout planesSetLayout = VK_NULL_HANDLE;
  VkPipelineLayout planesLayout = VK_NULL_HANDLE;
  VkPipeline planes = VK_NULL_HANDLE;
};

Pipelines createPipelines(const Context& ctx, VkFormat colorFormat, VkFormat depthFormat, VkSampleCountFlagBits samples,
                          VkFormat encodedFormat = VK_FORMAT_UNDEFINED);
// The character pipeline for one alpha mode (PROSODY_ALPHA_*); plain: for meshes with no texture and
// no vertex colour (PROSODY_CONSTANT_PLAIN).
VkPipeline characterPipeline(const Context& ctx, const Pipelines& p, int32_t alphaMode, bool plain = false);
void createPlanesPipeline(const Context& ctx, Pipelines& p);
void destroyPipelines(const Context& ctx, Pipelines& p);

}  // namespace prosody::render

#include "renderer/pipelines.h"

#include <array>
#include <cstddef>
#include <cstdint>

#include "shaders/backdrop_frag.spv.h"
#include "shaders/backdrop_vert.spv.h"
#include "shaders/character_frag.spv.h"
#include "shaders/character_vert.spv.h"
#include "shaders/yuv420_comp.spv.h"
#include "shaders/interface.h"

namespace prosody::render {
namespace {

template <size_t N>
VkShaderModule createModule(const Context& ctx, const uint32_t (&code)[N]) {
  VkShaderModuleCreateInfo info{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
  info.codeSize = sizeof(code);
  info.pCode = code;
  VkShaderModule module;
  VK_CHECK(vkCreateShaderModule(ctx.device, &info, nullptr, &module));
  return module;
}

VkDescriptorSetLayout createSetLayout(const Context& ctx, std::span<const VkDescriptorSetLayoutBinding> bindings) {
  VkDescriptorSetLayoutCreateInfo info{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
  info.bindingCount = static_cast<uint32_t>(bindings.size());
  info.pBindings = bindings.data();
  VkDescriptorSetLayout layout;
  VK_CHECK(vkCreateDescriptorSetLayout(ctx.device, &info, nullptr, &layout));
  return layout;
}

struct PipelineDesc {
  VkShaderModule vert;
  VkShaderModule frag;
  bool vertexInput;
  bool depthWrite;  // the character writes depth; the backdrop only tests against it
  bool blend = false;  // premultiplied-free "over": src alpha, one minus src alpha
  int32_t alphaMode = PROSODY_ALPHA_OPAQUE;  // character.frag's specialisation constant
  VkBool32 encodeSrgb = VK_FALSE;            // PROSODY_CONSTANT_ENCODE_SRGB
  VkBool32 plain = VK_FALSE;                 // PROSODY_CONSTANT_PLAIN
};

VkPipeline createPipeline(const Context& ctx, VkPipelineLayout layout, const PipelineDesc& desc, VkFormat colorFormat,
                          VkFormat depthFormat, VkSampleCountFlagBits samples) {
  std::array<VkPipelineShaderStageCreateInfo, 2> stages{};
  stages[0] = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO, nullptr, 0, VK_SHADER_STAGE_VERTEX_BIT, desc.vert,
               "main", nullptr};
  struct Constants {
    int32_t alphaMode;
    VkBool32 encodeSrgb;
    VkBool32 plain;
  } constants{desc.alphaMode, desc.encodeSrgb, desc.plain};
  const std::array<VkSpecializationMapEntry, 3> entries{{
      {PROSODY_CONSTANT_ALPHA_MODE, offsetof(Constants, alphaMode), sizeof(int32_t)},
      {PROSODY_CONSTANT_ENCODE_SRGB, offsetof(Constants, encodeSrgb), sizeof(VkBool32)},
      {PROSODY_CONSTANT_PLAIN, offsetof(Constants, plain), sizeof(VkBool32)},
  }};
  const VkSpecializationInfo specialization{static_cast<uint32_t>(entries.size()), entries.data(), sizeof(constants),
                                            &constants};
  stages[1] = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO, nullptr, 0, VK_SHADER_STAGE_FRAGMENT_BIT, desc.frag,
               "main", &specialization};

  const VkVertexInputBindingDescription binding{0, sizeof(Vertex), VK_VERTEX_INPUT_RATE_VERTEX};
  const std::array<VkVertexInputAttributeDescription, 7> attributes{{
      {0, 0, VK_FORMAT_R32G32B32_SFLOAT, offsetof(Vertex, position)},
      {1, 0, VK_FORMAT_R32G32B32_SFLOAT, offsetof(Vertex, normal)},
      {2, 0, VK_FORMAT_R32G32_SFLOAT, offsetof(Vertex, uv)},
      {3, 0, VK_FORMAT_R16G16B16A16_UINT, offsetof(Vertex, joints)},
      {4, 0, VK_FORMAT_R32G32B32A32_SFLOAT, offsetof(Vertex, weights)},
      {5, 0, VK_FORMAT_R32G32B32A32_SFLOAT, offsetof(Vertex, color)},
      {6, 0, VK_FORMAT_R32_UINT, offsetof(Vertex, morphIndex)},
  }};
  VkPipelineVertexInputStateCreateInfo vertexInput{VK_STRUCTURE_TYPE_PIPELINE_VERTEX_INPUT_STATE_CREATE_INFO};
  if (desc.vertexInput) {
    vertexInput.vertexBindingDescriptionCount = 1;
    vertexInput.pVertexBindingDescriptions = &binding;
    vertexInput.vertexAttributeDescriptionCount = static_cast<uint32_t>(attributes.size());
    vertexInput.pVertexAttributeDescriptions = attributes.data();
  }
  VkPipelineInputAssemblyStateCreateInfo assembly{VK_STRUCTURE_TYPE_PIPELINE_INPUT_ASSEMBLY_STATE_CREATE_INFO};
  assembly.topology = VK_PRIMITIVE_TOPOLOGY_TRIANGLE_LIST;
  VkPipelineViewportStateCreateInfo viewport{VK_STRUCTURE_TYPE_PIPELINE_VIEWPORT_STATE_CREATE_INFO};
  viewport.viewportCount = 1;
  viewport.scissorCount = 1;
  VkPipelineRasterizationStateCreateInfo raster{VK_STRUCTURE_TYPE_PIPELINE_RASTERIZATION_STATE_CREATE_INFO};
  raster.polygonMode = VK_POLYGON_MODE_FILL;
  raster.cullMode = VK_CULL_MODE_NONE;  // dynamic: back faces are culled unless the material is double-sided
  raster.frontFace = VK_FRONT_FACE_COUNTER_CLOCKWISE;
  raster.lineWidth = 1.0f;
  VkPipelineMultisampleStateCreateInfo multisample{VK_STRUCTURE_TYPE_PIPELINE_MULTISAMPLE_STATE_CREATE_INFO};
  multisample.rasterizationSamples = samples;
  VkPipelineDepthStencilStateCreateInfo depth{VK_STRUCTURE_TYPE_PIPELINE_DEPTH_STENCIL_STATE_CREATE_INFO};
  depth.depthTestEnable = VK_TRUE;
  depth.depthWriteEnable = desc.depthWrite;
  depth.depthCompareOp = desc.depthWrite || desc.blend ? VK_COMPARE_OP_LESS : VK_COMPARE_OP_LESS_OR_EQUAL;
  VkPipelineColorBlendAttachmentState blendAttachment{};
  if (desc.blend) {
    blendAttachment.blendEnable = VK_TRUE;
    blendAttachment.srcColorBlendFactor = VK_BLEND_FACTOR_SRC_ALPHA;
    blendAttachment.dstColorBlendFactor = VK_BLEND_FACTOR_ONE_MINUS_SRC_ALPHA;
    blendAttachment.colorBlendOp = VK_BLEND_OP_ADD;
    blendAttachment.srcAlphaBlendFactor = VK_BLEND_FACTOR_ONE;
    blendAttachment.dstAlphaBlendFactor = VK_BLEND_FACTOR_ONE_MINUS_SRC_ALPHA;
    blendAttachment.alphaBlendOp = VK_BLEND_OP_ADD;
  }
  blendAttachment.colorWriteMask =
      VK_COLOR_COMPONENT_R_BIT | VK_COLOR_COMPONENT_G_BIT | VK_COLOR_COMPONENT_B_BIT | VK_COLOR_COMPONENT_A_BIT;
  VkPipelineColorBlendStateCreateInfo blend{VK_STRUCTURE_TYPE_PIPELINE_COLOR_BLEND_STATE_CREATE_INFO};
  blend.attachmentCount = 1;
  blend.pAttachments = &blendAttachment;
  const std::array<VkDynamicState, 3> dynamicStates{VK_DYNAMIC_STATE_VIEWPORT, VK_DYNAMIC_STATE_SCISSOR, VK_DYNAMIC_STATE_CULL_MODE};
  VkPipelineDynamicStateCreateInfo dynamic{VK_STRUCTURE_TYPE_PIPELINE_DYNAMIC_STATE_CREATE_INFO};
  dynamic.dynamicStateCount = static_cast<uint32_t>(dynamicStates.size());
  dynamic.pDynamicStates = dynamicStates.data();
  VkPipelineRenderingCreateInfo rendering{VK_STRUCTURE_TYPE_PIPELINE_RENDERING_CREATE_INFO};
  rendering.colorAttachmentCount = 1;
  rendering.pColorAttachmentFormats = &colorFormat;
  rendering.depthAttachmentFormat = depthFormat;

  VkGraphicsPipelineCreateInfo info{VK_STRUCTURE_TYPE_GRAPHICS_PIPELINE_CREATE_INFO};
  info.pNext = &rendering;
  info.stageCount = static_cast<uint32_t>(stages.size());
  info.pStages = stages.data();
  info.pVertexInputState = &vertexInput;
  info.pInputAssemblyState = &assembly;
  info.pViewportState = &viewport;
  info.pRasterizationState = &raster;
  info.pMultisampleState = &multisample;
  info.pDepthStencilState = &depth;
  info.pColorBlendState = &blend;
  info.pDynamicState = &dynamic;
  info.layout = layout;
  VkPipeline pipeline;
  VK_CHECK(vkCreateGraphicsPipelines(ctx.device, VK_NULL_HANDLE, 1, &info, nullptr, &pipeline));
  return pipeline;
}

}  // namespace

VkPipeline characterPipeline(const Context& ctx, const Pipelines& p, int32_t alphaMode, bool plain) {
  VkShaderModule vert = createModule(ctx, kSpirv_character_vert);
  VkShaderModule frag = createModule(ctx, kSpirv_character_frag);
  const bool blend = alphaMode == PROSODY_ALPHA_BLEND;
  VkPipeline pipeline = VK_NULL_HANDLE;
  try {
    // Blending needs the destination in linear light: the BLEND pipeline draws through the sRGB format.
    const bool encode = p.encodes() && !blend;
    pipeline = createPipeline(ctx, p.layout, {vert, frag, true, !blend, blend, alphaMode, encode, plain},
                              encode ? p.encodedFormat : p.colorFormat, p.depthFormat, p.samples);
  } catch (...) {
    vkDestroyShaderModule(ctx.device, vert, nullptr);
    vkDestroyShaderModule(ctx.device, frag, nullptr);
    throw;
  }
  vkDestroyShaderModule(ctx.device, vert, nullptr);
  vkDestroyShaderModule(ctx.device, frag, nullptr);
  return pipeline;
}

Pipelines createPipelines(const Context& ctx, VkFormat colorFormat, VkFormat depthFormat, VkSampleCountFlagBits samples,
                          VkFormat encodedFormat) {
  Pipelines p;
  const VkShaderStageFlags vf = VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT;
  const std::array<VkDescriptorSetLayoutBinding, 3> frameBindings{{
      {PROSODY_BINDING_SCENE, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, 1, vf, nullptr},
      {PROSODY_BINDING_PALETTE, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 1, VK_SHADER_STAGE_VERTEX_BIT, nullptr},
      {PROSODY_BINDING_ACTIVE_MORPHS, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 1, VK_SHADER_STAGE_VERTEX_BIT, nullptr},
  }};
  const std::array<VkDescriptorSetLayoutBinding, 2> meshBindings{{
      {PROSODY_BINDING_MORPHS, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 1, VK_SHADER_STAGE_VERTEX_BIT, nullptr},
      {PROSODY_BINDING_BASE_COLOR, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 1, VK_SHADER_STAGE_FRAGMENT_BIT, nullptr},
  }};
  p.frameLayout = createSetLayout(ctx, frameBindings);
  p.meshLayout = createSetLayout(ctx, meshBindings);

  const std::array<VkDescriptorSetLayout, 2> setLayouts{p.frameLayout, p.meshLayout};
  const VkPushConstantRange push{vf, 0, sizeof(gpu::DrawConstants)};
  VkPipelineLayoutCreateInfo layoutInfo{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  layoutInfo.setLayoutCount = static_cast<uint32_t>(setLayouts.size());
  layoutInfo.pSetLayouts = setLayouts.data();
  layoutInfo.pushConstantRangeCount = 1;
  layoutInfo.pPushConstantRanges = &push;
  VK_CHECK(vkCreatePipelineLayout(ctx.device, &layoutInfo, nullptr, &p.layout));

  p.colorFormat = colorFormat;
  p.depthFormat = depthFormat;
  p.samples = samples;
  p.encodedFormat = encodedFormat;
  VkShaderModule backdropVert = createModule(ctx, kSpirv_backdrop_vert);
  VkShaderModule backdropFrag = createModule(ctx, kSpirv_backdrop_frag);
  p.backdrop = createPipeline(ctx, p.layout, {backdropVert, backdropFrag, false, false, false, PROSODY_ALPHA_OPAQUE, p.encodes()},
                              p.encodes() ? encodedFormat : colorFormat, depthFormat, samples);
  for (VkShaderModule m : {backdropVert, backdropFrag}) vkDestroyShaderModule(ctx.device, m, nullptr);
  return p;
}

void createPlanesPipeline(const Context& ctx, Pipelines& p) {
  const std::array<VkDescriptorSetLayoutBinding, 2> bindings{{
      {PROSODY_BINDING_PLANES_FRAME, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr},
      {PROSODY_BINDING_PLANES_OUT, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr},
  }};
  p.planesSetLayout = createSetLayout(ctx, bindings);
  const VkPushConstantRange push{VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(gpu::PlanesConstants)};
  VkPipelineLayoutCreateInfo layoutInfo{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  layoutInfo.setLayoutCount = 1;
  layoutInfo.pSetLayouts = &p.planesSetLayout;
  layoutInfo.pushConstantRangeCount = 1;
  layoutInfo.pPushConstantRanges = &push;
  VK_CHECK(vkCreatePipelineLayout(ctx.device, &layoutInfo, nullptr, &p.planesLayout));
  VkShaderModule module = createModule(ctx, kSpirv_yuv420_comp);
  VkComputePipelineCreateInfo info{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
  info.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO, nullptr, 0, VK_SHADER_STAGE_COMPUTE_BIT, module, "main", nullptr};
  info.layout = p.planesLayout;
  const VkResult made = vkCreateComputePipelines(ctx.device, VK_NULL_HANDLE, 1, &info, nullptr, &p.planes);
  vkDestroyShaderModule(ctx.device, module, nullptr);
  VK_CHECK(made);
}

void destroyPipelines(const Context& ctx, Pipelines& p) {
  if (p.planes) vkDestroyPipeline(ctx.device, p.planes, nullptr);
  if (p.planesLayout) vkDestroyPipelineLayout(ctx.device, p.planesLayout, nullptr);
  if (p.planesSetLayout) vkDestroyDescriptorSetLayout(ctx.device, p.planesSetLayout, nullptr);
  if (p.character) vkDestroyPipeline(ctx.device, p.character, nullptr);
  if (p.characterPlain) vkDestroyPipeline(ctx.device, p.characterPlain, nullptr);
  if (p.characterMask) vkDestroyPipeline(ctx.device, p.characterMask, nullptr);
  if (p.characterBlend) vkDestroyPipeline(ctx.device, p.characterBlend, nullptr);
  if (p.backdrop) vkDestroyPipeline(ctx.device, p.backdrop, nullptr);
  if (p.layout) vkDestroyPipelineLayout(ctx.device, p.layout, nullptr);
  if (p.meshLayout) vkDestroyDescriptorSetLayout(ctx.device, p.meshLayout, nullptr);
  if (p.frameLayout) vkDestroyDescriptorSetLayout(ctx.device, p.frameLayout, nullptr);
  p = Pipelines{};
}

}  // namespace prosody::render

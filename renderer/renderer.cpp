#include "renderer/renderer.h"
#include "renderer/renderer_impl.h"

#include <algorithm>
#include <array>
#include <cstring>
#include <limits>
#include <optional>
#include <vector>

#include <glm/gtc/matrix_transform.hpp>

#include "renderer/pipelines.h"
#include "renderer/vk_util.h"
#include "shaders/interface.h"

namespace prosody::render {
namespace {

// Light rig in camera space (x right, y up, z towards the viewer), so every framing is lit the same:
// a warm key from upper left, a cool fill from the right, a rim from behind and above.
struct LightRig {
  glm::vec3 keyDirection{-0.55f, 0.60f, 0.60f};
  glm::vec3 keyColor{1.65f, 1.55f, 1.42f};
  glm::vec3 fillDirection{0.80f, 0.10f, 0.45f};
  glm::vec3 fillColor{0.38f, 0.44f, 0.55f};
  glm::vec3 rimDirection{0.35f, 0.55f, -0.80f};
  glm::vec3 rimColor{1.10f, 1.10f, 1.15f};
};

}  // namespace

size_t bytesPerPixel(PixelFormat format) { return format == PixelFormat::Srgb8 ? 4 : 8; }

PlaneLayout planeLayout(uint32_t width, uint32_t height) {
  // yuv420.comp writes 8x2-pixel blocks as whole words: luma rows padded to 8 samples, rows to 2.
  PlaneLayout l;
  l.yStride = (width + 7u) & ~7u;
  l.cStride = l.yStride / 2;
  const size_t rows = (size_t(height) + 1) & ~size_t(1);
  l.cbOffset = size_t(l.yStride) * rows;
  l.crOffset = l.cbOffset + size_t(l.cStride) * rows / 2;
  l.bytes = l.crOffset + size_t(l.cStride) * rows / 2;
  return l;
}

Renderer::Impl::Impl(const RendererOptions& o) : options(o) {
  if (o.width == 0 || o.height == 0 || o.width > 16384 || o.height > 16384)
    throw std::invalid_argument("image size must be 1..16384 pixels on each side");
  if (o.samples != 1 && o.samples != 4) throw std::invalid_argument("MSAA samples must be 1 or 4");
  if (o.yuvPlanes && o.format != PixelFormat::Srgb8) throw std::invalid_argument("Y'CbCr planes come from Srgb8 frames only");
  createContext(ctx, o);
  try {
    init();
  } catch (...) {
    destroy();
    throw;
  }
}

void Renderer::Impl::init() {
  samples = options.samples == 4 ? VK_SAMPLE_COUNT_4_BIT : VK_SAMPLE_COUNT_1_BIT;
  const VkFormat format = colorFormat(options.format);
  VkImageFormatProperties props;
  VK_CHECK(vkGetPhysicalDeviceImageFormatProperties(ctx.physicalDevice, format, VK_IMAGE_TYPE_2D, VK_IMAGE_TILING_OPTIMAL,
                                                    VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT, 0, &props));
  if (!(props.sampleCounts & samples)) samples = VK_SAMPLE_COUNT_1_BIT;

  // With MSAA an sRGB attachment is drawn through its UNORM view, the shaders encoding (interface.h,
  // PROSODY_CONSTANT_ENCODE_SRGB), and resolved by vkCmdResolveImage in the sRGB format.
  const VkFormat encodedFormat =
      samples != VK_SAMPLE_COUNT_1_BIT && format == VK_FORMAT_R8G8B8A8_SRGB ? VK_FORMAT_R8G8B8A8_UNORM : VK_FORMAT_UNDEFINED;
  pipelines = createPipelines(ctx, format, kDepthFormat, samples, encodedFormat);
  depth = createImage(ctx, options.width, options.height, kDepthFormat, VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT, samples,
                      VK_IMAGE_ASPECT_DEPTH_BIT);
  hostRead = options.readInPlace && ctx.info.type == "cpu" && hostImageSupported(ctx, format, resolvedUsage(), rawResolvedFormat());
  if (options.yuvPlanes) createPlanesPipeline(ctx, pipelines);

  VkSamplerCreateInfo samplerInfo{VK_STRUCTURE_TYPE_SAMPLER_CREATE_INFO};
  samplerInfo.magFilter = VK_FILTER_LINEAR;
  samplerInfo.minFilter = VK_FILTER_LINEAR;
  samplerInfo.mipmapMode = VK_SAMPLER_MIPMAP_MODE_NEAREST;
  samplerInfo.addressModeU = samplerInfo.addressModeV = samplerInfo.addressModeW = VK_SAMPLER_ADDRESS_MODE_REPEAT;
  samplerInfo.maxLod = 0.0f;
  VK_CHECK(vkCreateSampler(ctx.device, &samplerInfo, nullptr, &sampler));
  // Untextured meshes read the 1x1 white texture: nearest and clamped, which llvmpipe samples
  // with less code than a filtered, repeating lookup (the shader samples whether or not the
  // mesh has a texture; its branches are masks, not jumps).
  samplerInfo.magFilter = samplerInfo.minFilter = VK_FILTER_NEAREST;
  samplerInfo.addressModeU = samplerInfo.addressModeV = samplerInfo.addressModeW = VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE;
  VK_CHECK(vkCreateSampler(ctx.device, &samplerInfo, nullptr, &whiteSampler));
  const TextureData whiteData{1, 1, {255, 255, 255, 255}, false};
  white = uploadTexture(whiteData);

  createSlot(slots[0]);
}

void Renderer::Impl::createSlot(Slot& slot) {
  try {
    makeSlot(slot);
  } catch (...) {
    destroySlot(slot);  // a later frame may try again from nothing
    throw;
  }
}

void Renderer::Impl::makeSlot(Slot& slot) {
  const VkFormat format = colorFormat(options.format);
  const uint32_t w = options.width, h = options.height;
  if (samples != VK_SAMPLE_COUNT_1_BIT)
    slot.msaaColor = createImage(ctx, w, h, format,
                                 VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT,
                                 samples, VK_IMAGE_ASPECT_COLOR_BIT, pipelines.encodedFormat);
  if (hostRead) {
    slot.resolved = createHostImage(ctx, w, h, format, resolvedUsage(), rawResolvedFormat());
  } else {
    slot.resolved = createImage(ctx, w, h, format, resolvedUsage(), VK_SAMPLE_COUNT_1_BIT, VK_IMAGE_ASPECT_COLOR_BIT, rawResolvedFormat());
    slot.readback = createBuffer(ctx, VkDeviceSize(w) * h * bytesPerPixel(options.format), VK_BUFFER_USAGE_TRANSFER_DST_BIT, true);
  }
  if (options.yuvPlanes) makePlanes(slot);
  slot.scene = createBuffer(ctx, sizeof(gpu::SceneUniforms), VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT);
  slot.palette = createBuffer(ctx, 256 * sizeof(glm::mat4), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
  slot.activeMorphs = createBuffer(ctx, 256 * sizeof(gpu::ActiveMorph), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);

  const std::array<VkDescriptorPoolSize, 2> sizes{{{VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, 1},
                                                   {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 2}}};
  slot.frameSet = onlySet(sizes, pipelines.frameLayout, slot.framePool);
  writeFrameSet(slot);

  VkCommandBufferAllocateInfo cmdAlloc{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  cmdAlloc.commandPool = ctx.commandPool;
  cmdAlloc.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  cmdAlloc.commandBufferCount = 1;
  VK_CHECK(vkAllocateCommandBuffers(ctx.device, &cmdAlloc, &slot.cmd));
  VkFenceCreateInfo fenceInfo{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  VK_CHECK(vkCreateFence(ctx.device, &fenceInfo, nullptr, &slot.fence));
}

// A pool holding one set of `layout` (its descriptors `sizes`), made into `pool`, and the set.
VkDescriptorSet Renderer::Impl::onlySet(std::span<const VkDescriptorPoolSize> sizes, VkDescriptorSetLayout layout, VkDescriptorPool& pool) {
  VkDescriptorPoolCreateInfo poolInfo{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
  poolInfo.maxSets = 1;
  poolInfo.poolSizeCount = static_cast<uint32_t>(sizes.size());
  poolInfo.pPoolSizes = sizes.data();
  VK_CHECK(vkCreateDescriptorPool(ctx.device, &poolInfo, nullptr, &pool));
  VkDescriptorSetAllocateInfo alloc{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
  alloc.descriptorPool = pool;
  alloc.descriptorSetCount = 1;
  alloc.pSetLayouts = &layout;
  VkDescriptorSet set = VK_NULL_HANDLE;
  VK_CHECK(vkAllocateDescriptorSets(ctx.device, &alloc, &set));
  return set;
}

// The slot's planes buffer and the set yuv420.comp reads its frame and writes them through.
void Renderer::Impl::makePlanes(Slot& slot) {
  slot.planes = createBuffer(ctx, planeLayout().bytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, true);
  const std::array<VkDescriptorPoolSize, 2> sizes{{{VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 1},
                                                   {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 1}}};
  slot.planesSet = onlySet(sizes, pipelines.planesSetLayout, slot.planesPool);
  // Read with texelFetch (the sampler's filter does not matter).
  const VkDescriptorImageInfo frameInfo{whiteSampler, slot.resolved.rawView, planesReadLayout()};
  const VkDescriptorBufferInfo planesInfo{slot.planes.buffer, 0, slot.planes.size};
  const std::array<VkWriteDescriptorSet, 2> writes{
      descriptorWrite(slot.planesSet, PROSODY_BINDING_PLANES_FRAME, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, nullptr, &frameInfo),
      descriptorWrite(slot.planesSet, PROSODY_BINDING_PLANES_OUT, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, &planesInfo)};
  vkUpdateDescriptorSets(ctx.device, static_cast<uint32_t>(writes.size()), writes.data(), 0, nullptr);
}

void Renderer::Impl::destroySlot(Slot& slot) {
  if (slot.planesPool) vkDestroyDescriptorPool(ctx.device, slot.planesPool, nullptr);
  destroyBuffer(ctx, slot.planes);
  if (slot.framePool) vkDestroyDescriptorPool(ctx.device, slot.framePool, nullptr);
  if (slot.fence) vkDestroyFence(ctx.device, slot.fence, nullptr);
  destroyBuffer(ctx, slot.activeMorphs);
  destroyBuffer(ctx, slot.palette);
  destroyBuffer(ctx, slot.scene);
  destroyBuffer(ctx, slot.readback);
  destroyImage(ctx, slot.resolved);
  destroyImage(ctx, slot.msaaColor);
  if (slot.cmd) vkFreeCommandBuffers(ctx.device, ctx.commandPool, 1, &slot.cmd);
  slot = Slot{};
}

void Renderer::Impl::destroy() {
  if (ctx.device) vkDeviceWaitIdle(ctx.device);
  if (ctx.device) {
    for (GpuMesh& m : meshes) destroyMesh(m);
    for (Image& t : textures) destroyImage(ctx, t);
    for (VkDescriptorPool pool : meshPools) vkDestroyDescriptorPool(ctx.device, pool, nullptr);
    for (Slot& slot : slots) destroySlot(slot);
    if (sampler) vkDestroySampler(ctx.device, sampler, nullptr);
    if (whiteSampler) vkDestroySampler(ctx.device, whiteSampler, nullptr);
    destroyImage(ctx, white);
    destroyImage(ctx, backdropImage);
    destroyImage(ctx, depth);
    destroyPipelines(ctx, pipelines);
  }
  meshes.clear();
  meshPools.clear();
  destroyContext(ctx);
}

void Renderer::Impl::writeFrameSet(Slot& slot) {
  const VkDescriptorBufferInfo sceneInfo{slot.scene.buffer, 0, slot.scene.size};
  const VkDescriptorBufferInfo paletteInfo{slot.palette.buffer, 0, slot.palette.size};
  const VkDescriptorBufferInfo morphInfo{slot.activeMorphs.buffer, 0, slot.activeMorphs.size};
  const std::array<VkWriteDescriptorSet, 3> writes{
      descriptorWrite(slot.frameSet, PROSODY_BINDING_SCENE, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, &sceneInfo),
      descriptorWrite(slot.frameSet, PROSODY_BINDING_PALETTE, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, &paletteInfo),
      descriptorWrite(slot.frameSet, PROSODY_BINDING_ACTIVE_MORPHS, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, &morphInfo)};
  vkUpdateDescriptorSets(ctx.device, static_cast<uint32_t>(writes.size()), writes.data(), 0, nullptr);
}

Image Renderer::Impl::uploadTexture(const TextureData& data) {
  if (data.width == 0 || data.height == 0 || data.rgba.size() != size_t(data.width) * data.height * 4)
    throw std::invalid_argument("texture size does not match its pixel data");
  const VkFormat format = data.srgb ? VK_FORMAT_R8G8B8A8_SRGB : VK_FORMAT_R8G8B8A8_UNORM;
  Image img = createImage(ctx, data.width, data.height, format, VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT,
                          VK_SAMPLE_COUNT_1_BIT, VK_IMAGE_ASPECT_COLOR_BIT);
  Buffer staging = createBuffer(ctx, data.rgba.size(), VK_BUFFER_USAGE_TRANSFER_SRC_BIT);
  std::memcpy(staging.mapped, data.rgba.data(), data.rgba.size());
  try {
    submitNow(ctx, [&](VkCommandBuffer c) {
      VkImageMemoryBarrier2 toCopy = imageBarrier(img.image, VK_IMAGE_ASPECT_COLOR_BIT, VK_PIPELINE_STAGE_2_NONE, 0,
                                                  VK_IMAGE_LAYOUT_UNDEFINED, VK_PIPELINE_STAGE_2_COPY_BIT,
                                                  VK_ACCESS_2_TRANSFER_WRITE_BIT, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL);
      pipelineBarrier(c, &toCopy, 1);
      VkBufferImageCopy region{};
      region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
      region.imageExtent = {data.width, data.height, 1};
      vkCmdCopyBufferToImage(c, staging.buffer, img.image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &region);
      VkImageMemoryBarrier2 toRead = imageBarrier(img.image, VK_IMAGE_ASPECT_COLOR_BIT, VK_PIPELINE_STAGE_2_COPY_BIT,
                                                  VK_ACCESS_2_TRANSFER_WRITE_BIT, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                                                  VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT, VK_ACCESS_2_SHADER_SAMPLED_READ_BIT,
                                                  VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL);
      pipelineBarrier(c, &toRead, 1);
    });
  } catch (...) {
    destroyBuffer(ctx, staging);
    destroyImage(ctx, img);
    throw;
  }
  destroyBuffer(ctx, staging);
  return img;
}

TextureId Renderer::Impl::addTexture(const TextureData& data) {
  textures.push_back(uploadTexture(data));
  return static_cast<TextureId>(textures.size() - 1);
}

VkDescriptorSet Renderer::Impl::allocateMeshSet() {
  if (meshSetsInLastPool == kMeshSetsPerPool) {
    const std::array<VkDescriptorPoolSize, 2> sizes{{{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, kMeshSetsPerPool},
                                                     {VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, kMeshSetsPerPool}}};
    VkDescriptorPoolCreateInfo info{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
    info.maxSets = kMeshSetsPerPool;
    info.poolSizeCount = static_cast<uint32_t>(sizes.size());
    info.pPoolSizes = sizes.data();
    VkDescriptorPool pool;
    VK_CHECK(vkCreateDescriptorPool(ctx.device, &info, nullptr, &pool));
    meshPools.push_back(pool);
    meshSetsInLastPool = 0;
  }
  VkDescriptorSetAllocateInfo alloc{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
  alloc.descriptorPool = meshPools.back();
  alloc.descriptorSetCount = 1;
  alloc.pSetLayouts = &pipelines.meshLayout;
  VkDescriptorSet set;
  VK_CHECK(vkAllocateDescriptorSets(ctx.device, &alloc, &set));
  ++meshSetsInLastPool;
  return set;
}

MeshId Renderer::Impl::addMesh(const MeshData& m) {
  const size_t v = m.positions.size();
  auto sized = [v](size_t n, bool optional) { return n == v || (optional && n == 0); };
  if (v == 0 || m.indices.empty() || m.indices.size() % 3 != 0) throw std::invalid_argument("mesh has no triangles");
  if (!sized(m.normals.size(), false) || !sized(m.uvs.size(), true) || !sized(m.joints.size(), true) || !sized(m.colors.size(), true) ||
      m.weights.size() != m.joints.size())
    throw std::invalid_argument("mesh attribute counts differ from the position count");
  if (m.morphPositions.size() != size_t(m.morphTargetCount) * m.morphVertices.size() ||
      (!m.morphNormals.empty() && m.morphNormals.size() != m.morphPositions.size()))
    throw std::invalid_argument("morph target deltas do not match targets x moved vertices");
  for (size_t r = 0; r < m.morphVertices.size(); ++r)
    if (m.morphVertices[r] >= v || (r > 0 && m.morphVertices[r] <= m.morphVertices[r - 1]))
      throw std::invalid_argument("morph vertices out of range or not ascending");
  for (uint32_t i : m.indices) {
    if (i >= v) throw std::invalid_argument("mesh index out of range");
  }

  GpuMesh g;
  g.vertexCount = static_cast<uint32_t>(v);
  g.indexCount = g.indexCapacity = static_cast<uint32_t>(m.indices.size());
  g.morphCount = m.morphTargetCount;
  g.baseColor = m.baseColor;
  g.roughness = m.roughness;
  g.alphaMode = m.alphaMode;
  if (m.baseColorTexture != kNoTexture && m.baseColorTexture >= textures.size()) throw std::invalid_argument("mesh names an unknown texture");
  g.plain = m.colors.empty() && m.baseColorTexture == kNoTexture;
  g.alphaCutoff = m.alphaCutoff;
  g.unlit = m.unlit;
  g.doubleSided = m.doubleSided;
  g.uvTransform = m.uvTransform;
  g.bounds = SkinBounds(m.positions, m.joints, m.weights, m.morphTargetCount, m.morphPositions);
  if (m.alphaMode == AlphaMode::Opaque && g.plain && !pipelines.characterPlain)
    pipelines.characterPlain = characterPipeline(ctx, pipelines, PROSODY_ALPHA_OPAQUE, true);
  if (m.alphaMode == AlphaMode::Opaque && !g.plain && !pipelines.character)
    pipelines.character = characterPipeline(ctx, pipelines, PROSODY_ALPHA_OPAQUE);
  if (m.alphaMode == AlphaMode::Mask && !pipelines.characterMask)
    pipelines.characterMask = characterPipeline(ctx, pipelines, PROSODY_ALPHA_MASK);
  if (m.alphaMode == AlphaMode::Blend && !pipelines.characterBlend)
    pipelines.characterBlend = characterPipeline(ctx, pipelines, PROSODY_ALPHA_BLEND);
  // Morph deltas by row, a row per vertex some target moves (MeshData::morphVertices); the other
  // vertices skip the shader's morph loop. A target of zeros only is never bound.
  std::vector<uint32_t> morphRow(v, PROSODY_UNMORPHED);
  g.morphStride = static_cast<uint32_t>(m.morphVertices.size());
  for (uint32_t r = 0; r < g.morphStride; ++r) morphRow[m.morphVertices[r]] = r;
  g.targetMoves.assign(m.morphTargetCount, 0);
  for (uint32_t t = 0; t < m.morphTargetCount; ++t)
    for (size_t r = 0, at = size_t(t) * g.morphStride; r < g.morphStride && !g.targetMoves[t]; ++r, ++at)
      g.targetMoves[t] = m.morphPositions[at] != glm::vec3(0.0f) || (!m.morphNormals.empty() && m.morphNormals[at] != glm::vec3(0.0f));
  try {
    g.vertices = createBuffer(ctx, v * sizeof(Vertex), VK_BUFFER_USAGE_VERTEX_BUFFER_BIT);
    auto* out = static_cast<Vertex*>(g.vertices.mapped);
    for (size_t i = 0; i < v; ++i) {
      Vertex vert{m.positions[i], m.normals[i], m.uvs.empty() ? glm::vec2(0.0f) : m.uvs[i],
                  m.joints.empty() ? glm::u16vec4(0) : m.joints[i],
                  m.weights.empty() ? glm::vec4(1, 0, 0, 0) : m.weights[i], m.colors.empty() ? glm::vec4(1.0f) : m.colors[i], morphRow[i]};
      for (int k = 0; k < 4; ++k) {
        if (vert.weights[k] > 0.0f) g.maxJoint = std::max<uint32_t>(g.maxJoint, vert.joints[k]);
        else vert.joints[k] = 0;  // unweighted slots must not point past a short palette
      }
      out[i] = vert;
    }
    g.indices = createBuffer(ctx, m.indices.size() * sizeof(uint32_t), VK_BUFFER_USAGE_INDEX_BUFFER_BIT);
    std::memcpy(g.indices.mapped, m.indices.data(), m.indices.size() * sizeof(uint32_t));
    const size_t rows = size_t(g.morphStride) * m.morphTargetCount;
    g.morphs = createBuffer(ctx, std::max<size_t>(rows, 1) * 2 * sizeof(glm::vec4), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
    auto* morphOut = static_cast<glm::vec4*>(g.morphs.mapped);
    if (rows == 0) std::memset(morphOut, 0, g.morphs.size);
    for (size_t at = 0; at < rows; ++at) {
      morphOut[2 * at] = glm::vec4(m.morphPositions[at], 0.0f);
      morphOut[2 * at + 1] = glm::vec4(m.morphNormals.empty() ? glm::vec3(0.0f) : m.morphNormals[at], 0.0f);
    }
    g.texture = m.baseColorTexture;
    g.textured = m.baseColorTexture != kNoTexture;
    g.set = allocateMeshSet();
  } catch (...) {
    destroyMesh(g);
    throw;
  }
  const VkDescriptorBufferInfo morphInfo{g.morphs.buffer, 0, g.morphs.size};
  const VkDescriptorImageInfo imageInfo{g.textured ? sampler : whiteSampler, g.textured ? textures[g.texture].view : white.view,
                                        VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL};
  const std::array<VkWriteDescriptorSet, 2> writes{
      descriptorWrite(g.set, PROSODY_BINDING_MORPHS, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, &morphInfo),
      descriptorWrite(g.set, PROSODY_BINDING_BASE_COLOR, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, nullptr, &imageInfo)};
  vkUpdateDescriptorSets(ctx.device, static_cast<uint32_t>(writes.size()), writes.data(), 0, nullptr);
  meshes.push_back(g);
  return static_cast<MeshId>(meshes.size() - 1);
}

void Renderer::Impl::setTriangles(MeshId id, std::span<const uint32_t> indices) {
  if (id >= meshes.size()) throw std::invalid_argument("setTriangles: no such mesh");
  GpuMesh& m = meshes[id];
  if (indices.size() % 3 != 0 || indices.size() > m.indexCapacity) throw std::invalid_argument("setTriangles: more indices than the mesh has, or not whole triangles");
  for (uint32_t i : indices)
    if (i >= m.vertexCount) throw std::invalid_argument("setTriangles: index out of range");
  waitForFrames();  // no frame in flight may read the buffer while it changes
  if (!indices.empty()) std::memcpy(m.indices.mapped, indices.data(), indices.size_bytes());
  m.indexCount = static_cast<uint32_t>(indices.size());
}

// Grows a slot's storage buffer; the slot's last frame has finished (it was collected).
void Renderer::Impl::ensureCapacity(Slot& slot, Buffer& buffer, VkDeviceSize bytes) {
  if (bytes <= buffer.size) return;
  destroyBuffer(ctx, buffer);
  buffer = createBuffer(ctx, std::max(bytes, buffer.size * 2 + 16), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
  writeFrameSet(slot);
}

// Waits until every frame in flight has rendered; they stay to be collected.
void Renderer::Impl::waitForFrames() {
  for (uint32_t k = 0; k < inFlight; ++k) VK_CHECK(vkWaitForFences(ctx.device, 1, &inFlightSlot(k).fence, VK_TRUE, UINT64_MAX));
}

// The k-th oldest frame in flight's slot (k < inFlight): they are the inFlight slots up to lastSlot.
Renderer::Impl::Slot& Renderer::Impl::inFlightSlot(uint32_t k) {
  return slots[(lastSlot + kMaxFramesInFlight + 1 - inFlight + k) % kMaxFramesInFlight];
}

gpu::SceneUniforms Renderer::Impl::sceneUniforms(const Camera& camera, const Stage& stage) const {
  // Clip Y is up as in GL; the viewport's negative height (Vulkan 1.1) flips it, which keeps
  // glTF's counter-clockwise front faces front-facing.
  gpu::SceneUniforms s{};
  s.viewProj = camera.projection * camera.view;
  s.invViewProj = glm::inverse(s.viewProj);
  const glm::mat4 cameraToWorld = glm::inverse(camera.view);
  s.cameraPosition = cameraToWorld[3];
  const glm::mat3 toWorld(cameraToWorld);
  const LightRig rig;
  auto dir = [&](glm::vec3 d) { return glm::vec4(glm::normalize(toWorld * glm::normalize(d)), 0.0f); };
  s.keyDirection = dir(rig.keyDirection);
  s.keyColor = glm::vec4(rig.keyColor, 0.0f);
  s.fillDirection = dir(rig.fillDirection);
  s.fillColor = glm::vec4(rig.fillColor, 0.0f);
  s.rimDirection = dir(rig.rimDirection);
  s.rimColor = glm::vec4(rig.rimColor, 0.0f);
  s.skyAmbient = glm::vec4(0.16f, 0.17f, 0.19f, 0.0f);
  s.groundAmbient = glm::vec4(0.07f, 0.065f, 0.06f, 0.0f);
  s.backdropTop = glm::vec4(0.20f, 0.215f, 0.235f, stage.backdrop ? 1.0f : 0.0f);  // w: no shader reads it, the kept stage compares it
  s.backdropBottom = glm::vec4(0.075f, 0.078f, 0.085f, 1.0f);
  s.floorColor = glm::vec4(0.13f, 0.13f, 0.135f, 1.0f);
  s.contact = glm::vec4(stage.contactCenter, stage.contactRadius);
  for (size_t k = 0; k < stage.moreContacts.size(); ++k) s.moreContacts[k] = stage.moreContacts[k];
  s.floorParams = glm::vec4(stage.floorHeight, stage.floor ? 1.0f : 0.0f, 0.65f, 6.0f);
  return s;
}

void Renderer::Impl::render(const Camera& camera, const Stage& stage, std::span<const Draw> draws, std::span<std::byte> pixels) {
  if (inFlight != 0) throw std::logic_error("render() with frames in flight: collect them first");
  if (pixels.size() != frameBytes()) throw std::invalid_argument("pixel buffer size differs from frameBytes()");
  submit(camera, stage, draws);
  collect(pixels);
}

void Renderer::Impl::submit(const Camera& camera, const Stage& stage, std::span<const Draw> draws) {
  if (inFlight == kMaxFramesInFlight) throw std::logic_error("submit() with every frame slot in flight: collect one first");
  const uint32_t index = inFlight == 0 ? lastSlot : (lastSlot + 1) % kMaxFramesInFlight;
  Slot& slot = slots[index];
  if (!slot.fence) createSlot(slot);
  paletteScratch.clear();
  morphScratch.clear();
  std::vector<gpu::DrawConstants> constants(draws.size());
  std::vector<VkCullModeFlags> culls(draws.size(), VK_CULL_MODE_NONE);
  for (size_t i = 0; i < draws.size(); ++i) {
    const Draw& d = draws[i];
    if (d.mesh >= meshes.size()) throw std::invalid_argument("draw names an unknown mesh");
    const GpuMesh& m = meshes[d.mesh];
    if (d.palette.size() <= m.maxJoint) throw std::invalid_argument("palette shorter than the mesh's joint indices");
    if (d.morphWeights.size() < m.morphCount) throw std::invalid_argument("fewer morph weights than morph targets");
    constants[i].baseColor = m.baseColor;
    constants[i].jointOffset = static_cast<uint32_t>(paletteScratch.size());
    constants[i].morphOffset = static_cast<uint32_t>(morphScratch.size());
    constants[i].morphStride = m.morphStride;
    constants[i].material = glm::vec4(m.roughness, m.textured ? 1.0f : 0.0f, 0.0f, m.unlit ? 1.0f : 0.0f);
    const glm::mat3& uv = m.uvTransform;  // column-major: uv[col][row]
    constants[i].uvRow0 = glm::vec4(uv[0][0], uv[1][0], uv[2][0], m.alphaCutoff);
    constants[i].uvRow1 = glm::vec4(uv[0][1], uv[1][1], uv[2][1], 0.0f);
    culls[i] = cullMode(m, d.palette);
    paletteScratch.insert(paletteScratch.end(), d.palette.begin(), d.palette.end());
    // Targets at weight 0, or of zeros only, add nothing: the same sums, in the same order.
    for (uint32_t t = 0; t < m.morphCount; ++t) {
      if (d.morphWeights[t] != 0.0f && m.targetMoves[t]) morphScratch.push_back({t, d.morphWeights[t]});
    }
    constants[i].morphCount = static_cast<uint32_t>(morphScratch.size()) - constants[i].morphOffset;
  }
  ensureCapacity(slot, slot.palette, std::max<size_t>(paletteScratch.size(), 1) * sizeof(glm::mat4));
  ensureCapacity(slot, slot.activeMorphs, std::max<size_t>(morphScratch.size(), 1) * sizeof(gpu::ActiveMorph));
  if (!paletteScratch.empty()) std::memcpy(slot.palette.mapped, paletteScratch.data(), paletteScratch.size() * sizeof(glm::mat4));
  if (!morphScratch.empty())
    std::memcpy(slot.activeMorphs.mapped, morphScratch.data(), morphScratch.size() * sizeof(gpu::ActiveMorph));
  const gpu::SceneUniforms s = sceneUniforms(camera, stage);
  std::memcpy(slot.scene.mapped, &s, sizeof(s));

  const PixelRect full{0, 0, options.width, options.height};
  const std::optional<PixelRect> character = characterRect(s.viewProj, draws);
  // The slot's own last image is what this frame starts from, whichever frame that was.
  const bool sameStage = slot.stageKept && std::memcmp(&s, &slot.keptScene, sizeof(s)) == 0;
  PixelRect area = full;
  if (options.cropToCharacter && sameStage && character) area = unite(*character, slot.keptCharacter);
  if (area.empty()) area = {0, 0, 1, 1};  // nothing on screen: a render area cannot be empty
  slot.stageKept = false;  // until this frame is submitted

  Backdrop& source = slot.backdropSource;
  if (!stage.backdrop) source = Backdrop::None;
  else if (!options.cropToCharacter || !sameStage) source = Backdrop::Draw;
  else if (backdropScene && std::memcmp(&s, &*backdropScene, sizeof(s)) == 0) source = Backdrop::Copy;
  else source = Backdrop::DrawAndCopy;
  if (source == Backdrop::DrawAndCopy) {
    backdropScene.reset();  // until this frame is submitted
    if (!backdropImage.image)
      backdropImage = createImage(ctx, options.width, options.height, colorFormat(options.format),
                                  VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT, samples,
                                  VK_IMAGE_ASPECT_COLOR_BIT, pipelines.encodedFormat);
  }
  record(slot, draws, constants, culls, area);

  render::submit(ctx, slot.cmd, slot.fence);
  // Later frames may copy the backdrop image or start from this slot's image: commands run in
  // submission order, and the barriers order them.
  lastSlot = index;
  ++inFlight;
  if (source == Backdrop::DrawAndCopy) backdropScene = s;
  slot.area = area;
  slot.stageKept = options.cropToCharacter;
  slot.keptScene = s;
  slot.keptCharacter = character ? *character : full;
}

void Renderer::Impl::collect(std::span<std::byte> pixels, std::span<std::byte> planes) {
  if (inFlight == 0) throw std::logic_error("collect() with no frame in flight");
  if (!pixels.empty() && pixels.size() != frameBytes()) throw std::invalid_argument("pixel buffer size differs from frameBytes()");
  if (!planes.empty() && planes.size() != planeLayout().bytes)
    throw std::invalid_argument(options.yuvPlanes ? "planes buffer size differs from planeLayout().bytes" : "planes without RendererOptions::yuvPlanes");
  Slot& slot = inFlightSlot(0);
  const VkResult waited = vkWaitForFences(ctx.device, 1, &slot.fence, VK_TRUE, UINT64_MAX);
  // The slot is free again whatever happened: a lost device fails every later call anyway.
  --inFlight;
  if (waited != VK_SUCCESS) {
    slot.stageKept = false;
    throwVk(waited, "vkWaitForFences", __FILE__, __LINE__);
  }
  VK_CHECK(vkResetFences(ctx.device, 1, &slot.fence));
  if (pixels.empty()) {
  } else if (hostRead) {
    const size_t row = size_t(options.width) * bytesPerPixel(options.format);
    for (uint32_t y = 0; y < options.height; ++y) std::memcpy(pixels.data() + y * row, slot.resolved.mapped + y * slot.resolved.rowPitch, row);
  } else {
    std::memcpy(pixels.data(), slot.readback.mapped, pixels.size());
  }
  if (!planes.empty()) std::memcpy(planes.data(), slot.planes.mapped, planes.size());
  shaded = slot.area;
  copiedBackdrop = slot.copiesBackdrop();
}

// llvmpipe compiles a pipeline's shaders at its first draw (about 0.1 s for these), so a renderer
// started early can do it off the critical path: a small opaque triangle and the backdrop, drawn
// and thrown away (pipelines are made when a mesh first needs them, and compile at its first draw).
// plain: the triangle is plain (no texture, no vertex colour), so the OPAQUE pipeline for plain
// meshes is the one made and compiled; else it has a white vertex colour and gets the one that
// reads texture and vertex colour. The next frame is drawn whole, as the first one is.
void Renderer::Impl::prepare(bool plain) {
  const std::array<glm::vec3, 3> positions{glm::vec3(-0.1f, -0.1f, 0.5f), glm::vec3(0.1f, -0.1f, 0.5f), glm::vec3(0.0f, 0.1f, 0.5f)};
  const std::array<glm::vec3, 3> normals{glm::vec3(0, 0, 1), glm::vec3(0, 0, 1), glm::vec3(0, 0, 1)};
  const std::array<uint32_t, 3> indices{0, 1, 2};
  const size_t first = meshes.size();
  std::vector<Draw> draws;
  const glm::mat4 identity(1.0f);
  MeshData m;
  m.positions = positions;
  m.normals = normals;
  m.indices = indices;
  const std::array<glm::vec4, 3> whiteColours{glm::vec4(1.0f), glm::vec4(1.0f), glm::vec4(1.0f)};
  if (!plain) m.colors = whiteColours;
  draws.push_back({addMesh(m), std::span(&identity, 1), {}});
  std::vector<std::byte> scratch(frameBytes());
  try {
    render(Camera{}, Stage{}, draws, scratch);
  } catch (...) {
    dropMeshesFrom(first);
    throw;
  }
  dropMeshesFrom(first);
  for (Slot& slot : slots) slot.stageKept = false;
  shaded = {};
}

void Renderer::Impl::dropMeshesFrom(size_t first) {
  for (size_t i = first; i < meshes.size(); ++i) destroyMesh(meshes[i]);  // their descriptor sets go back with the pool
  meshes.resize(first);
}

void Renderer::Impl::destroyMesh(GpuMesh& m) {
  destroyBuffer(ctx, m.vertices);
  destroyBuffer(ctx, m.indices);
  destroyBuffer(ctx, m.morphs);
}

// Where this frame's draws can land, with a margin for the MSAA samples' spread; nullopt when any
// mesh cannot be bounded.
std::optional<PixelRect> Renderer::Impl::characterRect(const glm::mat4& viewProj, std::span<const Draw> draws) const {
  glm::vec2 lo(std::numeric_limits<float>::max()), hi(std::numeric_limits<float>::lowest());
  for (const Draw& d : draws) {
    if (!meshes[d.mesh].bounds.extend(viewProj, d.palette, d.morphWeights, lo, hi)) return std::nullopt;
  }
  return pixelRect(lo, hi, options.width, options.height, 2);
}

// Back faces are culled unless the material is double-sided. A mirroring joint matrix turns the
// winding over (glTF 3.7.4: a negative determinant reverses the front face): all mirrored, the
// other side is culled; a mix of both, nothing is.
VkCullModeFlags Renderer::Impl::cullMode(const GpuMesh& m, std::span<const glm::mat4> palette) {
  if (m.doubleSided) return VK_CULL_MODE_NONE;
  bool positive = false, negative = false;
  for (size_t j = 0; j <= m.maxJoint && j < palette.size(); ++j) {
    const float det = glm::determinant(glm::mat3(palette[j]));
    positive |= det > 0.0f;
    negative |= det < 0.0f;
  }
  if (positive == negative) return VK_CULL_MODE_NONE;
  return positive ? VK_CULL_MODE_BACK_BIT : VK_CULL_MODE_FRONT_BIT;
}


Renderer::Renderer(const RendererOptions& options) : impl_(std::make_unique<Impl>(options)) {}
Renderer::~Renderer() = default;
Renderer::Renderer(Renderer&&) noexcept = default;
Renderer& Renderer::operator=(Renderer&&) noexcept = default;
const DeviceInfo& Renderer::device() const { return impl_->ctx.info; }
const RendererOptions& Renderer::options() const { return impl_->options; }
size_t Renderer::frameBytes() const { return impl_->frameBytes(); }
TextureId Renderer::addTexture(const TextureData& texture) { return impl_->addTexture(texture); }
MeshId Renderer::addMesh(const MeshData& mesh) { return impl_->addMesh(mesh); }
void Renderer::render(const Camera& camera, const Stage& stage, std::span<const Draw> draws, std::span<std::byte> pixels) {
  impl_->render(camera, stage, draws, pixels);
}
void Renderer::submit(const Camera& camera, const Stage& stage, std::span<const Draw> draws) { impl_->submit(camera, stage, draws); }
void Renderer::collect(std::span<std::byte> pixels) { impl_->collect(pixels); }
void Renderer::collect(std::span<std::byte> pixels, std::span<std::byte> planes) { impl_->collect(pixels, planes); }
PlaneLayout Renderer::planeLayout() const {
  return impl_->planeLayout();
}
uint32_t Renderer::framesInFlight() const { return impl_->inFlight; }
void Renderer::setTriangles(MeshId mesh, std::span<const uint32_t> indices) { impl_->setTriangles(mesh, indices); }
void Renderer::prepare(bool plainMaterials) { impl_->prepare(plainMaterials); }
PixelRect Renderer::lastShaded() const { return impl_->shaded; }
bool Renderer::lastCopiedBackdrop() const { return impl_->copiedBackdrop; }
uint32_t Renderer::validationMessages() const { return impl_->ctx.validationMessages; }

}  // namespace prosody::render

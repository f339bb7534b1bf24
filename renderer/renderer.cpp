#include "renderer/renderer.h"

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

constexpr VkFormat kDepthFormat = VK_FORMAT_D32_SFLOAT;
constexpr uint32_t kMeshSetsPerPool = 64;

VkFormat colorFormat(PixelFormat f) {
  return f == PixelFormat::Srgb8 ? VK_FORMAT_R8G8B8A8_SRGB : VK_FORMAT_R16G16B16A16_SFLOAT;
}

struct GpuMesh {
  Buffer vertices;
  Buffer indices;
  Buffer morphs;
  TextureId texture = kNoTexture;  // kNoTexture: the renderer's white texture
  VkDescriptorSet set = VK_NULL_HANDLE;
  uint32_t indexCount = 0;     // drawn
  uint32_t indexCapacity = 0;  // in the index buffer
  uint32_t vertexCount = 0;
  uint32_t morphCount = 0;
  uint32_t morphStride = 0;          // rows of packed deltas: the vertices some target moves
  std::vector<uint8_t> targetMoves;  // per target: it moves some vertex (a target of zeros is never bound)
  uint32_t maxJoint = 0;
  glm::vec4 baseColor{1.0f};
  float roughness = 0.6f;
  bool textured = false;
  bool plain = false;  // no texture and no COLOR_0: the OPAQUE pipeline that reads neither (PROSODY_CONSTANT_PLAIN)
  AlphaMode alphaMode = AlphaMode::Opaque;
  float alphaCutoff = 0.5f;
  bool unlit = false;
  bool doubleSided = true;
  glm::mat3 uvTransform{1.0f};
  SkinBounds bounds;
};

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

struct Renderer::Impl {
  // How a frame gets its backdrop, for record().
  enum class Backdrop { None, Draw, Copy, DrawAndCopy };

  // One frame in flight: everything a frame writes and the host reads back is the slot's own, so a
  // frame being rendered never touches another's. Made at the first frame that needs it.
  struct Slot {
    Image msaaColor;  // only with samples > 1
    Image resolved;   // single-sample colour: read in place by the host (hostRead), else copied to readback
    Buffer readback;  // without hostRead
    Buffer planes;    // with yuvPlanes: the Y'CbCr planes (planeLayout), outside the area the slot's last frame's
    VkDescriptorPool planesPool = VK_NULL_HANDLE;
    VkDescriptorSet planesSet = VK_NULL_HANDLE;
    Buffer scene;
    Buffer palette;
    Buffer activeMorphs;  // this frame's gpu::ActiveMorph lists, every draw's in turn
    VkDescriptorPool framePool = VK_NULL_HANDLE;
    VkDescriptorSet frameSet = VK_NULL_HANDLE;
    VkCommandBuffer cmd = VK_NULL_HANDLE;
    VkFence fence = VK_NULL_HANDLE;
    // The still stage: the scene this slot's last image was drawn with and the character's rectangle
    // in it. Outside that rectangle its resolved image and readback buffer hold the bare stage.
    bool stageKept = false;
    gpu::SceneUniforms keptScene{};
    PixelRect keptCharacter;
    VkImageLayout resolvedLayout = VK_IMAGE_LAYOUT_UNDEFINED;
    PixelRect area;  // what its frame shades
    Backdrop backdropSource = Backdrop::Draw;
    bool copiesBackdrop() const { return backdropSource == Backdrop::Copy || backdropSource == Backdrop::DrawAndCopy; }
  };

  RendererOptions options;
  Context ctx;
  VkSampleCountFlagBits samples = VK_SAMPLE_COUNT_1_BIT;
  Pipelines pipelines;
  Image depth;  // shared: frames rasterise in submission order, each clearing it first
  // On a CPU device (lavapipe) the resolved image lives in host memory and the host reads it after
  // the frame's fence, instead of a copy into a buffer in the command buffer, which lavapipe's queue
  // thread makes after waiting for the rasterisers (README, "Renderer": frames in flight).
  bool hostRead = false;
  // The backdrop alone, with the colour attachment's samples: while the stage stays still each
  // frame starts from a copy of it instead of running the backdrop's shader again (with MSAA
  // llvmpipe shades every rasterised fragment, so the in-pass backdrop cost its whole rectangle).
  Image backdropImage;
  std::optional<gpu::SceneUniforms> backdropScene;  // the scene backdropImage was drawn with, once a frame drawing it was submitted
  Image white;
  std::vector<Image> textures;  // by TextureId
  VkSampler sampler = VK_NULL_HANDLE;
  VkSampler whiteSampler = VK_NULL_HANDLE;
  std::vector<VkDescriptorPool> meshPools;
  uint32_t meshSetsInLastPool = kMeshSetsPerPool;
  std::vector<GpuMesh> meshes;
  std::array<Slot, kMaxFramesInFlight> slots;
  // The slot of the last frame submitted; the frames in flight are in the inFlight slots up to it.
  // With none in flight the next frame takes the same slot again, so frame after frame rendered
  // synchronously starts from the image before (the still stage); frames in flight take turns.
  uint32_t lastSlot = 0;
  uint32_t inFlight = 0;
  std::vector<glm::mat4> paletteScratch;
  std::vector<gpu::ActiveMorph> morphScratch;
  PixelRect shaded;  // the last collected frame's
  bool copiedBackdrop = false;

  explicit Impl(const RendererOptions& o) : options(o) {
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
  ~Impl() { destroy(); }

  void init() {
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

  static constexpr VkImageUsageFlags kResolvedUsage =
      VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT;
  // The Y'CbCr conversion reads the resolved image through its UNORM view: the stored bytes.
  VkImageUsageFlags resolvedUsage() const { return kResolvedUsage | (options.yuvPlanes ? VK_IMAGE_USAGE_SAMPLED_BIT : 0); }
  VkFormat rawResolvedFormat() const { return options.yuvPlanes ? VK_FORMAT_R8G8B8A8_UNORM : VK_FORMAT_UNDEFINED; }

  void createSlot(Slot& slot) {
    try {
      makeSlot(slot);
    } catch (...) {
      destroySlot(slot);  // a later frame may try again from nothing
      throw;
    }
  }

  void makeSlot(Slot& slot) {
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
  VkDescriptorSet onlySet(std::span<const VkDescriptorPoolSize> sizes, VkDescriptorSetLayout layout, VkDescriptorPool& pool) {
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

  // The layout yuv420.comp reads the resolved image in: the host's GENERAL where it reads it in place.
  VkImageLayout planesReadLayout() const { return hostRead ? VK_IMAGE_LAYOUT_GENERAL : VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL; }

  // The slot's planes buffer and the set yuv420.comp reads its frame and writes them through.
  void makePlanes(Slot& slot) {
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

  void destroySlot(Slot& slot) {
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

  void destroy() {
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

  void writeFrameSet(Slot& slot) {
    const VkDescriptorBufferInfo sceneInfo{slot.scene.buffer, 0, slot.scene.size};
    const VkDescriptorBufferInfo paletteInfo{slot.palette.buffer, 0, slot.palette.size};
    const VkDescriptorBufferInfo morphInfo{slot.activeMorphs.buffer, 0, slot.activeMorphs.size};
    const std::array<VkWriteDescriptorSet, 3> writes{
        descriptorWrite(slot.frameSet, PROSODY_BINDING_SCENE, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, &sceneInfo),
        descriptorWrite(slot.frameSet, PROSODY_BINDING_PALETTE, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, &paletteInfo),
        descriptorWrite(slot.frameSet, PROSODY_BINDING_ACTIVE_MORPHS, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, &morphInfo)};
    vkUpdateDescriptorSets(ctx.device, static_cast<uint32_t>(writes.size()), writes.data(), 0, nullptr);
  }

  Image uploadTexture(const TextureData& data) {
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

  TextureId addTexture(const TextureData& data) {
    textures.push_back(uploadTexture(data));
    return static_cast<TextureId>(textures.size() - 1);
  }

  VkDescriptorSet allocateMeshSet() {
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

  MeshId addMesh(const MeshData& m) {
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

  void setTriangles(MeshId id, std::span<const uint32_t> indices) {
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
  void ensureCapacity(Slot& slot, Buffer& buffer, VkDeviceSize bytes) {
    if (bytes <= buffer.size) return;
    destroyBuffer(ctx, buffer);
    buffer = createBuffer(ctx, std::max(bytes, buffer.size * 2 + 16), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
    writeFrameSet(slot);
  }

  // Waits until every frame in flight has rendered; they stay to be collected.
  void waitForFrames() {
    for (uint32_t k = 0; k < inFlight; ++k) VK_CHECK(vkWaitForFences(ctx.device, 1, &inFlightSlot(k).fence, VK_TRUE, UINT64_MAX));
  }

  // The k-th oldest frame in flight's slot (k < inFlight): they are the inFlight slots up to lastSlot.
  Slot& inFlightSlot(uint32_t k) {
    return slots[(lastSlot + kMaxFramesInFlight + 1 - inFlight + k) % kMaxFramesInFlight];
  }

  gpu::SceneUniforms sceneUniforms(const Camera& camera, const Stage& stage) const {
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
    s.floorParams = glm::vec4(stage.floorHeight, stage.floor ? 1.0f : 0.0f, 0.65f, 6.0f);
    return s;
  }

  size_t frameBytes() const { return size_t(options.width) * options.height * bytesPerPixel(options.format); }
  // The Y'CbCr planes' layout; bytes 0 without yuvPlanes.
  PlaneLayout planeLayout() const { return options.yuvPlanes ? render::planeLayout(options.width, options.height) : PlaneLayout{}; }

  void render(const Camera& camera, const Stage& stage, std::span<const Draw> draws, std::span<std::byte> pixels) {
    if (inFlight != 0) throw std::logic_error("render() with frames in flight: collect them first");
    if (pixels.size() != frameBytes()) throw std::invalid_argument("pixel buffer size differs from frameBytes()");
    submit(camera, stage, draws);
    collect(pixels);
  }

  void submit(const Camera& camera, const Stage& stage, std::span<const Draw> draws) {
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

  void collect(std::span<std::byte> pixels, std::span<std::byte> planes = {}) {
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
  void prepare(bool plain) {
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

  void dropMeshesFrom(size_t first) {
    for (size_t i = first; i < meshes.size(); ++i) destroyMesh(meshes[i]);  // their descriptor sets go back with the pool
    meshes.resize(first);
  }

  void destroyMesh(GpuMesh& m) {
    destroyBuffer(ctx, m.vertices);
    destroyBuffer(ctx, m.indices);
    destroyBuffer(ctx, m.morphs);
  }

  // Where this frame's draws can land, with a margin for the MSAA samples' spread; nullopt when any
  // mesh cannot be bounded.
  std::optional<PixelRect> characterRect(const glm::mat4& viewProj, std::span<const Draw> draws) const {
    glm::vec2 lo(std::numeric_limits<float>::max()), hi(std::numeric_limits<float>::lowest());
    for (const Draw& d : draws) {
      if (!meshes[d.mesh].bounds.extend(viewProj, d.palette, d.morphWeights, lo, hi)) return std::nullopt;
    }
    return pixelRect(lo, hi, options.width, options.height, 2);
  }

  // Back faces are culled unless the material is double-sided. A mirroring joint matrix turns the
  // winding over (glTF 3.7.4: a negative determinant reverses the front face): all mirrored, the
  // other side is culled; a mix of both, nothing is.
  static VkCullModeFlags cullMode(const GpuMesh& m, std::span<const glm::mat4> palette) {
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

  VkImageMemoryBarrier2 depthBarrier() const {
    const auto depthStages = VK_PIPELINE_STAGE_2_EARLY_FRAGMENT_TESTS_BIT | VK_PIPELINE_STAGE_2_LATE_FRAGMENT_TESTS_BIT;
    return imageBarrier(depth.image, VK_IMAGE_ASPECT_DEPTH_BIT, depthStages, VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT,
                        VK_IMAGE_LAYOUT_UNDEFINED, depthStages,
                        VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_READ_BIT | VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT,
                        VK_IMAGE_LAYOUT_DEPTH_ATTACHMENT_OPTIMAL);
  }

  VkRenderingAttachmentInfo depthClearedAttachment(VkAttachmentStoreOp store = VK_ATTACHMENT_STORE_OP_DONT_CARE) const {
    VkRenderingAttachmentInfo a{VK_STRUCTURE_TYPE_RENDERING_ATTACHMENT_INFO};
    a.imageView = depth.view;
    a.imageLayout = VK_IMAGE_LAYOUT_DEPTH_ATTACHMENT_OPTIMAL;
    a.loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR;
    a.storeOp = store;
    a.clearValue.depthStencil = {1.0f, 0};
    return a;
  }

  // Begins rendering into rect with the frame's viewport, scissor and descriptor set bound.
  void beginRendering(const Slot& slot, const VkRect2D& rect, const VkRenderingAttachmentInfo& color, const VkRenderingAttachmentInfo& depthAttachment) {
    VkRenderingInfo rendering{VK_STRUCTURE_TYPE_RENDERING_INFO};
    rendering.renderArea = rect;
    rendering.layerCount = 1;
    rendering.colorAttachmentCount = 1;
    rendering.pColorAttachments = &color;
    rendering.pDepthAttachment = &depthAttachment;
    VkCommandBuffer cmd = slot.cmd;
    vkCmdBeginRendering(cmd, &rendering);
    const VkViewport viewport{0.0f, float(options.height), float(options.width), -float(options.height), 0.0f, 1.0f};
    vkCmdSetViewport(cmd, 0, 1, &viewport);
    vkCmdSetScissor(cmd, 0, 1, &rect);
    vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, pipelines.layout, PROSODY_SET_FRAME, 1, &slot.frameSet, 0, nullptr);
  }

  void drawBackdrop(VkCommandBuffer cmd) {
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, pipelines.backdrop);
    vkCmdSetCullMode(cmd, VK_CULL_MODE_NONE);
    vkCmdDraw(cmd, 3, 1, 0, 0);
  }

  // The backdrop alone over the whole image, into backdropImage, left ready to be copied from. Its
  // samples are those the in-pass backdrop gives every sample no mesh covers: the shader runs once
  // per pixel either way, and the meshes drawn over it replace or blend with them as they would.
  void recordBackdropImage(const Slot& slot) {
    VkCommandBuffer cmd = slot.cmd;
    const auto colorStage = VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT;
    const std::array<VkImageMemoryBarrier2, 2> toDraw{
        imageBarrier(backdropImage.image, VK_IMAGE_ASPECT_COLOR_BIT, VK_PIPELINE_STAGE_2_COPY_BIT, 0, VK_IMAGE_LAYOUT_UNDEFINED,
                     colorStage, VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL),
        depthBarrier()};
    pipelineBarrier(cmd, toDraw.data(), static_cast<uint32_t>(toDraw.size()));
    VkRenderingAttachmentInfo color{VK_STRUCTURE_TYPE_RENDERING_ATTACHMENT_INFO};
    color.imageView = pipelines.encodes() ? backdropImage.rawView : backdropImage.view;
    color.imageLayout = VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL;
    color.loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR;
    color.storeOp = VK_ATTACHMENT_STORE_OP_STORE;
    color.clearValue.color = {{0.0f, 0.0f, 0.0f, 1.0f}};
    beginRendering(slot, {{0, 0}, {options.width, options.height}}, color, depthClearedAttachment());
    drawBackdrop(cmd);
    vkCmdEndRendering(cmd);
    const VkImageMemoryBarrier2 toCopy = imageBarrier(backdropImage.image, VK_IMAGE_ASPECT_COLOR_BIT, colorStage,
                                                      VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL,
                                                      VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_READ_BIT,
                                                      VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL);
    pipelineBarrier(cmd, &toCopy, 1);
  }

  // The frame's Y'CbCr planes over the blocks of 8x2 pixels that hold `area` (the rest of the planes
  // buffer is the slot's last frame's, like the rest of its image): the resolved image goes to
  // planesReadLayout() for yuv420.comp, whose writes are made visible to the host.
  void recordPlanes(const Slot& slot, const PixelRect& area, VkPipelineStageFlags2 resolvedBy, VkAccessFlags2 resolvedWrite,
                    VkImageLayout resolvedNow) {
    VkCommandBuffer cmd = slot.cmd;
    const VkImageMemoryBarrier2 toRead = imageBarrier(slot.resolved.image, VK_IMAGE_ASPECT_COLOR_BIT, resolvedBy, resolvedWrite, resolvedNow,
                                                      VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_SAMPLED_READ_BIT,
                                                      planesReadLayout());
    pipelineBarrier(cmd, &toRead, 1);
    const PlaneLayout layout = planeLayout();
    gpu::PlanesConstants pc{};
    pc.originX = area.x0 & ~7u;
    pc.originY = area.y0 & ~1u;
    pc.blocksX = (((area.x1 + 7u) & ~7u) - pc.originX) / 8u;
    pc.blocksY = (((area.y1 + 1u) & ~1u) - pc.originY) / 2u;
    pc.width = options.width;
    pc.height = options.height;
    pc.yStride = layout.yStride;
    pc.cStride = layout.cStride;
    pc.cbOffset = static_cast<uint32_t>(layout.cbOffset);
    pc.crOffset = static_cast<uint32_t>(layout.crOffset);
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipelines.planes);
    vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipelines.planesLayout, 0, 1, &slot.planesSet, 0, nullptr);
    vkCmdPushConstants(cmd, pipelines.planesLayout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(pc), &pc);
    vkCmdDispatch(cmd, (pc.blocksX + 7u) / 8u, (pc.blocksY + 7u) / 8u, 1);
    const VkBufferMemoryBarrier2 toHost = hostReadBarrier(slot.planes.buffer, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
    pipelineBarrier(cmd, nullptr, 0, &toHost, 1);
  }

  // The layouts of the resolved image: always GENERAL where the host reads it in place.
  VkImageLayout resolvedAs(VkImageLayout optimal) const { return hostRead ? VK_IMAGE_LAYOUT_GENERAL : optimal; }
  // The attachment the meshes are drawn into: the MSAA image, or the resolved one at one sample.
  const Image& drawTarget(const Slot& slot) const { return samples != VK_SAMPLE_COUNT_1_BIT ? slot.msaaColor : slot.resolved; }
  VkImageLayout targetAs(VkImageLayout optimal) const { return samples != VK_SAMPLE_COUNT_1_BIT ? optimal : resolvedAs(optimal); }

  // One frame's commands: the images made ready (the rectangle started from the kept backdrop where
  // the slot copies it), the meshes and the backdrop drawn, then resolved and read back.
  void record(Slot& slot, std::span<const Draw> draws, std::span<const gpu::DrawConstants> constants, std::span<const VkCullModeFlags> culls,
              const PixelRect& area) {
    VkCommandBuffer cmd = slot.cmd;
    VK_CHECK(vkResetCommandBuffer(cmd, 0));
    VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    VK_CHECK(vkBeginCommandBuffer(cmd, &begin));
    recordTargetsReady(slot, area);
    const VkRect2D rect{{int32_t(area.x0), int32_t(area.y0)}, {area.x1 - area.x0, area.y1 - area.y0}};
    recordPasses(slot, draws, constants, culls, rect);
    recordReadback(slot, area, rect);
    VK_CHECK(vkEndCommandBuffer(cmd));
  }

  // The barriers before the pass; where the slot copies the backdrop, the copy of it into the
  // rectangle. A part of the image is redrawn: the rest is kept, so its layout is the real one.
  void recordTargetsReady(Slot& slot, const PixelRect& area) {
    const bool msaa = samples != VK_SAMPLE_COUNT_1_BIT;
    const auto colorStage = VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT;
    const bool encode = pipelines.encodes();  // implies msaa
    const Image& msaaColor = slot.msaaColor;
    const Image& resolved = slot.resolved;
    VkCommandBuffer cmd = slot.cmd;
    const bool whole = area == PixelRect{0, 0, options.width, options.height};
    const bool copyBackdrop = slot.copiesBackdrop();
    if (slot.backdropSource == Backdrop::DrawAndCopy) recordBackdropImage(slot);
    std::vector<VkImageMemoryBarrier2> before;
    const VkImageLayout resolvedBefore = whole ? VK_IMAGE_LAYOUT_UNDEFINED : slot.resolvedLayout;
    const Image& target = drawTarget(slot);
    if (copyBackdrop) {
      // The rectangle starts as the backdrop: the target becomes a copy destination first.
      before.push_back(imageBarrier(target.image, VK_IMAGE_ASPECT_COLOR_BIT,
                                    colorStage | VK_PIPELINE_STAGE_2_COPY_BIT | VK_PIPELINE_STAGE_2_RESOLVE_BIT,
                                    VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT, msaa ? VK_IMAGE_LAYOUT_UNDEFINED : resolvedBefore,
                                    VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT,
                                    targetAs(VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL)));
      pipelineBarrier(cmd, before.data(), static_cast<uint32_t>(before.size()));
      before.clear();
      VkImageCopy region{};
      region.srcSubresource = region.dstSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
      region.srcOffset = region.dstOffset = {int32_t(area.x0), int32_t(area.y0), 0};
      region.extent = {area.x1 - area.x0, area.y1 - area.y0, 1};
      vkCmdCopyImage(cmd, backdropImage.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, target.image,
                     targetAs(VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL), 1, &region);
      before.push_back(imageBarrier(target.image, VK_IMAGE_ASPECT_COLOR_BIT, VK_PIPELINE_STAGE_2_COPY_BIT,
                                    VK_ACCESS_2_TRANSFER_WRITE_BIT, targetAs(VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL), colorStage,
                                    VK_ACCESS_2_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT,
                                    targetAs(VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL)));
    }
    if (encode)
      before.push_back(imageBarrier(resolved.image, VK_IMAGE_ASPECT_COLOR_BIT, VK_PIPELINE_STAGE_2_COPY_BIT, 0, resolvedBefore,
                                    VK_PIPELINE_STAGE_2_RESOLVE_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT,
                                    resolvedAs(VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL)));
    else if (msaa || !copyBackdrop)
      before.push_back(imageBarrier(resolved.image, VK_IMAGE_ASPECT_COLOR_BIT, VK_PIPELINE_STAGE_2_COPY_BIT, 0, resolvedBefore,
                                    colorStage, VK_ACCESS_2_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT,
                                    resolvedAs(VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL)));
    if (msaa && !copyBackdrop)
      before.push_back(imageBarrier(msaaColor.image, VK_IMAGE_ASPECT_COLOR_BIT, colorStage | VK_PIPELINE_STAGE_2_RESOLVE_BIT, 0,
                                    VK_IMAGE_LAYOUT_UNDEFINED,
                                    colorStage, VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL));
    before.push_back(depthBarrier());
    pipelineBarrier(cmd, before.data(), static_cast<uint32_t>(before.size()));
  }

  // The opaque and masked meshes, the backdrop behind them, and the blended ones over both (in a
  // second pass through the sRGB view when the shaders encode: blending needs linear light).
  void recordPasses(const Slot& slot, std::span<const Draw> draws, std::span<const gpu::DrawConstants> constants,
                    std::span<const VkCullModeFlags> culls, const VkRect2D& rect) {
    const bool msaa = samples != VK_SAMPLE_COUNT_1_BIT;
    const auto colorStage = VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT;
    const bool encode = pipelines.encodes();  // implies msaa
    const Image& resolved = slot.resolved;
    VkCommandBuffer cmd = slot.cmd;
    const bool copyBackdrop = slot.copiesBackdrop();
    const Image& target = drawTarget(slot);
    const bool blends = pipelines.characterBlend && std::any_of(draws.begin(), draws.end(), [&](const Draw& d) {
      return meshes[d.mesh].alphaMode == AlphaMode::Blend && meshes[d.mesh].indexCount != 0;
    });
    const bool blendPass = encode && blends;
    VkRenderingAttachmentInfo color{VK_STRUCTURE_TYPE_RENDERING_ATTACHMENT_INFO};
    color.imageView = encode ? target.rawView : target.view;
    color.imageLayout = targetAs(VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL);
    color.loadOp = copyBackdrop ? VK_ATTACHMENT_LOAD_OP_LOAD : VK_ATTACHMENT_LOAD_OP_CLEAR;
    color.storeOp = msaa && !encode ? VK_ATTACHMENT_STORE_OP_DONT_CARE : VK_ATTACHMENT_STORE_OP_STORE;
    color.clearValue.color = {{0.0f, 0.0f, 0.0f, slot.backdropSource == Backdrop::None ? 0.0f : 1.0f}};
    if (msaa && !encode) {
      color.resolveMode = VK_RESOLVE_MODE_AVERAGE_BIT;
      color.resolveImageView = resolved.view;
      color.resolveImageLayout = resolvedAs(VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL);
    }
    const VkRenderingAttachmentInfo depthAttachment =
        depthClearedAttachment(blendPass ? VK_ATTACHMENT_STORE_OP_STORE : VK_ATTACHMENT_STORE_OP_DONT_CARE);
    beginRendering(slot, rect, color, depthAttachment);
    auto drawMeshes = [&](AlphaMode mode) {
      VkPipeline bound = VK_NULL_HANDLE;
      for (size_t i = 0; i < draws.size(); ++i) {
        const GpuMesh& m = meshes[draws[i].mesh];
        if (m.alphaMode != mode || m.indexCount == 0) continue;
        const VkPipeline pipeline = mode == AlphaMode::Mask    ? pipelines.characterMask
                                    : mode == AlphaMode::Blend ? pipelines.characterBlend
                                    : m.plain                  ? pipelines.characterPlain
                                                               : pipelines.character;
        if (pipeline != bound) vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, bound = pipeline);
        vkCmdSetCullMode(cmd, culls[i]);
        const VkDeviceSize offset = 0;
        vkCmdBindVertexBuffers(cmd, 0, 1, &m.vertices.buffer, &offset);
        vkCmdBindIndexBuffer(cmd, m.indices.buffer, 0, VK_INDEX_TYPE_UINT32);
        vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, pipelines.layout, PROSODY_SET_MESH, 1, &m.set, 0, nullptr);
        vkCmdPushConstants(cmd, pipelines.layout, VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT, 0,
                           sizeof(gpu::DrawConstants), &constants[i]);
        vkCmdDrawIndexed(cmd, m.indexCount, 1, 0, 0, 0);
      }
    };
    drawMeshes(AlphaMode::Opaque);
    if (pipelines.characterMask) drawMeshes(AlphaMode::Mask);
    // The backdrop goes after the opaque meshes, at the far plane with a depth test, so the pixels
    // they cover never run its shader (with 1x; with MSAA llvmpipe shades them all); blended meshes
    // (hair cards, glasses) go over both. A copied backdrop is already there.
    if (slot.backdropSource == Backdrop::Draw) drawBackdrop(cmd);
    if (blendPass) {
      vkCmdEndRendering(cmd);
      const VkMemoryBarrier2 attachments{VK_STRUCTURE_TYPE_MEMORY_BARRIER_2, nullptr,
                                         colorStage | VK_PIPELINE_STAGE_2_LATE_FRAGMENT_TESTS_BIT,
                                         VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT | VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT,
                                         colorStage | VK_PIPELINE_STAGE_2_EARLY_FRAGMENT_TESTS_BIT,
                                         VK_ACCESS_2_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT |
                                             VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_READ_BIT};
      VkDependencyInfo dependency{VK_STRUCTURE_TYPE_DEPENDENCY_INFO};
      dependency.memoryBarrierCount = 1;
      dependency.pMemoryBarriers = &attachments;
      vkCmdPipelineBarrier2(cmd, &dependency);
      VkRenderingAttachmentInfo linear = color;
      linear.imageView = target.view;
      linear.loadOp = VK_ATTACHMENT_LOAD_OP_LOAD;
      VkRenderingAttachmentInfo depthKept = depthAttachment;
      depthKept.loadOp = VK_ATTACHMENT_LOAD_OP_LOAD;
      depthKept.storeOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
      beginRendering(slot, rect, linear, depthKept);
    }
    if (pipelines.characterBlend) drawMeshes(AlphaMode::Blend);
    vkCmdEndRendering(cmd);
  }

  // The resolve (a command of its own where the shaders encode), the Y'CbCr planes, and the
  // rectangle made visible to the host: in place, or copied into the readback buffer.
  void recordReadback(Slot& slot, const PixelRect& area, const VkRect2D& rect) {
    const auto colorStage = VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT;
    const bool encode = pipelines.encodes();  // implies msaa
    const Image& msaaColor = slot.msaaColor;
    const Image& resolved = slot.resolved;
    VkCommandBuffer cmd = slot.cmd;
    const VkImageLayout resolvedEnd = hostRead ? VK_IMAGE_LAYOUT_GENERAL : VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL;
    VkImageLayout resolvedNow = resolvedAs(VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL);
    if (encode) {
      const VkImageMemoryBarrier2 toResolve =
          imageBarrier(msaaColor.image, VK_IMAGE_ASPECT_COLOR_BIT, colorStage, VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT,
                       VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL, VK_PIPELINE_STAGE_2_RESOLVE_BIT, VK_ACCESS_2_TRANSFER_READ_BIT,
                       VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL);
      pipelineBarrier(cmd, &toResolve, 1);
      VkImageResolve region{};
      region.srcSubresource = region.dstSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
      region.srcOffset = region.dstOffset = {rect.offset.x, rect.offset.y, 0};
      region.extent = {rect.extent.width, rect.extent.height, 1};
      vkCmdResolveImage(cmd, msaaColor.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, resolved.image,
                        resolvedAs(VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL), 1, &region);
      resolvedNow = resolvedAs(VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL);
    }
    VkPipelineStageFlags2 resolvedBy = encode ? VK_PIPELINE_STAGE_2_RESOLVE_BIT : colorStage;
    const VkAccessFlags2 resolvedWrite = encode ? VK_ACCESS_2_TRANSFER_WRITE_BIT : VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT;
    if (options.yuvPlanes) {
      recordPlanes(slot, area, resolvedBy, resolvedWrite, resolvedNow);
      resolvedBy |= VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT;
      resolvedNow = planesReadLayout();
    }
    if (hostRead) {
      // The host reads the image itself after the fence; the rest of it is this slot's last frame.
      const VkImageMemoryBarrier2 toHost = imageBarrier(resolved.image, VK_IMAGE_ASPECT_COLOR_BIT, resolvedBy, resolvedWrite,
                                                        VK_IMAGE_LAYOUT_GENERAL, VK_PIPELINE_STAGE_2_HOST_BIT,
                                                        VK_ACCESS_2_HOST_READ_BIT, VK_IMAGE_LAYOUT_GENERAL);
      pipelineBarrier(cmd, &toHost, 1);
      slot.resolvedLayout = VK_IMAGE_LAYOUT_GENERAL;
      return;
    }

    VkImageMemoryBarrier2 toCopy = imageBarrier(resolved.image, VK_IMAGE_ASPECT_COLOR_BIT, resolvedBy, resolvedWrite, resolvedNow,
                                                VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_READ_BIT, resolvedEnd);
    pipelineBarrier(cmd, &toCopy, 1);
    // Only the redrawn rectangle travels; the readback buffer keeps the rest from the slot's last frame.
    VkBufferImageCopy region{};
    region.bufferOffset = (VkDeviceSize(area.y0) * options.width + area.x0) * bytesPerPixel(options.format);
    region.bufferRowLength = options.width;
    region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    region.imageOffset = {int32_t(area.x0), int32_t(area.y0), 0};
    region.imageExtent = {rect.extent.width, rect.extent.height, 1};
    slot.resolvedLayout = resolvedEnd;
    vkCmdCopyImageToBuffer(cmd, resolved.image, resolvedEnd, slot.readback.buffer, 1, &region);
    const VkBufferMemoryBarrier2 toHost = hostReadBarrier(slot.readback.buffer, VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT);
    pipelineBarrier(cmd, nullptr, 0, &toHost, 1);
  }
};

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

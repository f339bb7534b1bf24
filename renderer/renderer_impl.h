// The renderer's private state, Renderer::Impl, shared by renderer.cpp (the device, resources,
// frame slots, submit and collect) and frame_commands.cpp (a frame's command buffer). Internal to
// renderer/: nothing outside includes it, and its Vulkan types stay out of renderer.h.
#pragma once

#include <array>
#include <optional>
#include <span>
#include <vector>

#include <glm/glm.hpp>

#include "renderer/pipelines.h"
#include "renderer/renderer.h"
#include "renderer/screen_bounds.h"
#include "renderer/vk_util.h"
#include "shaders/interface.h"

namespace prosody::render {

constexpr VkFormat kDepthFormat = VK_FORMAT_D32_SFLOAT;
constexpr uint32_t kMeshSetsPerPool = 64;

inline VkFormat colorFormat(PixelFormat f) {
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
  // thread makes after waiting for the rasterisers (renderer/README.md: frames in flight).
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
  // renderer.cpp: the device and its images, frame slots, resources, submit and collect.
  explicit Impl(const RendererOptions& o);
  ~Impl() { destroy(); }

  void init();
  static constexpr VkImageUsageFlags kResolvedUsage =
      VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT;
  // The Y'CbCr conversion reads the resolved image through its UNORM view: the stored bytes.
  VkImageUsageFlags resolvedUsage() const { return kResolvedUsage | (options.yuvPlanes ? VK_IMAGE_USAGE_SAMPLED_BIT : 0); }
  VkFormat rawResolvedFormat() const { return options.yuvPlanes ? VK_FORMAT_R8G8B8A8_UNORM : VK_FORMAT_UNDEFINED; }

  void createSlot(Slot& slot);
  void makeSlot(Slot& slot);
  VkDescriptorSet onlySet(std::span<const VkDescriptorPoolSize> sizes, VkDescriptorSetLayout layout, VkDescriptorPool& pool);

  // The layout yuv420.comp reads the resolved image in: the host's GENERAL where it reads it in place.
  VkImageLayout planesReadLayout() const { return hostRead ? VK_IMAGE_LAYOUT_GENERAL : VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL; }

  void makePlanes(Slot& slot);
  void destroySlot(Slot& slot);
  void destroy();
  void writeFrameSet(Slot& slot);
  // Textures and meshes, uploaded once a renderer.
  Image uploadTexture(const TextureData& data);
  TextureId addTexture(const TextureData& data);
  VkDescriptorSet allocateMeshSet();
  MeshId addMesh(const MeshData& m);
  void setTriangles(MeshId id, std::span<const uint32_t> indices);
  // Frames: their slots, uniforms and draws, submitted and collected.
  void ensureCapacity(Slot& slot, Buffer& buffer, VkDeviceSize bytes);
  void waitForFrames();
  Slot& inFlightSlot(uint32_t k);
  gpu::SceneUniforms sceneUniforms(const Camera& camera, const Stage& stage) const;
  size_t frameBytes() const { return size_t(options.width) * options.height * bytesPerPixel(options.format); }
  // The Y'CbCr planes' layout; bytes 0 without yuvPlanes.
  PlaneLayout planeLayout() const { return options.yuvPlanes ? render::planeLayout(options.width, options.height) : PlaneLayout{}; }

  void render(const Camera& camera, const Stage& stage, std::span<const Draw> draws, std::span<std::byte> pixels);
  void submit(const Camera& camera, const Stage& stage, std::span<const Draw> draws);
  void collect(std::span<std::byte> pixels, std::span<std::byte> planes = {});
  void prepare(bool plain);
  void dropMeshesFrom(size_t first);
  void destroyMesh(GpuMesh& m);
  std::optional<PixelRect> characterRect(const glm::mat4& viewProj, std::span<const Draw> draws) const;
  static VkCullModeFlags cullMode(const GpuMesh& m, std::span<const glm::mat4> palette);
  // frame_commands.cpp: one frame's command buffer.
  VkImageMemoryBarrier2 depthBarrier() const;
  VkRenderingAttachmentInfo depthClearedAttachment(VkAttachmentStoreOp store = VK_ATTACHMENT_STORE_OP_DONT_CARE) const;
  void beginRendering(const Slot& slot, const VkRect2D& rect, const VkRenderingAttachmentInfo& color, const VkRenderingAttachmentInfo& depthAttachment);
  void drawBackdrop(VkCommandBuffer cmd);
  void recordBackdropImage(const Slot& slot);
  void recordPlanes(const Slot& slot, const PixelRect& area, VkPipelineStageFlags2 resolvedBy, VkAccessFlags2 resolvedWrite,
                    VkImageLayout resolvedNow);

  // The layouts of the resolved image: always GENERAL where the host reads it in place.
  VkImageLayout resolvedAs(VkImageLayout optimal) const { return hostRead ? VK_IMAGE_LAYOUT_GENERAL : optimal; }
  // The attachment the meshes are drawn into: the MSAA image, or the resolved one at one sample.
  const Image& drawTarget(const Slot& slot) const { return samples != VK_SAMPLE_COUNT_1_BIT ? slot.msaaColor : slot.resolved; }
  VkImageLayout targetAs(VkImageLayout optimal) const { return samples != VK_SAMPLE_COUNT_1_BIT ? optimal : resolvedAs(optimal); }

  void record(Slot& slot, std::span<const Draw> draws, std::span<const gpu::DrawConstants> constants, std::span<const VkCullModeFlags> culls,
              const PixelRect& area);
  void recordTargetsReady(Slot& slot, const PixelRect& area);
  void recordPasses(const Slot& slot, std::span<const Draw> draws, std::span<const gpu::DrawConstants> constants,
                    std::span<const VkCullModeFlags> culls, const VkRect2D& rect);
  void recordReadback(Slot& slot, const PixelRect& area, const VkRect2D& rect);
};

}  // namespace prosody::render

// Headless Vulkan renderer for skinned, morphing characters. Knows nothing of audio, glTF or
// animation: it takes meshes once, then per frame a camera, a stage and, per draw, a joint-matrix
// palette and morph weights, and returns pixels in host memory. No Vulkan types in this header.
//
// Skinning and morph targets run in the vertex shader. render() is synchronous; submit() and
// collect() keep up to kMaxFramesInFlight frames in flight, so a GPU works on one frame while the
// host poses and records the next (lavapipe's queue thread still finishes each frame before it
// sets up the next; two renderers overlap there, renderer/README.md). The renderer is not
// thread-safe; use one per thread.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "renderer/screen_bounds.h"

namespace prosody::render {

enum class PixelFormat {
  Srgb8,       // RGBA 8-bit, sRGB-encoded (PNG, video). 4 bytes per pixel.
  LinearHalf,  // RGBA IEEE half floats, scene-linear (EXR). 8 bytes per pixel.
};
size_t bytesPerPixel(PixelFormat format);

struct RendererOptions {
  uint32_t width = 1280;
  uint32_t height = 720;
  PixelFormat format = PixelFormat::Srgb8;
  uint32_t samples = 4;     // MSAA samples: 1 or 4 (all lavapipe supports)
  std::string device;       // "" picks the best device; a number is an index; else a name substring
  bool validation = false;  // Khronos validation layer; messages are counted and printed to stderr
  // While the camera and stage stay as they were, shade only the rectangle the character can cover
  // this frame or covered last frame, and keep the rest of the last image (screen_bounds.h). The
  // pixels are the same either way; false draws every pixel of every frame.
  bool cropToCharacter = true;
  // Also convert each frame on the device into the planes H.264 takes (BT.709 Y'CbCr, limited
  // range, 4:2:0; planeLayout() says where they lie), which collect() hands out with or instead of
  // the RGBA pixels: the encoder's input without a colour conversion on the host. Srgb8 only.
  bool yuvPlanes = false;
  // On a CPU device the host reads the finished frame where the device left it; false copies it into
  // a buffer first, as on a GPU (so lavapipe can test the path a GPU takes). The pixels are the same.
  bool readInPlace = true;
};

// Where a frame's Y'CbCr 4:2:0 planes lie in the bytes collect() gives: Y' from 0, Cb from cbOffset,
// Cr from crOffset; rows of yStride bytes (luma) and cStride bytes (chroma), (height + 1) / 2
// chroma rows. A luma row holds width samples, a chroma row (width + 1) / 2, then padding; an odd
// last column or row is averaged with itself.
struct PlaneLayout {
  uint32_t yStride = 0;
  uint32_t cStride = 0;
  size_t cbOffset = 0;
  size_t crOffset = 0;
  size_t bytes = 0;
};
PlaneLayout planeLayout(uint32_t width, uint32_t height);

struct DeviceInfo {
  uint32_t index = 0;
  std::string name;    // e.g. "llvmpipe (LLVM 15.0.6, 256 bits)"
  std::string type;    // "discrete", "integrated", "virtual", "cpu", "other"
  std::string driver;  // driver info string
  uint32_t apiVersion = 0;
};

// Devices that can run the renderer (Vulkan 1.3 with a graphics queue), in enumeration order.
std::vector<DeviceInfo> listDevices();

// 8-bit RGBA texture, rows top to bottom. srgb: colour data (base colour) rather than linear data.
struct TextureData {
  uint32_t width = 0;
  uint32_t height = 0;
  std::vector<uint8_t> rgba;  // width * height * 4
  bool srgb = true;
};

// A texture uploaded once for any number of meshes (Renderer::addTexture).
using TextureId = uint32_t;
inline constexpr TextureId kNoTexture = ~0u;

// glTF material alpha modes. Blend meshes are drawn after the opaque ones and the backdrop, in draw
// order, blended over them without writing depth (order them back to front where it matters).
enum class AlphaMode { Opaque, Mask, Blend };

// One drawable mesh in bind space. The renderer copies everything; spans need only outlive addMesh.
struct MeshData {
  std::span<const glm::vec3> positions;    // required, V entries
  std::span<const glm::vec3> normals;      // V entries (required)
  std::span<const glm::vec2> uvs;          // V entries or empty
  std::span<const glm::u16vec4> joints;    // V entries or empty (then every vertex follows palette[0])
  std::span<const glm::vec4> weights;      // V entries, each summing to 1, or empty
  std::span<const uint32_t> indices;       // triangle list, each < V
  uint32_t morphTargetCount = 0;
  std::span<const uint32_t> morphVertices;    // the vertices the targets move, ascending, each < V
  std::span<const glm::vec3> morphPositions;  // morphTargetCount * morphVertices.size() deltas, target-major
  std::span<const glm::vec3> morphNormals;    // same size, or empty
  std::span<const glm::vec4> colors;          // V linear RGBA vertex colours (COLOR_0), or empty
  glm::vec4 baseColor{1.0f};                  // linear RGBA factor
  float roughness = 0.6f;
  TextureId baseColorTexture = kNoTexture;    // from addTexture, or none
  AlphaMode alphaMode = AlphaMode::Opaque;
  float alphaCutoff = 0.5f;                   // Mask: fragments with less alpha are not drawn
  bool unlit = false;                         // KHR_materials_unlit: base colour without lighting
  bool doubleSided = true;                    // false: back faces are culled (glTF's default material)
  glm::mat3 uvTransform{1.0f};                // KHR_texture_transform, applied to uvs (column-major)
};

using MeshId = uint32_t;

// Frames a renderer can have submitted and not yet collected.
inline constexpr uint32_t kMaxFramesInFlight = 2;

// One mesh drawn with its palette (model-space matrix per joint index used by the mesh; at least one)
// and its morph weights (morphTargetCount values).
struct Draw {
  MeshId mesh = 0;
  std::span<const glm::mat4> palette;
  std::span<const float> morphWeights;
};

// Right-handed, Y up; projection maps depth to [0, 1] (GLM_FORCE_DEPTH_ZERO_TO_ONE) with clip Y up.
struct Camera {
  glm::mat4 view{1.0f};
  glm::mat4 projection{1.0f};
};

// The set around the character: backdrop gradient, a floor that fades out, a soft contact shadow.
struct Stage {
  bool floor = true;
  float floorHeight = 0.0f;           // metres (world Y)
  glm::vec3 contactCenter{0.0f};      // where the character stands
  float contactRadius = 0.35f;        // metres
  // A scene's other people's contact shadows (xyz centre on the floor, w radius; w 0: none), and
  // the floor fades from the nearest person rather than from contactCenter alone.
  std::array<glm::vec4, 3> moreContacts{};
  // False: no backdrop, floor or contact shadow; the character over transparent black, alpha its
  // coverage (colour premultiplied, the MSAA resolve averaging in linear light) for compositing.
  bool backdrop = true;
};

// Vulkan or device failure. deviceLost: worth retrying on a fresh device (sysexits 75).
class RenderError : public std::runtime_error {
 public:
  RenderError(const std::string& what, bool deviceLost) : std::runtime_error(what), deviceLost_(deviceLost) {}
  bool deviceLost() const { return deviceLost_; }

 private:
  bool deviceLost_;
};

class Renderer {
 public:
  explicit Renderer(const RendererOptions& options);
  ~Renderer();
  Renderer(Renderer&&) noexcept;
  Renderer& operator=(Renderer&&) noexcept;
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  const DeviceInfo& device() const;
  const RendererOptions& options() const;
  size_t frameBytes() const;  // width * height * bytesPerPixel(format)

  // Uploads a texture for meshes to share (a character's meshes mostly sample one atlas: uploaded
  // once, not once a mesh). Throws std::invalid_argument when its size does not match its pixels.
  TextureId addTexture(const TextureData& texture);

  // Uploads a mesh. Throws std::invalid_argument on inconsistent sizes, indices out of range or a
  // texture addTexture did not give.
  MeshId addMesh(const MeshData& mesh);

  // From now on draws only these triangles of a mesh: a subset of the indices addMesh had, such as
  // those a line shows (jobs/characters/hidden_triangles.h); addMesh's own list draws them all
  // again. Throws std::invalid_argument for more indices than addMesh had, a count not a multiple
  // of 3, or an index out of range.
  void setTriangles(MeshId mesh, std::span<const uint32_t> indices);

  // Renders one frame into pixels (frameBytes() bytes, rows top to bottom, RGBA).
  // Throws std::invalid_argument if a draw's palette or weights are too short for its mesh.
  void render(const Camera& camera, const Stage& stage, std::span<const Draw> draws, std::span<std::byte> pixels);

  // Frames in flight: submit() records and submits a frame and returns without waiting for it;
  // collect() waits for the oldest submitted frame and copies its pixels out (frameBytes() bytes).
  // Frames come back in submission order and are the pixels render() would give. submit() throws
  // std::logic_error with kMaxFramesInFlight frames uncollected, collect() with none, render() with
  // any. Meshes may be added while frames are in flight; setTriangles() waits for them to render.
  void submit(const Camera& camera, const Stage& stage, std::span<const Draw> draws);
  void collect(std::span<std::byte> pixels);
  // The same with the frame's Y'CbCr planes (RendererOptions::yuvPlanes; planeLayout().bytes bytes)
  // too. Either span may be empty: that one is not copied.
  void collect(std::span<std::byte> pixels, std::span<std::byte> planes);
  uint32_t framesInFlight() const;
  // The planes' layout at this renderer's size; bytes 0 without RendererOptions::yuvPlanes.
  PlaneLayout planeLayout() const;

  // Compiles the shaders now rather than at the first render() (llvmpipe compiles at first draw),
  // so a renderer made on another thread while the line is analysed has them ready. Meshes added
  // before are kept; the next render() draws the whole frame. Optional. plainMaterials: the
  // character's opaque meshes have no texture and no vertex colour (the built-in mannequin), which
  // have their own pipeline; the other one compiles at its first draw.
  void prepare(bool plainMaterials = false);

  // The pixels the last frame collected (or rendered) shaded: the whole image, or the character's
  // rectangle with that of the frame its slot drew before.
  PixelRect lastShaded() const;
  // Whether that frame started from the kept copy of the backdrop instead of drawing it
  // (a still stage after its first frame).
  bool lastCopiedBackdrop() const;

  // Validation-layer warnings and errors seen so far (0 when validation is off).
  uint32_t validationMessages() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace prosody::render

// Layouts shared by the GLSL shaders and the C++ renderer. Included from both: GLSL sees the
// declarations below as written; C++ maps the GLSL types onto GLM and checks sizes with
// static_assert in renderer/. std140 for the uniform block, std430 for storage buffers.
#ifndef PROSODY_SHADERS_INTERFACE_H
#define PROSODY_SHADERS_INTERFACE_H

#ifdef __cplusplus
#include <cstdint>
#include <glm/glm.hpp>
namespace prosody::render::gpu {
using vec4 = glm::vec4;
using mat4 = glm::mat4;
using uint = std::uint32_t;
#define PROSODY_STRUCT(name) struct name
#else
#define PROSODY_STRUCT(name) struct name
#endif

// Descriptor bindings. Set 0 changes per frame; set 1 per mesh.
#define PROSODY_SET_FRAME 0
#define PROSODY_BINDING_SCENE 0
#define PROSODY_BINDING_PALETTE 1
#define PROSODY_BINDING_ACTIVE_MORPHS 2
#define PROSODY_SET_MESH 1
#define PROSODY_BINDING_MORPHS 0
#define PROSODY_BINDING_BASE_COLOR 1
// The Y'CbCr conversion's own set (yuv420.comp): the frame through its UNORM view, and the planes.
#define PROSODY_BINDING_PLANES_FRAME 0
#define PROSODY_BINDING_PLANES_OUT 1

// Scene constants for one frame (uniform buffer, std140). Directions point from the surface
// towards the light, in world space; colours are linear and already multiplied by intensity.
PROSODY_STRUCT(SceneUniforms) {
  mat4 viewProj;
  mat4 invViewProj;
  vec4 cameraPosition;  // xyz world position, w unused
  vec4 keyDirection;
  vec4 keyColor;
  vec4 fillDirection;
  vec4 fillColor;
  vec4 rimDirection;
  vec4 rimColor;
  vec4 skyAmbient;     // hemisphere ambient from above
  vec4 groundAmbient;  // hemisphere ambient from below
  vec4 backdropTop;    // backdrop gradient, linear
  vec4 backdropBottom;
  vec4 floorColor;
  vec4 contact;        // xyz centre of the contact shadow on the floor, w its radius (m)
  vec4 floorParams;    // x floor height (m), y floor visible (0/1), z shadow strength 0..1, w fade distance (m)
  vec4 moreContacts[3];  // the contact shadows of a scene's other people, as `contact`; w 0: none
};

// Alpha modes, as glTF's material.alphaMode: the character.frag specialisation constant
// PROSODY_CONSTANT_ALPHA_MODE, one pipeline per mode.
#define PROSODY_CONSTANT_ALPHA_MODE 0
#define PROSODY_ALPHA_OPAQUE 0
#define PROSODY_ALPHA_MASK 1
#define PROSODY_ALPHA_BLEND 2

// Whether a fragment shader writes its colour sRGB-encoded (a bool specialisation constant, both
// shaders). With MSAA, the sRGB colour attachment is drawn through a UNORM view and the shader
// encodes once per fragment: an sRGB attachment encodes again for every sample it stores (4x the
// work in llvmpipe). The resolve, through the sRGB format, still averages in linear light.
#define PROSODY_CONSTANT_ENCODE_SRGB 1

// A plain mesh (no texture, no COLOR_0) is drawn by an OPAQUE pipeline whose character.frag reads
// neither its UV nor its vertex colour (a bool specialisation constant): llvmpipe sets up and
// interpolates every input a shader reads, per triangle and per 4x4 block it runs on.
#define PROSODY_CONSTANT_PLAIN 2

// A vertex's row in its mesh's packed morph deltas when no target moves it (the vertex attribute
// morphIndex): its shader skips the morph loop.
#define PROSODY_UNMORPHED 0xFFFFFFFFu

// Per draw (push constants, 80 bytes of the 128 every device guarantees).
PROSODY_STRUCT(DrawConstants) {
  vec4 baseColor;   // linear RGBA factor, multiplied with the texture and the vertex colour
  uint jointOffset;  // first palette matrix of this draw
  uint morphOffset;  // first ActiveMorph of this draw
  uint morphCount;   // ActiveMorphs of this draw: the mesh's targets with a non-zero weight
  uint morphStride;  // rows of this mesh's packed morph deltas: the vertices some target moves
  vec4 material;     // x roughness 0..1, y has texture (0/1), z unused, w unlit (0/1)
  vec4 uvRow0;       // KHR_texture_transform: u' = dot(xy, uv) + z; w alpha cutoff (MASK)
  vec4 uvRow1;       // v' = dot(xy, uv) + z; w unused
};

// A morph target a draw uses this frame (storage buffer, std430): the mesh's target index and its
// weight. A draw lists only the targets whose weight is not zero and that move some vertex, so the
// vertex shader loops over the few a face shows at once, not all its targets.
PROSODY_STRUCT(ActiveMorph) {
  uint target;
  float weight;
};

// The Y'CbCr conversion of one frame (push constants): which 8x2-pixel blocks to convert, and
// where the planes lie in the output buffer (bytes; every offset and stride a multiple of 4).
PROSODY_STRUCT(PlanesConstants) {
  uint originX;   // first pixel column (a multiple of 8) and row (a multiple of 2)
  uint originY;
  uint blocksX;   // blocks across and down from there
  uint blocksY;
  uint width;     // the frame's size: reads past it take its last column or row
  uint height;
  uint yStride;   // bytes per luma row
  uint cStride;   // bytes per chroma row (Cb and Cr alike)
  uint cbOffset;  // where the Cb and Cr planes start (luma starts at 0)
  uint crOffset;
};

#ifdef __cplusplus
static_assert(sizeof(PlanesConstants) == 40);
static_assert(sizeof(ActiveMorph) == 8);
static_assert(sizeof(SceneUniforms) == 2 * 64 + 17 * 16);
static_assert(sizeof(DrawConstants) == 80);
}  // namespace prosody::render::gpu
#endif
#undef PROSODY_STRUCT
#endif

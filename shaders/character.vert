#version 450
// GPU skinning and morph targets: morph deltas are added in bind space first (glTF 2.0 3.7.2.2),
// then the vertex is linear-blend skinned by up to four palette matrices.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(location = 0) in vec3 inPosition;
layout(location = 1) in vec3 inNormal;
layout(location = 2) in vec2 inUv;
layout(location = 3) in uvec4 inJoints;
layout(location = 4) in vec4 inWeights;
layout(location = 5) in vec4 inColor;
layout(location = 6) in uint inMorphIndex;

layout(set = PROSODY_SET_FRAME, binding = PROSODY_BINDING_PALETTE, std430) readonly buffer PaletteBlock {
  mat4 palette[];
};
layout(set = PROSODY_SET_FRAME, binding = PROSODY_BINDING_ACTIVE_MORPHS, std430) readonly buffer ActiveMorphBlock {
  ActiveMorph activeMorphs[];
};
// Two vec4 per (target, moved vertex): position delta then normal delta, target-major, a row per
// vertex that some target moves (Renderer::addMesh packs them; most of a body never moves).
layout(set = PROSODY_SET_MESH, binding = PROSODY_BINDING_MORPHS, std430) readonly buffer MorphBlock {
  vec4 morphDeltas[];
};
layout(push_constant) uniform DrawBlock {
  DrawConstants draw;
};

layout(location = 0) out vec3 outWorldPosition;
layout(location = 1) out vec3 outWorldNormal;
layout(location = 2) out vec2 outUv;
layout(location = 3) out vec4 outColor;

void main() {
  vec3 position = inPosition;
  vec3 normal = inNormal;
  // A vertex no target moves would add zeros: the same position and normal without the loop.
  if (inMorphIndex != PROSODY_UNMORPHED) {
    for (uint i = 0u; i < draw.morphCount; ++i) {
      ActiveMorph morph = activeMorphs[draw.morphOffset + i];
      uint base = (morph.target * draw.morphStride + inMorphIndex) * 2u;
      position += morph.weight * morphDeltas[base].xyz;
      normal += morph.weight * morphDeltas[base + 1u].xyz;
    }
  }

  mat4 skin = inWeights.x * palette[draw.jointOffset + inJoints.x] +
              inWeights.y * palette[draw.jointOffset + inJoints.y] +
              inWeights.z * palette[draw.jointOffset + inJoints.z] +
              inWeights.w * palette[draw.jointOffset + inJoints.w];

  vec4 world = skin * vec4(position, 1.0);
  // Inverse transpose keeps normals right under the breathing layer's non-uniform chest scale.
  mat3 normalMatrix = transpose(inverse(mat3(skin)));
  outWorldPosition = world.xyz;
  outWorldNormal = normalMatrix * normal;
  outUv = vec2(dot(draw.uvRow0.xy, inUv) + draw.uvRow0.z, dot(draw.uvRow1.xy, inUv) + draw.uvRow1.z);
  outColor = inColor;
  gl_Position = scene.viewProj * world;
}

#version 450
// Previs look: key, fill and rim lights, hemisphere ambient, a soft specular lobe. Output is linear;
// an sRGB attachment encodes it, a half-float attachment keeps it linear for EXR.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(set = PROSODY_SET_MESH, binding = PROSODY_BINDING_BASE_COLOR) uniform sampler2D baseColorTexture;
// The material's alpha mode, one pipeline each. An opaque pipeline has no discard in it, so the
// rasteriser can test depth before shading (llvmpipe runs no shader for a hidden opaque fragment).
layout(constant_id = PROSODY_CONSTANT_ALPHA_MODE) const int kAlphaMode = PROSODY_ALPHA_OPAQUE;
layout(constant_id = PROSODY_CONSTANT_PLAIN) const bool kPlain = false;  // no texture, no vertex colour
layout(push_constant) uniform DrawBlock {
  DrawConstants draw;
};

layout(location = 0) in vec3 inWorldPosition;
layout(location = 1) in vec3 inWorldNormal;
layout(location = 2) in vec2 inUv;
layout(location = 3) in vec4 inColor;
layout(location = 0) out vec4 outColor;

// Wrapped Lambert: light reaches a little past the terminator, which reads softer, like skin or clay.
float wrapDiffuse(float nl, float wrap) {
  return max((nl + wrap) / (1.0 + wrap), 0.0);
}

void main() {
  vec4 base = draw.baseColor;
  if (!kPlain) {
    base *= inColor;
    if (draw.material.y > 0.5) base *= texture(baseColorTexture, inUv);
  }
  if (kAlphaMode == PROSODY_ALPHA_MASK && base.a < draw.uvRow0.w) discard;
  float alpha = kAlphaMode == PROSODY_ALPHA_BLEND ? base.a : 1.0;
  if (draw.material.w > 0.5) {  // KHR_materials_unlit: the colour as authored
    outColor = attachmentColor(base.rgb, alpha);
    return;
  }

  vec3 n = normalize(inWorldNormal);
  vec3 v = normalize(scene.cameraPosition.xyz - inWorldPosition);
  if (!gl_FrontFacing) n = -n;  // double-sided: light the side we see

  float roughness = clamp(draw.material.x, 0.05, 1.0);
  float shininess = mix(96.0, 6.0, roughness);
  float specularScale = 0.25 * (1.0 - roughness) + 0.03;

  vec3 color = vec3(0.0);
  // The light directions come normalised (Renderer: world space, unit length). The Blinn-Phong
  // half vector's cosine from the cosines at hand: |l + v|^2 = 2 + 2 l.v for unit l and v.
  float nv = dot(n, v);
  vec3 lights[3] = vec3[3](scene.keyDirection.xyz, scene.fillDirection.xyz, scene.rimDirection.xyz);
  vec3 colors[3] = vec3[3](scene.keyColor.rgb, scene.fillColor.rgb, scene.rimColor.rgb);
  for (int i = 0; i < 3; ++i) {
    vec3 l = lights[i];
    float nl = dot(n, l);
    float diffuse = wrapDiffuse(nl, i == 0 ? 0.2 : 0.5);
    float nh = (nl + nv) * inversesqrt(max(2.0 + 2.0 * dot(l, v), 1e-12));
    float specular = pow(max(nh, 0.0), shininess) * specularScale * step(0.0, nl);
    color += colors[i] * (base.rgb * diffuse + vec3(specular));
  }
  // Rim: a Fresnel-weighted edge light from behind that separates the figure from the backdrop.
  float edge = 1.0 - max(nv, 0.0);
  float fresnel = edge * edge * edge;
  color += scene.rimColor.rgb * fresnel * max(dot(n, scene.rimDirection.xyz) + 0.3, 0.0) * 0.6;

  float up = n.y * 0.5 + 0.5;
  color += base.rgb * mix(scene.groundAmbient.rgb, scene.skyAmbient.rgb, up);
  outColor = attachmentColor(color, alpha);
}

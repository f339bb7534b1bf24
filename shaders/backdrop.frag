#version 450
// A photographer's sweep: a vertical gradient behind the figure, a floor that fades into it, and a
// soft contact shadow under the feet so the figure stands on something.
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(location = 0) in vec2 inNdc;
layout(location = 0) out vec4 outColor;

void main() {
  vec4 nearPoint = scene.invViewProj * vec4(inNdc, 0.0, 1.0);
  vec4 farPoint = scene.invViewProj * vec4(inNdc, 1.0, 1.0);
  vec3 origin = nearPoint.xyz / nearPoint.w;
  vec3 dir = normalize(farPoint.xyz / farPoint.w - origin);

  float t = clamp(dir.y * 2.5 + 0.5, 0.0, 1.0);
  vec3 color = mix(scene.backdropBottom.rgb, scene.backdropTop.rgb, t);

  float floorHeight = scene.floorParams.x;
  if (scene.floorParams.y > 0.5 && dir.y < -1e-4) {
    float dist = (floorHeight - origin.y) / dir.y;
    vec3 hit = origin + dir * dist;
    float r = length(hit.xz - scene.contact.xz) / max(scene.contact.w, 1e-3);
    float shadow = scene.floorParams.z * exp(-2.5 * r * r);
    vec3 floorColor = scene.floorColor.rgb * (1.0 - shadow);
    // The floor fades into the backdrop with distance from the figure: no visible horizon line.
    float fade = clamp(length(hit.xz - scene.contact.xz) / scene.floorParams.w, 0.0, 1.0);
    if (scene.moreContacts[0].w > 0.0) {
      // A scene: everyone's shadow, the floor fading with the distance from the nearest of them.
      float nearest = length(hit.xz - scene.contact.xz);
      for (int k = 0; k < 3; ++k) {
        vec4 other = scene.moreContacts[k];
        if (other.w <= 0.0) continue;
        float rk = length(hit.xz - other.xz) / other.w;
        floorColor *= 1.0 - scene.floorParams.z * exp(-2.5 * rk * rk);
        nearest = min(nearest, length(hit.xz - other.xz));
      }
      fade = clamp(nearest / scene.floorParams.w, 0.0, 1.0);
    }
    color = mix(floorColor, color, fade * fade);
  }
  outColor = attachmentColor(color, 1.0);
}

// Declarations shared by the character and backdrop shaders.
#include "interface.h"

layout(set = PROSODY_SET_FRAME, binding = PROSODY_BINDING_SCENE, std140) uniform SceneBlock {
  SceneUniforms scene;
};

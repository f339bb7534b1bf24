# Characters: the GLB container, glTF import and validation, meshopt and WebP, VRM, the built-in
# mannequin, and the step from a pose to the renderer's draws.
add_library(prosody_characters STATIC
  character_cache.cpp
  glb_container.cpp
  gltf_meshopt.cpp
  gltf_accessors.cpp
  gltf_import.cpp
  hidden_triangles.cpp
  mesh_builder.cpp
  mannequin_body.cpp
  mannequin_face.cpp
  mannequin.cpp
  scene.cpp
  staging.cpp
  texture_image.cpp)
target_link_libraries(prosody_characters
  PUBLIC prosody_base prosody_animation prosody_renderer
  PRIVATE TinyGLTF::TinyGLTF meshoptimizer::meshoptimizer PkgConfig::WEBP nlohmann_json::nlohmann_json prosody_warnings)

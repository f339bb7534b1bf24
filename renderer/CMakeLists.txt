add_library(prosody_renderer STATIC
  vk_util.cpp
  device.cpp
  pipelines.cpp
  renderer.cpp
  frame_commands.cpp
  screen_bounds.cpp)
target_include_directories(prosody_renderer PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(prosody_renderer
  PUBLIC prosody_glm
  PRIVATE Vulkan::Vulkan prosody_shaders prosody_warnings)

# Pure computation: GLM and the standard library only. No Vulkan, no files, no FFmpeg.
add_library(prosody_audio_features STATIC
  audio/loudness.cpp
  audio/fft.cpp
  audio/analyser_node.cpp
  audio/pitch.cpp
  audio/features.cpp
  audio/speech_frames.cpp
  audio/voice_activity.cpp)
target_include_directories(prosody_audio_features PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(prosody_audio_features PRIVATE kissfft::kissfft-float prosody_warnings)

add_library(prosody_animation STATIC
  skeleton.cpp
  rig.cpp
  params.cpp
  gestures.cpp
  base_pose.cpp
  lipsync.cpp
  face_map.cpp
  review_metrics.cpp
  performance.cpp)
target_include_directories(prosody_animation PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(prosody_animation PUBLIC prosody_glm prosody_audio_features PRIVATE prosody_warnings)

# Sound and pictures in and out: libav decode and encode, MP4/MOV, EXR/PNG sequences, the sidecar WAV.
add_library(prosody_media STATIC
  audio_decode.cpp
  video_decode.cpp
  output.cpp
  mp4_writer.cpp
  sidecar_audio.cpp
  image_sequence.cpp
  imaging.cpp
  image_quality.cpp)
target_link_libraries(prosody_media PUBLIC prosody_base PkgConfig::LIBAV PRIVATE Threads::Threads ${CMAKE_DL_LIBS} prosody_warnings)

# OpenImageIO only in a module loaded on first use (imaging.h): linking it costs every process
# about 0.5 s of start-up. Binaries find it beside themselves or one folder up (imaging.cpp).
add_library(prosody_imaging MODULE imaging_module.cpp)
target_include_directories(prosody_imaging PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(prosody_imaging PRIVATE PkgConfig::OIIO PkgConfig::OCIO prosody_warnings)
set_target_properties(prosody_imaging PROPERTIES PREFIX "lib" LIBRARY_OUTPUT_DIRECTORY ${PROSODY_MODULE_DIR})
add_dependencies(prosody_media prosody_imaging)

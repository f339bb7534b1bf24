# The only module that touches files and media libraries: CLI, glTF import, audio decode, outputs.
add_library(prosody_jobs STATIC
  glb_container.cpp
  gltf_meshopt.cpp
  gltf_accessors.cpp
  gltf_import.cpp
  mesh_builder.cpp
  mannequin_body.cpp
  mannequin_face.cpp
  mannequin.cpp
  scene.cpp
  audio_decode.cpp
  output.cpp
  image_sequence.cpp
  sidecar_audio.cpp
  timecode.cpp
  edit_list.cpp
  mp4_writer.cpp
  frame_pipeline.cpp
  render_line.cpp
  commands.cpp
  bench.cpp
  analyze.cpp
  params_json.cpp
  bake.cpp
  motion_report.cpp
  job_file.cpp
  bake_job.cpp
  timeline_plot.cpp
  phoneme_align.cpp
  lipsync_command.cpp
  inspect.cpp
  video_decode.cpp
  review.cpp
  actor_track.cpp
  track_command.cpp
  report_page.cpp
  imaging.cpp
  image_quality.cpp)
target_include_directories(prosody_jobs PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(prosody_jobs
  PUBLIC prosody_animation prosody_renderer
  PRIVATE TinyGLTF::TinyGLTF meshoptimizer::meshoptimizer PkgConfig::WEBP dlib::dlib opencv_core opencv_calib3d nlohmann_json::nlohmann_json PkgConfig::LIBAV prosody_sphinx Threads::Threads ${CMAKE_DL_LIBS} prosody_warnings)

# OpenImageIO only in a module loaded on first use (jobs/imaging.h): linking it costs every process
# about 0.5 s of start-up. Binaries find it beside themselves or one folder up (jobs/imaging.cpp).
add_library(prosody_imaging MODULE imaging_module.cpp)
target_include_directories(prosody_imaging PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(prosody_imaging PRIVATE PkgConfig::OIIO PkgConfig::OCIO prosody_warnings)
set_target_properties(prosody_imaging PROPERTIES PREFIX "lib" LIBRARY_OUTPUT_DIRECTORY ${PROSODY_MODULE_DIR})
add_dependencies(prosody_jobs prosody_imaging)

# The acoustic model and dictionary of Debian's pocketsphinx-en-us, where pkg-config says they are.
# dlib's 68-point face landmark model from Debian's libdlib-data (jobs/actor_track.h).
find_file(PROSODY_FACE_LANDMARKS shape_predictor_68_face_landmarks.dat PATHS /usr/share/dlib NO_DEFAULT_PATH)
if(NOT PROSODY_FACE_LANDMARKS)
  message(FATAL_ERROR "dlib's shape_predictor_68_face_landmarks.dat not found: install libdlib-data (setup.sh)")
endif()
set_source_files_properties(actor_track.cpp PROPERTIES COMPILE_DEFINITIONS "PROSODY_FACE_LANDMARKS=\"${PROSODY_FACE_LANDMARKS}\"")
set_source_files_properties(phoneme_align.cpp PROPERTIES COMPILE_DEFINITIONS "PROSODY_SPHINX_MODELDIR=\"${SPHINX_MODELDIR}\"")

add_executable(prosody main.cpp)
target_link_libraries(prosody PRIVATE prosody_jobs CLI11::CLI11 PkgConfig::LIBAV prosody_warnings)
set_target_properties(prosody PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

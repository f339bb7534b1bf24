# Lines and jobs: job files, a line's plan and its frames, the bake (parallel, resumable), manifests,
# reports, the event log and the baked GLB, the editorial timeline.
add_library(prosody_runner STATIC
  params_json.cpp
  job_file.cpp
  frame_pipeline.cpp
  render_line.cpp
  render_pass.cpp
  dialogue_scene.cpp
  scene_render.cpp
  scene_cut.cpp
  scene_bake.cpp
  bake.cpp
  bake_job.cpp
  edit_list.cpp
  report_page.cpp)
target_link_libraries(prosody_runner
  PUBLIC prosody_base prosody_media prosody_speech prosody_characters prosody_review prosody_animation prosody_renderer
         nlohmann_json::nlohmann_json
  PRIVATE TinyGLTF::TinyGLTF Threads::Threads prosody_warnings)
prosody_precompile(prosody_runner <nlohmann/json.hpp>)

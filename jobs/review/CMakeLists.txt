# For people to look at: the actor beside the render, the actor's face track, the review sheet, the
# timeline and feature tables, and the canvas they are drawn on.
add_library(prosody_review STATIC review.cpp actor_track.cpp timeline_plot.cpp feature_table.cpp)
target_link_libraries(prosody_review
  PUBLIC prosody_base prosody_media prosody_characters prosody_animation
  PRIVATE dlib::dlib opencv_core opencv_calib3d nlohmann_json::nlohmann_json prosody_warnings)
# dlib's 68-point face landmark model from Debian's libdlib-data (actor_track.h).
find_file(PROSODY_FACE_LANDMARKS shape_predictor_68_face_landmarks.dat PATHS /usr/share/dlib NO_DEFAULT_PATH)
if(NOT PROSODY_FACE_LANDMARKS)
  message(FATAL_ERROR "dlib's shape_predictor_68_face_landmarks.dat not found: install libdlib-data (setup.sh)")
endif()
set_source_files_properties(actor_track.cpp PROPERTIES COMPILE_DEFINITIONS "PROSODY_FACE_LANDMARKS=\"${PROSODY_FACE_LANDMARKS}\"")

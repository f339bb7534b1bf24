# The vocabulary every wing shares: the error type and its exit codes, atomic files, bounded inputs,
# timecode, hashing.
add_library(prosody_base STATIC files.cpp inputs.cpp stop.cpp timecode.cpp)
target_include_directories(prosody_base PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(prosody_base PUBLIC nlohmann_json::nlohmann_json PRIVATE prosody_warnings)

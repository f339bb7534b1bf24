# The command line: one file per subcommand (arguments, printing, exit codes) over the runner.
add_library(prosody_cli STATIC
  commands.cpp
  analyze_command.cpp
  bench.cpp
  motion_report.cpp
  lipsync_command.cpp
  inspect.cpp
  track_command.cpp)
target_link_libraries(prosody_cli PUBLIC prosody_runner PRIVATE nlohmann_json::nlohmann_json PkgConfig::LIBAV Threads::Threads prosody_warnings)

add_executable(prosody main.cpp)
target_link_libraries(prosody PRIVATE prosody_cli CLI11::CLI11 PkgConfig::LIBAV prosody_warnings)
set_target_properties(prosody PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

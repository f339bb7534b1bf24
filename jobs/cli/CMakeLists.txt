# The command line: main.cpp dispatches; each file adds its subcommands' options (subcommands.h) and
# runs them over the runner: arguments, printing, exit codes.
add_library(prosody_cli STATIC
  commands.cpp
  bake_command.cpp
  analyze_command.cpp
  bench.cpp
  motion_report.cpp
  lipsync_command.cpp
  inspect.cpp
  track_command.cpp)
target_link_libraries(prosody_cli PUBLIC prosody_runner CLI11::CLI11 PRIVATE nlohmann_json::nlohmann_json PkgConfig::LIBAV Threads::Threads prosody_warnings)

add_executable(prosody main.cpp)
target_link_libraries(prosody PRIVATE prosody_cli PkgConfig::LIBAV prosody_warnings)
set_target_properties(prosody PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

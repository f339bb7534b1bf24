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
prosody_precompile(prosody_cli <CLI/CLI.hpp> <nlohmann/json.hpp>)

# prosody-engine is the program; `prosody` a launcher that holds SIGINT/SIGTERM while the engine's
# libraries load (launcher.cpp), so a signal in its first milliseconds is a stop, not a kill. The
# launcher links only libc and has no sanitizer runtime, whose start-up would widen that window.
add_executable(prosody_engine main.cpp)
target_link_libraries(prosody_engine PRIVATE prosody_cli PkgConfig::LIBAV prosody_warnings)
set_target_properties(prosody_engine PROPERTIES OUTPUT_NAME prosody-engine RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
add_executable(prosody launcher.cpp)
target_link_libraries(prosody PRIVATE prosody_warnings)
target_compile_options(prosody PRIVATE -fno-sanitize=all)
target_link_options(prosody PRIVATE -fno-sanitize=all -Wl,--as-needed)
set_target_properties(prosody PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
add_dependencies(prosody prosody_engine)

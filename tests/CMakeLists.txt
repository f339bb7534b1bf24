find_package(GTest REQUIRED)
include(GoogleTest)

# Real test material lives beside the repository, read-only; tests skip with a message without it.
set(PROSODY_SHARED_DATA "${PROJECT_SOURCE_DIR}/../shared/data")

add_library(prosody_test_support STATIC support.cpp)
target_include_directories(prosody_test_support PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(prosody_test_support PUBLIC prosody_jobs GTest::gtest PkgConfig::OIIO nlohmann_json::nlohmann_json PRIVATE prosody_warnings)
target_compile_definitions(prosody_test_support PUBLIC
  PROSODY_SHARED_DATA="${PROSODY_SHARED_DATA}"
  PROSODY_GOLDEN_DIR="${CMAKE_CURRENT_SOURCE_DIR}/golden"
  PROSODY_TEST_OUTPUT="${CMAKE_CURRENT_BINARY_DIR}/output"
  PROSODY_BINARY="$<TARGET_FILE:prosody>"
  PROSODY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(prosody_test_support prosody)
prosody_precompile(prosody_test_support <gtest/gtest.h> <nlohmann/json.hpp>)

function(prosody_test name env)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE prosody_test_support GTest::gtest_main PkgConfig::LIBAV prosody_warnings)
  if(PROSODY_PCH)
    target_precompile_headers(${name} REUSE_FROM prosody_test_support)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 ENVIRONMENT "${env}")
endfunction()

# Under AddressSanitizer, Mesa's Vulkan driver leaks a few bytes per device, reported from a module
# the loader has already unloaded (so no suppression can name it). Tests that create a device run
# without leak detection; every other test keeps it.
set(PROSODY_DEVICE_TEST_ENV "")
if(PROSODY_SANITIZE MATCHES "address")
  set(PROSODY_DEVICE_TEST_ENV "ASAN_OPTIONS=detect_leaks=0")
endif()

prosody_test(unit_tests "" math_test.cpp rig_test.cpp loudness_test.cpp performance_test.cpp base_pose_test.cpp output_test.cpp review_test.cpp
  frame_pipeline_test.cpp hidden_triangles_test.cpp)
prosody_test(import_tests "" import_test.cpp validator_codes_test.cpp)
prosody_test(lipsync_tests "" lipsync_test.cpp)
prosody_test(audio_tests "" audio_decode_test.cpp features_test.cpp voice_activity_test.cpp)
prosody_test(render_tests "${PROSODY_DEVICE_TEST_ENV}" golden_test.cpp)
prosody_test(cli_tests "${PROSODY_DEVICE_TEST_ENV}" cli_test.cpp)
prosody_test(job_tests "${PROSODY_DEVICE_TEST_ENV}" job_test.cpp scene_test.cpp)
prosody_test(interchange_tests "${PROSODY_DEVICE_TEST_ENV}" interchange_test.cpp)
prosody_test(track_tests "${PROSODY_DEVICE_TEST_ENV}" track_test.cpp)
prosody_test(hostile_input_tests "${PROSODY_DEVICE_TEST_ENV}" hostile_input_test.cpp)

# The longest tests first where ctest has no timing history (a fresh clone, as in CI).
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${CMAKE_CURRENT_SOURCE_DIR}/test_costs.cmake)

# animation/ is pure computation; renderer/ knows nothing of audio, glTF or files.
add_test(NAME layering COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/check_layering.cmake)

# .ci/run must run the README's test command, word for word.
add_test(NAME ci_runs_readme_command COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/check_ci.cmake)

find_package(Python3 COMPONENTS Interpreter REQUIRED)

# The READMEs against what they claim: the README's recipes run as written from a scratch layout of
# the checkout, and every table pasted from a command has the columns that command prints now.
add_test(NAME readme_commands_run_as_written
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/readme_test.py commands ${PROJECT_SOURCE_DIR} $<TARGET_FILE:prosody>
                 ${CMAKE_CURRENT_BINARY_DIR}/output/readme_commands)
add_test(NAME readme_figures_match_their_commands
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/readme_test.py figures ${PROJECT_SOURCE_DIR} $<TARGET_FILE:prosody>
                 ${CMAKE_CURRENT_BINARY_DIR}/output/readme_figures)
set_tests_properties(readme_commands_run_as_written readme_figures_match_their_commands PROPERTIES TIMEOUT 600
                     ENVIRONMENT "${PROSODY_DEVICE_TEST_ENV}")

# Every system file the build links, includes or configures from belongs to a package that setup.sh
# or its packages' dependencies install, so a fresh Debian 12 builds what this machine builds; and the
# check fails when setup.sh lacks one (dlib's CMake package links libblas.so and liblapack.so, which
# libdlib-dev does not bring in).
set(link_closure ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/link_closure_test.py)
add_test(NAME link_closure_setup_sh_covers_the_build
         COMMAND ${link_closure} ${PROJECT_SOURCE_DIR}/setup.sh ${PROJECT_BINARY_DIR} ${GLSLANG_VALIDATOR})
add_test(NAME link_closure_names_a_missing_package
         COMMAND ${link_closure} --without libblas-dev,liblapack-dev ${PROJECT_SOURCE_DIR}/setup.sh ${PROJECT_BINARY_DIR})
set_tests_properties(link_closure_setup_sh_covers_the_build PROPERTIES SKIP_RETURN_CODE 77)
set_tests_properties(link_closure_names_a_missing_package PROPERTIES
  PASS_REGULAR_EXPRESSION "libblas\\.so: from libblas-dev, which neither setup\\.sh.*\n.*liblapack\\.so: from liblapack-dev.*2 not covered")

# Blender (setup.sh installs Debian's 3.4) imports the baked GLB of the mannequin and of every shared
# character, and its Video Sequencer takes the MOV and the EXR sequence with its WAV. A machine
# without it fails these tests (run ./setup.sh) rather than skipping them.
find_program(BLENDER blender)
if(NOT BLENDER)
  set(BLENDER blender)  # found at test time where it has been installed since; else the tests say so
endif()
set(need_blender "command -v '${BLENDER}' > /dev/null || { echo 'blender: not installed (./setup.sh installs it)' >&2; exit 1; }")
add_test(NAME blender_imports_every_baked_glb
         COMMAND sh -c "${need_blender} && sh '${CMAKE_CURRENT_SOURCE_DIR}/blender_import_test.sh' '$<TARGET_FILE:prosody>' '${BLENDER}' '${PROJECT_SOURCE_DIR}' '${PROSODY_SHARED_DATA}' '${CMAKE_CURRENT_BINARY_DIR}/output/blender_import'")
set_tests_properties(blender_imports_every_baked_glb PROPERTIES TIMEOUT 300)
# A MOV and an EXR sequence with its WAV at 29.97 in the Video Sequencer: same length, rate and sound.
set(seq ${CMAKE_CURRENT_BINARY_DIR}/output/blender_seq)
add_test(NAME blender_sequencer_takes_the_outputs
         COMMAND sh -c "${need_blender} && rm -rf '${seq}' && '$<TARGET_FILE:prosody>' render --audio '${PROSODY_SHARED_DATA}/audio/cmu_arctic_aew_a0002_male_en.wav' --fps 29.97 --start-timecode 01:00:00:00 --width 64 --height 48 --out '${seq}/line.mov' -q && '$<TARGET_FILE:prosody>' render --audio '${PROSODY_SHARED_DATA}/audio/cmu_arctic_aew_a0002_male_en.wav' --fps 29.97 --width 64 --height 48 --out '${seq}/exr/line.%05d.exr' -q && '${BLENDER}' -b --factory-startup --python-exit-code 1 --python '${CMAKE_CURRENT_SOURCE_DIR}/blender_sequencer.py' -- '${seq}/line.mov' '${seq}/exr/line.00000.exr' '${seq}/exr/line.wav'")
set_tests_properties(blender_sequencer_takes_the_outputs PROPERTIES TIMEOUT 300)

# A real Slurm cluster on localhost (slurm-wlm and munge from setup.sh): the job as an array gives the
# local bake's bytes. Skipped (exit 77) where Slurm is not installed or not root.
add_test(NAME slurm_array_matches_local_bake
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/slurm_array_test.sh $<TARGET_FILE:prosody> ${PROJECT_SOURCE_DIR}
                 ${PROSODY_SHARED_DATA} ${CMAKE_CURRENT_BINARY_DIR}/output/slurm)
set_tests_properties(slurm_array_matches_local_bake PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE
                     ENVIRONMENT "${PROSODY_DEVICE_TEST_ENV}")

# A bake's report.html in headless Chromium (Debian's chromium, playwright-core from npm).
add_test(NAME report_page_in_chromium
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/report_page_test.sh $<TARGET_FILE:prosody> ${PROJECT_SOURCE_DIR}
                 ${PROSODY_SHARED_DATA} ${CMAKE_CURRENT_BINARY_DIR}/output/report_page)
set_tests_properties(report_page_in_chromium PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77 ENVIRONMENT "${PROSODY_DEVICE_TEST_ENV}")

# Fuzz targets, listed once in fuzz/targets.inc. Every build links them all into fuzz_replay and
# replays each target's committed corpus (seeds and the inputs that once broke it) plus real files as
# a test; a clang build with -DPROSODY_FUZZ=ON also makes each a libFuzzer binary, which
# fuzz/run_fuzzers.sh runs (CI: 30 s each).
file(STRINGS fuzz/targets.inc fuzz_lines REGEX "^PROSODY_FUZZ_TARGET")
set(PROSODY_FUZZ_TARGETS "")
foreach(line IN LISTS fuzz_lines)
  string(REGEX REPLACE "^PROSODY_FUZZ_TARGET\\(([a-z_]+)\\)$" "\\1" name "${line}")
  list(APPEND PROSODY_FUZZ_TARGETS ${name})
endforeach()
set(fuzz_objects "")
foreach(name IN LISTS PROSODY_FUZZ_TARGETS)
  add_library(${name}_replay OBJECT fuzz/${name}.cpp)
  target_compile_definitions(${name}_replay PRIVATE LLVMFuzzerTestOneInput=${name} PROSODY_FUZZ_SHARED_DATA="${PROSODY_SHARED_DATA}")
  target_link_libraries(${name}_replay PRIVATE prosody_jobs nlohmann_json::nlohmann_json prosody_warnings)
  list(APPEND fuzz_objects $<TARGET_OBJECTS:${name}_replay>)
  if(PROSODY_FUZZ)
    add_executable(${name} fuzz/${name}.cpp)
    target_compile_definitions(${name} PRIVATE PROSODY_FUZZ_SHARED_DATA="${PROSODY_SHARED_DATA}")
    target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
    target_link_libraries(${name} PRIVATE prosody_jobs nlohmann_json::nlohmann_json prosody_warnings)
  endif()
endforeach()
if(PROSODY_FUZZ)
  add_custom_target(fuzz_all DEPENDS ${PROSODY_FUZZ_TARGETS})
endif()
add_executable(fuzz_replay fuzz/replay.cpp ${fuzz_objects})
target_include_directories(fuzz_replay PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(fuzz_replay PRIVATE prosody_jobs nlohmann_json::nlohmann_json prosody_warnings)

# What each target replays besides its corpus: the real files it is seeded with.
set(fuzz_real_fuzz_character ${PROSODY_SHARED_DATA}/characters)
set(fuzz_real_fuzz_glb ${PROSODY_SHARED_DATA}/characters)
set(fuzz_real_fuzz_job ${PROJECT_SOURCE_DIR}/jobs/examples)
set(fuzz_real_fuzz_audio ${PROSODY_SHARED_DATA}/audio)
set(fuzz_real_fuzz_video ${PROSODY_SHARED_DATA}/video)
foreach(name IN LISTS PROSODY_FUZZ_TARGETS)
  add_test(NAME fuzz_replay_${name} COMMAND fuzz_replay ${name} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/${name} ${fuzz_real_${name}})
  set_tests_properties(fuzz_replay_${name} PROPERTIES TIMEOUT 600 ENVIRONMENT "${PROSODY_DEVICE_TEST_ENV}")
endforeach()

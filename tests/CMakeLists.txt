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

function(prosody_test name env)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE prosody_test_support GTest::gtest_main PkgConfig::LIBAV prosody_warnings)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 ENVIRONMENT "${env}")
endfunction()

# Under AddressSanitizer, Mesa's Vulkan driver leaks a few bytes per device, reported from a module
# the loader has already unloaded (so no suppression can name it). Tests that create a device run
# without leak detection; every other test keeps it.
set(PROSODY_DEVICE_TEST_ENV "")
if(PROSODY_SANITIZE MATCHES "address")
  set(PROSODY_DEVICE_TEST_ENV "ASAN_OPTIONS=detect_leaks=0")
endif()

prosody_test(unit_tests "" math_test.cpp rig_test.cpp loudness_test.cpp performance_test.cpp base_pose_test.cpp output_test.cpp review_test.cpp)
prosody_test(import_tests "" import_test.cpp)
prosody_test(lipsync_tests "" lipsync_test.cpp)
prosody_test(audio_tests "" audio_decode_test.cpp features_test.cpp)
prosody_test(render_tests "${PROSODY_DEVICE_TEST_ENV}" golden_test.cpp)
prosody_test(cli_tests "${PROSODY_DEVICE_TEST_ENV}" cli_test.cpp)
prosody_test(job_tests "${PROSODY_DEVICE_TEST_ENV}" job_test.cpp)

# animation/ is pure computation; renderer/ knows nothing of audio, glTF or files.
add_test(NAME layering COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/check_layering.cmake)

# .ci/run must run the README's test command, word for word.
add_test(NAME ci_runs_readme_command COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/check_ci.cmake)

# Where Blender is installed (not in CI), check that it imports a baked performance with its animation.
find_program(BLENDER blender)
if(BLENDER)
  add_test(NAME blender_imports_baked_glb
           COMMAND sh -c "'$<TARGET_FILE:prosody>' render --audio '${PROSODY_SHARED_DATA}/audio/cmu_arctic_aew_a0002_male_en.wav' --out '${CMAKE_CURRENT_BINARY_DIR}/output/blender.glb' -q && '${BLENDER}' -b --factory-startup --python '${CMAKE_CURRENT_SOURCE_DIR}/blender_import.py' -- '${CMAKE_CURRENT_BINARY_DIR}/output/blender.glb'")
  set_tests_properties(blender_imports_baked_glb PROPERTIES TIMEOUT 300)
endif()

# A real Slurm cluster on localhost (slurm-wlm and munge from setup.sh): the job as an array gives the
# local bake's bytes. Skipped (exit 77) where Slurm is not installed or not root.
add_test(NAME slurm_array_matches_local_bake
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/slurm_array_test.sh $<TARGET_FILE:prosody> ${PROJECT_SOURCE_DIR}
                 ${PROSODY_SHARED_DATA} ${CMAKE_CURRENT_BINARY_DIR}/output/slurm)
set_tests_properties(slurm_array_matches_local_bake PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE
                     ENVIRONMENT "${PROSODY_DEVICE_TEST_ENV}")

# libFuzzer targets (clang only): cmake -DCMAKE_CXX_COMPILER=clang++ -DPROSODY_FUZZ=ON
if(PROSODY_FUZZ)
  add_executable(fuzz_character fuzz/fuzz_character.cpp)
  target_compile_options(fuzz_character PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(fuzz_character PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(fuzz_character PRIVATE prosody_jobs)
endif()

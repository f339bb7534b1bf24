cmake_minimum_required(VERSION 3.25)
project(prosody VERSION 0.1.0 DESCRIPTION "Audio-driven character performance render farm" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(PROSODY_WERROR "Treat compiler warnings as errors (CI turns this on)" OFF)
set(PROSODY_SANITIZE "" CACHE STRING "Sanitizers to build with, e.g. address,undefined")

# Warnings apply to our own targets only; third-party headers come in as SYSTEM.
add_library(prosody_warnings INTERFACE)
target_compile_options(prosody_warnings INTERFACE -Wall -Wextra -Wshadow -Wconversion -Wno-sign-conversion
                                                  -Wno-missing-field-initializers
                                                  $<$<BOOL:${PROSODY_WERROR}>:-Werror>)
# The heaviest third-party headers (CLI11 alone parses in 4.4 s, nlohmann-json 1.7, GoogleTest 1.2),
# parsed once per target rather than once per file: a fifth off each of CI's three builds.
option(PROSODY_PCH "Precompile CLI11, nlohmann-json and GoogleTest once per target" ON)
function(prosody_precompile target)
  if(PROSODY_PCH)
    target_precompile_headers(${target} PRIVATE ${ARGN})
  endif()
endfunction()
option(PROSODY_FUZZ "Build the libFuzzer targets (clang), with coverage instrumentation everywhere" OFF)
if(PROSODY_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
if(PROSODY_SANITIZE)
  add_compile_options(-fsanitize=${PROSODY_SANITIZE} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${PROSODY_SANITIZE})
endif()

find_package(Vulkan 1.3 REQUIRED)
find_package(glm CONFIG REQUIRED)
find_package(TinyGLTF CONFIG REQUIRED)
find_package(nlohmann_json 3.10 CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(Threads REQUIRED)
find_package(kissfft CONFIG REQUIRED COMPONENTS SHARED float)  # Debian ships only the shared library
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBAV REQUIRED IMPORTED_TARGET libavformat libavcodec libavutil libswscale libswresample)
# OpenImageIO's CMake config demands OpenCV headers on Debian 12; pkg-config does not.
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)
pkg_check_modules(OCIO REQUIRED IMPORTED_TARGET OpenColorIO)
# The actor's face: dlib (HOG detector, 68-point shape predictor) and OpenCV's calib3d (solvePnP).
find_package(dlib 19 REQUIRED)
# Only the two OpenCV libraries used (pkg-config's opencv4 would link all 56 into every process).
find_package(OpenCV 4.5 REQUIRED COMPONENTS core calib3d)
pkg_check_modules(WEBP REQUIRED IMPORTED_TARGET libwebp)
# Debian's pocketsphinx.pc names /usr/include/sphinxbase, which the multiarch package does not
# ship (the headers are under the triplet directory); keep only the include paths that exist.
pkg_check_modules(SPHINX REQUIRED pocketsphinx)
pkg_get_variable(SPHINX_MODELDIR pocketsphinx modeldir)
add_library(prosody_sphinx INTERFACE)
foreach(dir IN LISTS SPHINX_INCLUDE_DIRS)
  if(EXISTS "${dir}")
    target_include_directories(prosody_sphinx SYSTEM INTERFACE "${dir}")
  endif()
endforeach()
target_link_libraries(prosody_sphinx INTERFACE ${SPHINX_LINK_LIBRARIES})
find_package(meshoptimizer CONFIG REQUIRED)
find_program(GLSLANG_VALIDATOR glslangValidator REQUIRED)

# GLM conventions fixed once for every target: Vulkan depth range, radians, explicit quaternion ctor.
add_library(prosody_glm INTERFACE)
target_link_libraries(prosody_glm INTERFACE glm::glm)
target_compile_definitions(prosody_glm INTERFACE GLM_FORCE_DEPTH_ZERO_TO_ONE GLM_FORCE_RADIANS GLM_ENABLE_EXPERIMENTAL)

# Where the image module (jobs/media/imaging.h) is built: beside prosody, the folder above the test binaries.
set(PROSODY_MODULE_DIR ${PROJECT_BINARY_DIR})

add_subdirectory(shaders)
add_subdirectory(animation)
add_subdirectory(renderer)
add_subdirectory(jobs)

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()

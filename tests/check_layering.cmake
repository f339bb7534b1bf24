# Fails when a module includes what its layer must not know (STYLE.md, "The shape of the program";
# jobs/README.md, "The architecture"). The arrows point down only:
#   jobs/cli -> jobs/runner -> jobs/review -> jobs/characters, jobs/speech, jobs/media -> jobs/base
# and every wing of jobs/ over animation/ and renderer/, which know nothing of each other or of jobs/.
# forbid(dir pattern why [except]): no file of dir (but those matching the regex `except`) may
# include a header matching pattern.
function(forbid dir pattern why)
  file(GLOB_RECURSE files "${SOURCE_DIR}/${dir}/*.h" "${SOURCE_DIR}/${dir}/*.cpp")
  if(NOT files)
    message(SEND_ERROR "${dir}: no sources found; the layering rules name a folder that is gone")
  endif()
  if(ARGC GREATER 3)
    list(FILTER files EXCLUDE REGEX "${ARGV3}")
  endif()
  foreach(f IN LISTS files)
    file(STRINGS "${f}" hits REGEX "#include[ \t]*[<\"](${pattern})")
    if(hits)
      message(SEND_ERROR "${f}: includes ${hits}; ${why}")
    endif()
  endforeach()
endfunction()

forbid(animation "vulkan/|libav|tiny_gltf|OpenImageIO|renderer/|jobs/|fstream|filesystem" "animation/ is pure computation")
forbid(renderer "libav|tiny_gltf|OpenImageIO|animation/|jobs/|fstream" "renderer/ knows only Vulkan")
file(STRINGS "${SOURCE_DIR}/renderer/renderer.h" vk REGEX "#include[ \t]*[<\"]vulkan")
if(vk)
  message(SEND_ERROR "renderer/renderer.h: the public header must not include Vulkan")
endif()

# The wings of jobs/. Only cli/ parses arguments (CLI11); nothing includes cli/.
set(wings base media speech characters review runner cli)
foreach(wing IN LISTS wings)
  if(NOT wing STREQUAL "cli")
    forbid(jobs/${wing} "CLI/|jobs/cli/" "only jobs/cli/ parses arguments, and no wing looks up into it")
  endif()
endforeach()
forbid(jobs/base "jobs/(media|speech|characters|review|runner)/|libav|libsw|vulkan/|renderer/|animation/|tiny_gltf|OpenImageIO"
       "jobs/base/ is the vocabulary every wing shares and knows none of them")
forbid(jobs/media "jobs/(speech|characters|review|runner)/|vulkan/|renderer/|animation/|tiny_gltf|dlib/|opencv"
       "jobs/media/ moves sound and pictures: no Vulkan, no glTF, no performance")
forbid(jobs/speech "jobs/(characters|review|runner)/|vulkan/|renderer/|tiny_gltf|OpenImageIO"
       "jobs/speech/ aligns words to sound and knows no picture")
forbid(jobs/characters "jobs/(media|speech|review|runner)/|libav|libsw|vulkan/|OpenImageIO|dlib/|opencv"
       "jobs/characters/ reads and makes characters: no libav, no Vulkan types (renderer/renderer.h only)")
forbid(jobs/review "jobs/runner/|vulkan/|renderer/|tiny_gltf"
       "jobs/review/ draws and measures pictures it is given: no Vulkan, no glTF, no runner")
forbid(jobs/runner "vulkan/" "jobs/runner/ drives the renderer through renderer/renderer.h only")
# OpenImageIO is loaded on first use from one module (media/imaging.h); nothing else may link it in.
forbid(jobs "OpenImageIO" "OpenImageIO lives in jobs/media/imaging_module.cpp alone (0.5 s of start-up)" "/media/imaging_module\\.cpp$")

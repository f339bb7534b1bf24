# GLSL -> SPIR-V at build time; each module becomes a C header holding a uint32_t array that the
# renderer embeds. Nothing compiled is committed. Header dependencies come from glslang's depfile.
set(PROSODY_SHADERS character.vert character.frag backdrop.vert backdrop.frag yuv420.comp)
set(generated_dir ${CMAKE_CURRENT_BINARY_DIR}/generated)
file(MAKE_DIRECTORY ${generated_dir}/shaders)

set(outputs)
foreach(shader IN LISTS PROSODY_SHADERS)
  string(REPLACE "." "_" symbol ${shader})
  set(out ${generated_dir}/shaders/${symbol}.spv.h)
  add_custom_command(
    OUTPUT ${out}
    COMMAND ${GLSLANG_VALIDATOR} --quiet --target-env vulkan1.3 --vn kSpirv_${symbol}
            --depfile ${out}.d -o ${out} ${CMAKE_CURRENT_SOURCE_DIR}/${shader}
    MAIN_DEPENDENCY ${shader}
    DEPFILE ${out}.d
    COMMENT "glslang ${shader}"
    VERBATIM)
  list(APPEND outputs ${out})
endforeach()

add_custom_target(prosody_shaders_spirv DEPENDS ${outputs})
add_library(prosody_shaders INTERFACE)
add_dependencies(prosody_shaders prosody_shaders_spirv)
target_include_directories(prosody_shaders INTERFACE ${generated_dir} ${PROJECT_SOURCE_DIR})

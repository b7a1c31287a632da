# sm_render: headless morph frames through OSMesa with one GLSL program, PNG (libpng), GIF
# (ImageMagick, run as a program), glTF morph-target export (Debian's shared tinygltf) and the
# viewer page (its template from viewer/, sm_viewer_template).
find_package(PNG REQUIRED)
find_package(Threads REQUIRED)
find_package(TinyGLTF CONFIG REQUIRED)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET GLOBAL osmesa)
# Global so that tests/ (which read the outputs back) and sm_render's static-link consumers see them.
set_target_properties(PNG::PNG TinyGLTF::TinyGLTF PROPERTIES IMPORTED_GLOBAL TRUE)

# The shaders are embedded at build time; editing one regenerates the header.
set(SM_SHADERS ${CMAKE_CURRENT_SOURCE_DIR}/shaders/morph.vert ${CMAKE_CURRENT_SOURCE_DIR}/shaders/morph.frag)
set(SM_SHADER_HEADER ${CMAKE_CURRENT_BINARY_DIR}/generated/morph_shaders.hpp)
string(REPLACE ";" "|" SM_SHADER_LIST "${SM_SHADERS}")
add_custom_command(
  OUTPUT ${SM_SHADER_HEADER}
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${SM_SHADER_HEADER} "-DINPUTS=${SM_SHADER_LIST}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_shaders.cmake
  DEPENDS ${SM_SHADERS} ${CMAKE_CURRENT_SOURCE_DIR}/embed_shaders.cmake ${CMAKE_SOURCE_DIR}/cmake/write_if_changed.cmake
  COMMENT "Embedding render/shaders into morph_shaders.hpp"
  VERBATIM)

add_library(sm_render render.cpp surface.cpp gltf_export.cpp gif.cpp viewer_page.cpp ${SM_SHADER_HEADER})
target_include_directories(sm_render PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
                           PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(sm_render PUBLIC sm_mesh PRIVATE PkgConfig::OSMESA PNG::PNG TinyGLTF::TinyGLTF Threads::Threads
                      sm_viewer_template nlohmann_json::nlohmann_json)

# viewer/: the interactive morph viewer (viewer/src: three.js, bundled by build.mjs with esbuild into
# one self-contained HTML template). The template is compiled into sm_viewer_template, from which
# `spheremorph morph` writes DIR/viewer.html (render/viewer_page.cpp); the template as built, without
# data, is also the standalone viewer, build/viewer/viewer.html, which opens .glb files.
#
# embed_template.cmake runs at every build (it is cheap when nothing changed): it bundles the page
# again when a source is newer than build/viewer/viewer.html, and writes the generated source only
# when its text changes. Without Node.js or viewer/node_modules (`npm ci` in viewer/, which
# scripts/setup.sh runs) the library holds an empty template and the reason, and a morph says that
# no viewer was written; an `npm ci` after configuring is picked up by the next build.
set(SM_VIEWER_CPP ${CMAKE_CURRENT_BINARY_DIR}/generated/viewer_template.cpp)
set(SM_VIEWER_HTML ${CMAKE_CURRENT_BINARY_DIR}/viewer.html PARENT_SCOPE)
add_custom_target(sm_viewer_template_stamp
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_CURRENT_SOURCE_DIR} -DOUT_HTML=${CMAKE_CURRENT_BINARY_DIR}/viewer.html
          -DOUT_CPP=${SM_VIEWER_CPP} -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_template.cmake
  BYPRODUCTS ${SM_VIEWER_CPP} ${CMAKE_CURRENT_BINARY_DIR}/viewer.html
  COMMENT "viewer template"
  VERBATIM)
add_library(sm_viewer_template STATIC ${SM_VIEWER_CPP})
add_dependencies(sm_viewer_template sm_viewer_template_stamp)

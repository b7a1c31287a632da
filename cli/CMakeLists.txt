# The run pipeline (shared with the experiments) and the thin command-line program.
add_library(sm_pipeline pipeline.cpp)
target_include_directories(sm_pipeline PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sm_pipeline PUBLIC sm_solvers sm_multilevel nlohmann_json::nlohmann_json PRIVATE sm_revision)
target_compile_definitions(sm_pipeline PRIVATE SM_IPOPT_VERSION="${IPOPT_VERSION}")

# The morph pipeline: maps, overlay, export and rendering.
add_library(sm_morph morph.cpp)
target_link_libraries(sm_morph PUBLIC sm_pipeline sm_overlay sm_render)

add_executable(spheremorph main.cpp)
target_link_libraries(spheremorph PRIVATE sm_morph CLI11::CLI11)

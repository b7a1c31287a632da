find_package(GTest CONFIG REQUIRED)
include(GoogleTest)

# sm_unit_test(NAME SOURCES... LIBS ...): a GoogleTest executable whose tests are discovered into
# CTest with the label "unit".
function(sm_unit_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE SM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  gtest_discover_tests(${name} PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)
endfunction()

sm_unit_test(test_mesh SOURCES test_mesh.cpp LIBS sm_mesh)
sm_unit_test(test_problem SOURCES test_problem.cpp LIBS sm_param)
sm_unit_test(test_shapes SOURCES test_shapes.cpp LIBS sm_mesh)
sm_unit_test(test_certificate SOURCES test_certificate.cpp LIBS sm_certificate)
sm_unit_test(test_distortion SOURCES test_distortion.cpp LIBS sm_mesh)
sm_unit_test(test_init_maps SOURCES test_init_maps.cpp LIBS sm_starts)
sm_unit_test(test_ipopt SOURCES test_ipopt.cpp LIBS sm_solvers sm_starts)
sm_unit_test(test_init_maps_shared SOURCES test_init_maps_shared.cpp LIBS sm_starts)
sm_unit_test(test_newton SOURCES test_newton.cpp LIBS sm_solvers sm_starts)
sm_unit_test(test_conformance SOURCES test_conformance.cpp LIBS sm_solvers sm_starts)
sm_unit_test(test_backend_options SOURCES test_backend_options.cpp LIBS sm_solver_api)
sm_unit_test(test_multilevel SOURCES test_multilevel.cpp LIBS sm_multilevel)
# --init auto as a sequence of starts, walked on when the back-end cannot leave one (issue 17).
sm_unit_test(test_auto_starts SOURCES test_auto_starts.cpp LIBS sm_pipeline)
# The distortion objective (issue 17): newton's tangent derivatives, solves, refusals.
sm_unit_test(test_objective SOURCES test_objective.cpp LIBS sm_pipeline sm_solvers)

# The feature stage (paper Section 5): concavity, regions, region graph, matching, landmarks and
# the feature-guided map, each step alone.
sm_unit_test(test_features SOURCES test_features.cpp LIBS sm_features_guided sm_pipeline)

# Morph renderer (OSMesa frames, GIF, glTF); reads its outputs back with libpng and tinygltf.
sm_unit_test(test_render SOURCES test_render.cpp LIBS sm_render PNG::PNG TinyGLTF::TinyGLTF)

# Colours and textures: readers, writers, carrying onto the merged mesh, frames and glTF colours.
sm_unit_test(test_attributes SOURCES test_attributes.cpp LIBS sm_overlay sm_render PNG::PNG TinyGLTF::TinyGLTF)

# The viewer page's data (no browser): base64, the data marker, the template this build carries.
sm_unit_test(test_viewer_page SOURCES test_viewer_page.cpp LIBS sm_render TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json)

# Overlay of two spherical maps; checked against CGAL's arrangement of geodesic arcs.
sm_unit_test(test_overlay SOURCES test_overlay.cpp LIBS sm_overlay sm_starts)
sm_unit_test(test_overlay_cgal SOURCES test_overlay_cgal.cpp LIBS sm_overlay CGAL::CGAL)
if(SPHEREMORPH_SANITIZE)  # CGAL's arrangement iterators trip UBSan's vptr check (CGAL issue #9140: a false positive)
  target_compile_options(test_overlay_cgal PRIVATE -fno-sanitize=vptr)
endif()

# The layering of the includes (check_includes.cmake): nothing includes cli/, core/ nothing above it,
# render/ nothing of solvers/, no back-end another back-end. The self-test makes sure the check still
# catches each kind of forbidden include on small generated trees.
add_test(NAME include_layering COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR}
         -P ${CMAKE_CURRENT_SOURCE_DIR}/check_includes.cmake)
add_test(NAME include_layering_self_test COMMAND ${CMAKE_COMMAND} -DSELF_TEST=ON
         -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/include_check_self_test -P ${CMAKE_CURRENT_SOURCE_DIR}/check_includes.cmake)
set_tests_properties(include_layering include_layering_self_test PROPERTIES LABELS unit)

# Regression over ../shared/data/meshes (label "regression"; skipped with a message when absent).
add_executable(test_regression test_regression.cpp)
target_link_libraries(test_regression PRIVATE sm_pipeline GTest::gtest_main)
target_compile_definitions(test_regression PRIVATE SM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
gtest_discover_tests(test_regression PROPERTIES LABELS regression TIMEOUT 900 DISCOVERY_TIMEOUT 60)

# The command-line program, run as a user would.
sm_unit_test(test_cli SOURCES test_cli.cpp LIBS sm_mesh sm_revision nlohmann_json::nlohmann_json)
target_compile_definitions(test_cli PRIVATE SM_CLI="$<TARGET_FILE:spheremorph>")
add_dependencies(test_cli spheremorph)

# `spheremorph morph` end to end: outputs, merged meshes, stats, refusals.
sm_unit_test(test_morph SOURCES test_morph.cpp LIBS sm_mesh sm_render nlohmann_json::nlohmann_json)
target_compile_definitions(test_morph PRIVATE SM_CLI="$<TARGET_FILE:spheremorph>")
add_dependencies(test_morph spheremorph)

# The viewer page in headless Chromium (label "browser", run by scripts/test.sh): loads offline, the
# slider moves the morph, and its pictures at t = 0 and 1 match the OSMesa frames of A and B.
# Skipped with a message where Chromium, Node.js or viewer/node_modules are missing; failed under CI=true.
find_program(SM_NODE_EXECUTABLE NAMES node nodejs)
if(NOT SM_NODE_EXECUTABLE)
  set(SM_NODE_EXECUTABLE "")
endif()
add_executable(test_viewer test_viewer.cpp)
target_link_libraries(test_viewer PRIVATE sm_render sm_mesh nlohmann_json::nlohmann_json PNG::PNG GTest::gtest_main)
target_compile_definitions(test_viewer PRIVATE SM_SOURCE_DIR="${CMAKE_SOURCE_DIR}" SM_CLI="$<TARGET_FILE:spheremorph>"
                           SM_NODE="${SM_NODE_EXECUTABLE}" SM_VIEWER_STANDALONE="${SM_VIEWER_HTML}")
add_dependencies(test_viewer spheremorph)
gtest_discover_tests(test_viewer PROPERTIES LABELS browser TIMEOUT 300 DISCOVERY_TIMEOUT 60)

# Levels of detail and the experiments runner (run as a batch system would; sm_experiment is
# built with the experiments).
if(SPHEREMORPH_BUILD_BENCHMARKS)
  sm_unit_test(test_experiment SOURCES test_experiment.cpp LIBS sm_mesh nlohmann_json::nlohmann_json)
  target_compile_definitions(test_experiment PRIVATE SM_EXPERIMENT="$<TARGET_FILE:sm_experiment>")
  add_dependencies(test_experiment sm_experiment)
  # The timing and benchmark programs: refusals before any work, inputs never overwritten.
  sm_unit_test(test_tools SOURCES test_tools.cpp LIBS nlohmann_json::nlohmann_json)
  target_compile_definitions(test_tools PRIVATE SM_TIME_PARAM="$<TARGET_FILE:sm_time_param>"
                             SM_BENCH_NEWTON="$<TARGET_FILE:bench_newton>" SM_BENCH_RENDER="$<TARGET_FILE:bench_render>")
  add_dependencies(test_tools sm_time_param bench_newton bench_render)
  # sm_correspondence: ground-truth pairs, correspondence error, morph quality, refusals.
  sm_unit_test(test_correspondence SOURCES test_correspondence.cpp LIBS sm_mesh nlohmann_json::nlohmann_json)
  target_compile_definitions(test_correspondence PRIVATE SM_CORRESPONDENCE="$<TARGET_FILE:sm_correspondence>")
  add_dependencies(test_correspondence sm_correspondence)
endif()

# morph.glb (with colours and texture coordinates) and the sphere maps' glTF files pass the Khronos
# glTF validator (npm gltf-validator in viewer/; label "browser", as it needs the viewer's packages).
add_test(NAME gltf_validator COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/validate_morph_glb.sh $<TARGET_FILE:spheremorph>
         ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/gltf_validator_work)
set_tests_properties(gltf_validator PROPERTIES LABELS browser SKIP_RETURN_CODE 77 TIMEOUT 300)

# The experiment matrix on Snakemake, locally and through a one-host Slurm cluster started by the
# test (label "cluster", run by scripts/test.sh): a job killed mid-run is rerun, not merged
# half-written; the records equal the local run's. Skipped (77, loudly) where Slurm cannot start.
if(SPHEREMORPH_BUILD_BENCHMARKS)
  add_test(NAME workflow_slurm COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_workflow.sh ${CMAKE_SOURCE_DIR}
           ${CMAKE_BINARY_DIR} ${CMAKE_CURRENT_BINARY_DIR}/workflow_work)
  set_tests_properties(workflow_slurm PROPERTIES LABELS cluster SKIP_RETURN_CODE 77 TIMEOUT 900)
endif()

# scripts/report.py (the report generator) on a fixture of records: tables with the paper's numbers
# and ratios, a self-contained index.html (no external reference, every image inline).
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME report_generator COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/test_report.py)
  set_tests_properties(report_generator PROPERTIES LABELS unit TIMEOUT 120)
  # Every relative link in README.md and docs/*.md names a file (and heading) that exists; the
  # self-test checks that the checker fails on a broken link.
  add_test(NAME doc_links_self_test COMMAND Python3::Interpreter ${CMAKE_SOURCE_DIR}/scripts/check_doc_links.py
                                            --self-test)
  add_test(NAME doc_links COMMAND Python3::Interpreter ${CMAKE_SOURCE_DIR}/scripts/check_doc_links.py --root
                                  ${CMAKE_SOURCE_DIR})
  set_tests_properties(doc_links_self_test doc_links PROPERTIES LABELS unit TIMEOUT 60)
endif()

# The report in headless Chromium (label browser): opens offline, no console error, within 2 s.
add_test(NAME report_page COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_report_page.sh ${CMAKE_SOURCE_DIR}
         ${CMAKE_CURRENT_BINARY_DIR}/report_page_work)
set_tests_properties(report_page PROPERTIES LABELS browser SKIP_RETURN_CODE 77 TIMEOUT 120)

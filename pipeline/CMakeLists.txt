# The library layer for runs, shared by the command line, the experiments and the tests.
# sm_pipeline: parameterization run (init + solve + certificate), its stats record and run identity.
add_library(sm_pipeline pipeline.cpp)
target_include_directories(sm_pipeline PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sm_pipeline PUBLIC sm_solvers sm_multilevel nlohmann_json::nlohmann_json PRIVATE sm_revision)
target_compile_definitions(sm_pipeline PRIVATE SM_IPOPT_VERSION="${IPOPT_VERSION}")

# sm_morph: the morph orchestration (maps, overlay, export and rendering into a staged DIR).
add_library(sm_morph morph.cpp)
target_link_libraries(sm_morph PUBLIC sm_pipeline sm_overlay sm_render)

# sm_feature_stage: the feature stage of a morph (automatic pairs and/or landmarks, guided map of B)
# and the inspection outputs of `spheremorph features`.
add_library(sm_feature_stage feature_stage.cpp)
target_link_libraries(sm_feature_stage PUBLIC sm_features_guided nlohmann_json::nlohmann_json)
target_link_libraries(sm_morph PUBLIC sm_feature_stage)

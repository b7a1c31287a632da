# The feature stage (paper Section 5): concavity intensity, feature regions and points, region
# graphs, automatic alignment and matching. CGAL (convex hull) is confined to concavity.cpp.
add_library(sm_features concavity.cpp regions.cpp region_graph.cpp matching.cpp)
target_include_directories(sm_features PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sm_features PUBLIC sm_mesh sm_param sm_starts PRIVATE CGAL::CGAL)
target_compile_definitions(sm_features PRIVATE _USE_MATH_DEFINES)
# Feature-guided re-optimization of a sphere map (closed form, Ipopt, newton) and user landmarks.
add_library(sm_features_guided guided.cpp)
target_link_libraries(sm_features_guided PUBLIC sm_features sm_solvers)

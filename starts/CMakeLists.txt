# The initial maps (paper Section 3.2), one file per algorithm. sm_starts sits on core only;
# sm_multilevel (the coarse-to-fine start and compute_start, auto's multilevel fallback) needs a
# back-end to solve its coarse levels, so it sits above solvers/api (sm_solvers).
add_library(sm_starts laplace.cpp tutte.cpp barycentric.cpp unfold.cpp rotation.cpp auto.cpp start_internal.cpp)
target_include_directories(sm_starts PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sm_starts PUBLIC sm_mesh sm_certificate PRIVATE sm_param)

# Coarse-to-fine start (--init multilevel): decimation, a coarse solve by a registered back-end,
# valid re-insertion of the removed vertices.
add_library(sm_multilevel multilevel.cpp compute_start.cpp)
target_link_libraries(sm_multilevel PUBLIC sm_starts sm_solvers)

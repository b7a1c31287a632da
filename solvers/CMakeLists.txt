# Back-end interface, one target per back-end, and the registry that links what was compiled in.
add_library(sm_solver_api api/solver.cpp)
target_include_directories(sm_solver_api PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/api)
target_link_libraries(sm_solver_api PUBLIC sm_param)

add_library(sm_solvers api/registry.cpp)
target_link_libraries(sm_solvers PUBLIC sm_solver_api)

if(SPHEREMORPH_WITH_IPOPT)
  add_library(sm_solver_ipopt ipopt/ipopt_backend.cpp)
  target_include_directories(sm_solver_ipopt PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/ipopt)
  target_link_libraries(sm_solver_ipopt PUBLIC sm_solver_api PRIVATE PkgConfig::IPOPT)
  target_link_libraries(sm_solvers PUBLIC sm_solver_ipopt)
  target_compile_definitions(sm_solvers PRIVATE SM_HAVE_IPOPT)
endif()

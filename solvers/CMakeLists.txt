# Back-end interface, one target per back-end, and the registry that links what was compiled in.
add_library(sm_solver_api api/solver.cpp api/backend_options.cpp)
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

# Native barrier-Newton back-end (solvers/newton). Uses CHOLMOD when found, else Eigen's
# SimplicialLDLT; OpenMP for the per-face loops when available.
option(SPHEREMORPH_WITH_NEWTON "Build the native barrier-Newton back-end" ON)
if(SPHEREMORPH_WITH_NEWTON)
  add_library(sm_solver_newton newton/newton_backend.cpp newton/newton_barrier.cpp)
  target_include_directories(sm_solver_newton PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/newton)
  target_link_libraries(sm_solver_newton PUBLIC sm_solver_api)
  find_path(SM_CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse)
  find_library(SM_CHOLMOD_LIBRARY cholmod)
  if(SM_CHOLMOD_INCLUDE_DIR AND SM_CHOLMOD_LIBRARY)
    target_include_directories(sm_solver_newton PRIVATE ${SM_CHOLMOD_INCLUDE_DIR})
    target_link_libraries(sm_solver_newton PRIVATE ${SM_CHOLMOD_LIBRARY})
    target_compile_definitions(sm_solver_newton PRIVATE SM_NEWTON_HAVE_CHOLMOD)
  else()
    message(STATUS "newton back-end: CHOLMOD not found, using Eigen's SimplicialLDLT")
  endif()
  find_package(OpenMP COMPONENTS CXX)
  if(OpenMP_CXX_FOUND)
    target_link_libraries(sm_solver_newton PRIVATE OpenMP::OpenMP_CXX)
  endif()
  target_link_libraries(sm_solvers PUBLIC sm_solver_newton)
  target_compile_definitions(sm_solvers PRIVATE SM_HAVE_NEWTON)
endif()

# NLopt back-end (solvers/nlopt): barrier L-BFGS on normalised vertices (default), AUGLAG around
# L-BFGS and SLSQP on the exact constrained problem (dense, size-limited).
# NLopt and Ceres are built by default (ON); -DSPHEREMORPH_WITH_NLOPT=OFF / -DSPHEREMORPH_WITH_CERES=OFF leave them out.
option(SPHEREMORPH_WITH_NLOPT "Build the NLopt back-end" ON)
if(SPHEREMORPH_WITH_NLOPT)
  find_package(NLopt 2.7 CONFIG REQUIRED)
  add_library(sm_solver_nlopt nlopt/nlopt_backend.cpp)
  target_include_directories(sm_solver_nlopt PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/nlopt)
  target_link_libraries(sm_solver_nlopt PUBLIC sm_solver_api PRIVATE NLopt::nlopt)
  target_link_libraries(sm_solvers PUBLIC sm_solver_nlopt)
  target_compile_definitions(sm_solvers PRIVATE SM_HAVE_NLOPT)
endif()

# Ceres back-end (solvers/ceres): vertices on SphereManifold<3>, least-squares objective and a
# per-face barrier residual, trust region with sparse normal Cholesky.
option(SPHEREMORPH_WITH_CERES "Build the Ceres back-end" ON)
if(SPHEREMORPH_WITH_CERES)
  find_package(Ceres 2.1 CONFIG REQUIRED)
  add_library(sm_solver_ceres ceres/ceres_backend.cpp)
  target_include_directories(sm_solver_ceres PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/ceres)
  target_link_libraries(sm_solver_ceres PUBLIC sm_solver_api PRIVATE Ceres::ceres)
  target_link_libraries(sm_solvers PUBLIC sm_solver_ceres)
  target_compile_definitions(sm_solvers PRIVATE SM_HAVE_CERES)
endif()


cmake_minimum_required(VERSION 3.20)
project(spheremorph VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

option(SPHEREMORPH_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(SPHEREMORPH_WITH_IPOPT "Build the Ipopt back-end" ON)
option(SPHEREMORPH_BUILD_TESTS "Build the tests" ON)
option(SPHEREMORPH_BUILD_BENCHMARKS "Build the benchmarks" ON)

if(SPHEREMORPH_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
add_compile_options(-Wall -Wextra -Wno-maybe-uninitialized)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMesh CONFIG REQUIRED)
find_package(CGAL CONFIG REQUIRED)
find_package(nlohmann_json 3 CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(PkgConfig REQUIRED)
if(SPHEREMORPH_WITH_IPOPT)
  pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET GLOBAL ipopt)
endif()

# Revision identity recorded in every stats file and experiment record: sm::git_revision()
# (core/revision.hpp), regenerated at every build by cmake/revision.cmake.
set(SPHEREMORPH_REVISION_CPP ${CMAKE_BINARY_DIR}/generated/revision.cpp)
add_custom_target(sm_revision_stamp
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_SOURCE_DIR} -DOUT=${SPHEREMORPH_REVISION_CPP} -P ${CMAKE_SOURCE_DIR}/cmake/revision.cmake
  BYPRODUCTS ${SPHEREMORPH_REVISION_CPP}
  COMMENT "revision stamp"
  VERBATIM)
add_library(sm_revision STATIC ${SPHEREMORPH_REVISION_CPP})
add_dependencies(sm_revision sm_revision_stamp)
target_include_directories(sm_revision PUBLIC ${CMAKE_SOURCE_DIR}/core)

add_subdirectory(core)
add_subdirectory(solvers)
add_subdirectory(starts)
add_subdirectory(viewer)
add_subdirectory(render)
add_subdirectory(features)
add_subdirectory(pipeline)
add_subdirectory(cli)

if(SPHEREMORPH_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SPHEREMORPH_BUILD_BENCHMARKS)
  add_subdirectory(experiments)
endif()

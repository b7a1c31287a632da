# The layering of the source tree, checked on every include (a CTest, label unit):
#   - nothing outside cli/ includes a header of cli/ (the program sits on top of the library);
#   - core/ includes nothing from starts/, solvers/, pipeline/, render/, features/, cli/, experiments/,
#     tests/;
#   - starts/ (the initial maps) includes nothing from pipeline/, render/, features/, cli/,
#     experiments/, tests/; of starts/, only the multilevel start (the files named in
#     SM_STARTS_ABOVE_SOLVERS: multilevel.*, compute_start.*, target sm_multilevel) includes solvers/,
#     and the other starts (target sm_starts, below it) do not include it;
#   - solvers/ does not include the multilevel start (it sits above the back-ends);
#   - render/ includes nothing from solvers/ (nor pipeline/, cli/, experiments/, tests/);
#   - a back-end folder of solvers/ (every folder there but api/) includes no header of another.
# The project includes headers by bare name ("mesh.hpp") with per-target include directories, so a
# header is resolved as the compiler would find it in the tree: beside the including file, then as a
# path from the source root, then by which source folder holds a file of that name. Headers found
# nowhere in the tree (system, generated) are not the tree's layering and are skipped.
#
#   cmake -DSOURCE_DIR=<root> -P check_includes.cmake              check the tree (fails on a violation)
#   cmake -DSELF_TEST=ON -DWORK_DIR=<scratch> -P check_includes.cmake
#       builds small trees with one forbidden include each and fails unless every one is caught
#       and a clean tree passes (so the check cannot silently stop checking).
cmake_minimum_required(VERSION 3.20)

set(SM_SOURCE_FOLDERS core starts solvers render pipeline cli experiments tests features)
# The files of starts/ that need a back-end (by name without extension): layer "starts/multilevel".
set(SM_STARTS_ABOVE_SOLVERS multilevel compute_start)

# sm_folder_of(<out> <relative path>): the layering folder of a file: "solvers/<sub>" for a file under
# solvers/<sub>/, "starts/multilevel" for a file of starts/ named in SM_STARTS_ABOVE_SOLVERS, else the
# top-level folder.
function(sm_folder_of out rel)
  string(REPLACE "/" ";" parts "${rel}")
  list(GET parts 0 top)
  list(LENGTH parts n)
  if(top STREQUAL "solvers" AND n GREATER 2)
    list(GET parts 1 sub)
    set(top "solvers/${sub}")
  elseif(top STREQUAL "starts")
    get_filename_component(stem "${rel}" NAME_WE)
    if(stem IN_LIST SM_STARTS_ABOVE_SOLVERS)
      set(top "starts/multilevel")
    endif()
  endif()
  set(${out} "${top}" PARENT_SCOPE)
endfunction()

# sm_forbidden(<out> <includer folder> <header folder>): why the include is forbidden, or "".
function(sm_forbidden out from to)
  set(why "")
  string(REGEX REPLACE "/.*" "" to_top "${to}")
  if(to_top STREQUAL "cli" AND NOT from STREQUAL "cli")
    set(why "only cli/ may include a cli/ header")
  elseif(from STREQUAL "core" AND to_top MATCHES "^(starts|solvers|pipeline|render|features|cli|experiments|tests)$")
    set(why "core/ is the bottom layer: it may not include from ${to_top}/")
  elseif(from MATCHES "^starts" AND to_top MATCHES "^(pipeline|render|features|cli|experiments|tests)$")
    set(why "starts/ may not include from ${to_top}/")
  elseif(from STREQUAL "starts" AND to_top STREQUAL "solvers")
    set(why "of starts/, only the multilevel start (${SM_STARTS_ABOVE_SOLVERS}) may include from solvers/")
  elseif(to STREQUAL "starts/multilevel" AND from MATCHES "^(starts|solvers)$|^solvers/")
    set(why "${from}/ may not include the multilevel start (it sits above solvers/)")
  elseif(from STREQUAL "render" AND to_top MATCHES "^(solvers|pipeline|cli|experiments|tests)$")
    set(why "render/ may not include from ${to_top}/")
  elseif(from MATCHES "^solvers/" AND to MATCHES "^solvers/" AND NOT from STREQUAL to)
    string(REGEX REPLACE "^solvers/" "" fb "${from}")
    string(REGEX REPLACE "^solvers/" "" tb "${to}")
    if(NOT fb STREQUAL "api" AND NOT tb STREQUAL "api")  # every folder of solvers/ but api/ is a back-end
      set(why "a back-end (solvers/${fb}) may not include another back-end's header (solvers/${tb})")
    endif()
  endif()
  set(${out} "${why}" PARENT_SCOPE)
endfunction()

# sm_check_tree(<root> <out count> <out report>): every forbidden include under root.
function(sm_check_tree root out_count out_report)
  set(files "")
  foreach(folder IN LISTS SM_SOURCE_FOLDERS)
    if(IS_DIRECTORY "${root}/${folder}")
      file(GLOB_RECURSE found RELATIVE "${root}" "${root}/${folder}/*.hpp" "${root}/${folder}/*.h"
           "${root}/${folder}/*.cpp" "${root}/${folder}/*.cc" "${root}/${folder}/*.inl")
      list(APPEND files ${found})
    endif()
  endforeach()
  # Header name -> the files of that name (a name may live in several folders).
  foreach(f IN LISTS files)
    get_filename_component(name "${f}" NAME)
    string(MAKE_C_IDENTIFIER "${name}" key)
    list(APPEND SM_WHERE_${key} "${f}")
  endforeach()

  set(count 0)
  set(report "")
  foreach(f IN LISTS files)
    sm_folder_of(from "${f}")
    get_filename_component(dir "${f}" DIRECTORY)
    file(STRINGS "${root}/${f}" lines REGEX "^[ \t]*#[ \t]*include[ \t]*\"[^\"]+\"")
    foreach(line IN LISTS lines)
      string(REGEX REPLACE "^[ \t]*#[ \t]*include[ \t]*\"([^\"]+)\".*" "\\1" inc "${line}")
      # As the compiler looks: beside the including file, from the root, then by name.
      set(targets "")
      if(EXISTS "${root}/${dir}/${inc}" AND NOT IS_DIRECTORY "${root}/${dir}/${inc}")
        file(RELATIVE_PATH t "${root}" "${root}/${dir}/${inc}")
        set(targets "${t}")
      elseif(EXISTS "${root}/${inc}" AND NOT IS_DIRECTORY "${root}/${inc}")
        set(targets "${inc}")
      else()
        get_filename_component(name "${inc}" NAME)
        string(MAKE_C_IDENTIFIER "${name}" key)
        set(targets ${SM_WHERE_${key}})
        # A path-qualified include ("newton/x.hpp") names the file whose path ends with it.
        if(NOT inc STREQUAL name)
          set(matching "")
          foreach(t IN LISTS targets)
            string(LENGTH "${t}" lt)
            string(LENGTH "/${inc}" li)
            if(lt GREATER_EQUAL li)
              math(EXPR start "${lt} - ${li}")
              string(SUBSTRING "${t}" ${start} -1 tail)
              if(tail STREQUAL "/${inc}")
                list(APPEND matching "${t}")
              endif()
            endif()
          endforeach()
          set(targets ${matching})
        endif()
      endif()
      foreach(t IN LISTS targets)
        sm_folder_of(to "${t}")
        sm_forbidden(why "${from}" "${to}")
        if(NOT why STREQUAL "")
          math(EXPR count "${count} + 1")
          string(APPEND report "  ${f}: #include \"${inc}\" (${t}): ${why}\n")
        endif()
      endforeach()
    endforeach()
  endforeach()
  set(${out_count} ${count} PARENT_SCOPE)
  set(${out_report} "${report}" PARENT_SCOPE)
endfunction()

if(SELF_TEST)
  if(NOT WORK_DIR)
    message(FATAL_ERROR "check_includes: SELF_TEST needs -DWORK_DIR=<scratch directory>")
  endif()
  # case name | file written | its include; every tree also holds the headers named below.
  set(cases
      "cli_from_pipeline|pipeline/run.cpp|main_args.hpp"
      "cli_from_tests|tests/test_x.cpp|main_args.hpp"
      "core_from_solvers|core/mesh.cpp|solver.hpp"
      "core_from_pipeline|core/mesh.cpp|pipeline.hpp"
      "core_from_render|core/mesh.cpp|render.hpp"
      "core_from_features|core/mesh.cpp|regions.hpp"
      "core_from_cli|core/mesh.hpp|main_args.hpp"
      "core_from_starts|core/mesh.cpp|init_maps.hpp"
      "starts_from_pipeline|starts/laplace.cpp|pipeline.hpp"
      "starts_from_features|starts/tutte.cpp|regions.hpp"
      "starts_from_render|starts/barycentric.cpp|render.hpp"
      "starts_from_cli|starts/init_maps.hpp|main_args.hpp"
      "multilevel_from_pipeline|starts/multilevel.cpp|pipeline.hpp"
      "starts_from_solvers|starts/laplace.cpp|solver.hpp"
      "starts_from_multilevel|starts/auto.cpp|multilevel.hpp"
      "solvers_from_multilevel|solvers/newton/newton_backend.cpp|multilevel.hpp"
      "clean_multilevel_from_solvers|starts/multilevel.cpp|solver.hpp"
      "clean_compute_start|starts/compute_start.cpp|multilevel.hpp"
      "clean_starts_from_core|starts/unfold.cpp|init_maps.hpp"
      "render_from_solvers|render/render.cpp|newton_backend.hpp"
      "backend_from_backend|solvers/nlopt/nlopt_backend.cpp|newton_backend.hpp"
      "backend_from_backend_by_path|solvers/ceres/ceres_backend.cpp|newton/newton_backend.hpp"
      "clean|pipeline/run.cpp|mesh.hpp")
  set(headers cli/main_args.hpp core/mesh.hpp solvers/api/solver.hpp solvers/newton/newton_backend.hpp
      pipeline/pipeline.hpp render/render.hpp features/regions.hpp starts/init_maps.hpp starts/multilevel.hpp)
  set(failed "")
  foreach(c IN LISTS cases)
    string(REPLACE "|" ";" parts "${c}")
    list(GET parts 0 name)
    list(GET parts 1 file)
    list(GET parts 2 inc)
    set(root "${WORK_DIR}/${name}")
    file(REMOVE_RECURSE "${root}")
    foreach(h IN LISTS headers)
      file(WRITE "${root}/${h}" "#pragma once\n")
    endforeach()
    # Allowed includes beside the forbidden one: the check must flag exactly one.
    file(WRITE "${root}/${file}" "#include <vector>\n#include \"mesh.hpp\"\n// #include \"main_args.hpp\" (a comment)\n#include \"${inc}\"\n")
    file(WRITE "${root}/solvers/newton/newton_parts.cpp" "#include \"newton_backend.hpp\"\n#include \"solver.hpp\"\n")
    file(WRITE "${root}/cli/main.cpp" "#include \"main_args.hpp\"\n#include \"pipeline.hpp\"\n")
    sm_check_tree("${root}" count report)
    if(name MATCHES "^clean")
      set(expected 0)
    else()
      set(expected 1)
    endif()
    if(NOT count EQUAL expected)
      string(APPEND failed "  ${name}: ${count} violation(s) found, ${expected} expected\n${report}")
    endif()
    file(REMOVE_RECURSE "${root}")
  endforeach()
  if(NOT failed STREQUAL "")
    message(FATAL_ERROR "check_includes self-test failed:\n${failed}")
  endif()
  message(STATUS "check_includes self-test: every forbidden include was caught, the clean tree passed")
  return()
endif()

if(NOT SOURCE_DIR OR NOT IS_DIRECTORY "${SOURCE_DIR}")
  message(FATAL_ERROR "check_includes: -DSOURCE_DIR=<source root> is required")
endif()
sm_check_tree("${SOURCE_DIR}" count report)
if(count GREATER 0)
  message(FATAL_ERROR "check_includes: ${count} forbidden include(s):\n${report}")
endif()
message(STATUS "check_includes: no forbidden include in ${SOURCE_DIR}")

# Module libraries of spheremorph's core. CGAL is confined to certificate.cpp (slow to compile).
add_library(sm_mesh mesh.cpp mesh_io.cpp attributes.cpp topology.cpp shapes.cpp decimate.cpp distortion.cpp atomic_file.cpp)
target_include_directories(sm_mesh PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sm_mesh PUBLIC Eigen3::Eigen PRIVATE OpenMeshCore)
# Texture images (PNG, JPEG, BMP, TGA) through Debian's shared stb_image (libstb-dev).
pkg_check_modules(STB REQUIRED IMPORTED_TARGET GLOBAL stb)
target_link_libraries(sm_mesh PRIVATE PkgConfig::STB)
target_compile_definitions(sm_mesh PRIVATE _USE_MATH_DEFINES)
# decimate.cpp: OpenMesh's Decimater (its observer is compiled into OpenMeshTools).
target_link_libraries(sm_mesh PRIVATE OpenMeshTools)

add_library(sm_certificate certificate.cpp)
target_link_libraries(sm_certificate PUBLIC sm_mesh PRIVATE CGAL::CGAL)

# The problem of eq. 8-10 (objective, constraints, derivatives). The initial maps are in starts/.
add_library(sm_param problem.cpp)
target_link_libraries(sm_param PUBLIC sm_mesh sm_certificate)

# Overlay of two spherical maps and projection to both meshes (exact orientation via sm_certificate).
add_library(sm_overlay overlay.cpp)
target_link_libraries(sm_overlay PUBLIC sm_mesh sm_certificate)
target_compile_definitions(sm_overlay PRIVATE _USE_MATH_DEFINES)

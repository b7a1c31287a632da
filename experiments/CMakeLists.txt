# Experiments: kernel micro-benchmarks (Google Benchmark) and the end-to-end timing command.
# Built when SPHEREMORPH_BUILD_BENCHMARKS=ON; results are written under results/ (see results/README.md).
find_package(benchmark CONFIG REQUIRED)

add_executable(bench_kernels bench_kernels.cpp)
target_link_libraries(bench_kernels PRIVATE sm_param sm_starts benchmark::benchmark_main)

# Shared by the experiment programs: generated meshes by spec, the scaling fit.
add_library(sm_experiment_common experiment_common.cpp)
target_include_directories(sm_experiment_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sm_experiment_common PUBLIC sm_mesh sm_solver_api CLI11::CLI11)

# The experiments runner: declarations (experiments/tables/*.json, or built from a command line) of
# meshes x inits x back-ends, their runs and records, and the merge of records into tables.
add_library(sm_experiment_runner STATIC declaration.cpp runner.cpp merge.cpp)
target_link_libraries(sm_experiment_runner PUBLIC sm_pipeline sm_experiment_common)
target_compile_definitions(sm_experiment_runner PRIVATE SM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

add_executable(sm_experiment experiment.cpp feature_pairs.cpp)
target_link_libraries(sm_experiment PRIVATE sm_experiment_runner sm_feature_stage CLI11::CLI11)
target_compile_definitions(sm_experiment PRIVATE SM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

# End-to-end timing over meshes with repeats, tables and scaling fits (a front-end of the runner).
add_executable(sm_time_param time_param.cpp)
target_link_libraries(sm_time_param PRIVATE sm_experiment_runner)

# Back-ends side by side from one start (results/newton/; a front-end of the runner).
add_executable(bench_newton bench_newton.cpp)
target_link_libraries(bench_newton PRIVATE sm_experiment_runner)

# Morph renderer throughput through OSMesa (results/bench_render.json).
add_executable(bench_render bench_render.cpp)
target_link_libraries(bench_render PRIVATE sm_render sm_pipeline nlohmann_json::nlohmann_json CLI11::CLI11)
target_compile_definitions(bench_render PRIVATE SM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
target_link_libraries(bench_render PRIVATE sm_revision)

# Overlay of two spherical maps + projection (results/bench_overlay.json).
add_executable(bench_overlay bench_overlay.cpp)
target_link_libraries(bench_overlay PRIVATE sm_overlay sm_starts benchmark::benchmark_main)

# The feature stage: concavity, regions, matching of a pair, closed-form rotation (results/bench_features.json).
add_executable(bench_features bench_features.cpp)
target_link_libraries(bench_features PRIVATE sm_features_guided benchmark::benchmark_main)
target_compile_definitions(bench_features PRIVATE _USE_MATH_DEFINES)

# Ground-truth correspondences, correspondence error and morph quality (CGAL's AABB tree and
# self-intersection tests, confined to correspondence.cpp).
add_executable(sm_correspondence correspondence.cpp)
target_link_libraries(sm_correspondence PRIVATE sm_experiment_common sm_pipeline CGAL::CGAL nlohmann_json::nlohmann_json CLI11::CLI11)
target_compile_definitions(sm_correspondence PRIVATE _USE_MATH_DEFINES)

# The report's pictures (sphere maps coloured by distortion, feature regions and pairs), rendered by
# the renderer's shared shader (render/).
add_executable(sm_figures figures.cpp)
target_link_libraries(sm_figures PRIVATE sm_pipeline sm_feature_stage sm_render sm_experiment_common CLI11::CLI11
                      nlohmann_json::nlohmann_json)

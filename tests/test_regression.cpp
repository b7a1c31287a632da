// Regression over the real meshes in ../shared/data/meshes (CI and developer machines have it; a
// fresh clone does not: then every test here is skipped with a message saying so). Every mesh is
// mapped with --init auto and the Ipopt reference back-end, and with --init barycentric, and the
// result must be a certified-valid map. A wall-clock limit per solve (SM_REGRESSION_TIME_LIMIT,
// seconds, default 10) keeps CI bounded; a solve stopped by it must still end on a certified map.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <ostream>

#include "decimate.hpp"
#include "pipeline.hpp"

namespace {

namespace fs = std::filesystem;
using namespace sm;

const fs::path kSharedDir = fs::path(SM_SOURCE_DIR) / ".." / "shared" / "data" / "meshes";

std::vector<std::string> shared_meshes() {
  std::vector<std::string> out;
  std::error_code ec;
  if (!fs::is_directory(kSharedDir, ec)) return out;
  for (const auto& e : fs::directory_iterator(kSharedDir)) {
    const std::string ext = e.path().extension().string();
    if (ext == ".obj" || ext == ".off" || ext == ".ply" || ext == ".stl") out.push_back(e.path().filename().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

TEST(SharedMeshes, FolderPresent) {
  if (shared_meshes().empty())
    GTEST_SKIP() << "SKIPPED: " << kSharedDir << " is absent or empty: the regression over the shared meshes did not run";
  SUCCEED() << shared_meshes().size() << " shared meshes";
}

struct Case {
  std::string mesh;
  InitMethod init;
};
// Names the case in CTest's listing (instead of gtest's dump of the struct's bytes).
void PrintTo(const Case& c, std::ostream* os) { *os << fs::path(c.mesh).filename().string() << " init " << to_string(c.init); }

std::vector<Case> cases() {
  std::vector<Case> c;
  for (const auto& m : shared_meshes())
    for (InitMethod i : {InitMethod::Auto, InitMethod::Barycentric}) c.push_back({m, i});
  return c;
}

class SharedMeshRegression : public ::testing::TestWithParam<Case> {};

TEST_P(SharedMeshRegression, CertifiedValidMap) {
  const Case& c = GetParam();
  const std::string path = (kSharedDir / c.mesh).string();
  LoadedMesh lm = load_and_check_mesh(path);
  ParamRequest req;
  req.init = c.init;
  req.solver = "ipopt";
  const char* limit = std::getenv("SM_REGRESSION_TIME_LIMIT");
  req.solver_options.time_limit_s = limit ? std::atof(limit) : 10.0;
  const ParamRun run = run_param(lm.mesh, req);
  std::cout << c.mesh << " V=" << lm.mesh.num_vertices() << " init=" << to_string(run.init.method)
            << " init_ok=" << run.init.success << " init_it=" << run.init.iterations
            << " status=" << to_string(run.solve.status) << " end=" << to_string(run.solve.end_state)
            << " it=" << run.solve.iterations << " time=" << run.time_total_s << "s objective=" << run.solve.final_objective
            << " min_det=" << run.solve.certificate.min_det << "\n";
  EXPECT_TRUE(run.init.success) << "initial map not valid: " << run.init.message;
  ASSERT_TRUE(run.valid) << run.solve.message << "\n" << run.solve.certificate.report();
  // Independent re-check of the returned map.
  const Certificate again = certify_sphere_map(lm.mesh.F, run.solve.X);
  EXPECT_TRUE(again.valid) << again.report();
  EXPECT_EQ(again.flipped_faces, 0);
  EXPECT_GT(again.min_det, 0);
}

std::string case_name(const ::testing::TestParamInfo<Case>& info) {
  std::string s = info.param.mesh + "_" + to_string(info.param.init);
  for (char& ch : s)
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  return s;
}

INSTANTIATE_TEST_SUITE_P(Shared, SharedMeshRegression, ::testing::ValuesIn(cases()), case_name);
GTEST_ALLOW_UNINSTANTIATED_PARAMETERIZED_TEST(SharedMeshRegression);

// Issue 17: man-17495 decimated to 14000 vertices. The Laplacian does not unfold, the Tutte map is
// valid with a smallest det of 5e-19, and newton's line search fails there at step 0; auto must go
// on to the multilevel start (before: exit 3 with the Tutte map and the advice --eps 5.9e-16). 50
// steps from the multilevel start keep the test short (it stops at that limit, leaving its start).
TEST(Issue17, AutoLeavesATutteStartNewtonCannotLeave) {
  const fs::path path = kSharedDir / "man-17495.off";
  if (!fs::exists(path)) GTEST_SKIP() << "SKIPPED: " << path << " is absent";
  LoadedMesh lm = load_and_check_mesh(path.string());
  DecimateOptions o;
  o.target_vertices = 14000;
  lm.mesh = decimate_to_vertices(lm.mesh, o).mesh;
  ASSERT_EQ(lm.mesh.num_vertices(), 14000);
  ParamRequest req;  // the defaults: auto, newton
  req.solver_options.max_iterations = 50;
  const ParamRun run = run_param(lm.mesh, req);
  std::cout << run.init.message << "\n";
  ASSERT_EQ(run.left_starts.size(), 1u) << run.init.message;
  EXPECT_EQ(run.left_starts[0].method, InitMethod::Tutte);
  EXPECT_EQ(run.left_starts[0].solve.native_status, "newton_line_search_failed");
  EXPECT_EQ(run.left_starts[0].solve.iterations, 0);
  EXPECT_EQ(run.init.method, InitMethod::Multilevel);
  EXPECT_TRUE(run.valid);
  EXPECT_GT(run.solve.iterations, 0);
  EXPECT_LT(run.solve.final_objective, run.solve.initial_objective);
  EXPECT_EQ(stuck_at_start(run.solve), "");
}

}  // namespace

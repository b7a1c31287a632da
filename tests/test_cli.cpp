// The command line as a user meets it: exit codes, refusals without output files, the stats record.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "revision.hpp"
#include "mesh_io.hpp"
#include "program_test.hpp"
#include "shapes.hpp"

namespace {

namespace fs = std::filesystem;
using namespace sm;

class Cli : public sm::testing::ProgramTest {
 protected:
  Cli() : ProgramTest(SM_CLI, "sm_test_cli_") {}
  void SetUp() override {
    ProgramTest::SetUp();
    TriMesh bumpy = shapes::bumpy_sphere(2, 0.3, 3);
    write_mesh(p("bumpy.off"), bumpy);
    TriMesh tube = shapes::bent_tube(30, 8, 8.0, 0.3, 4.0);
    write_mesh(p("tube.obj"), tube);
    std::ofstream(p("open.off")) << "OFF\n4 3 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n";
  }
};

TEST_F(Cli, HelpForEverySubcommand) {
  EXPECT_EQ(run("--help"), 0);
  EXPECT_NE(out_.find("Exit codes"), std::string::npos);
  for (const char* sub : {"param", "morph", "check", "info", "solvers"}) EXPECT_EQ(run(std::string(sub) + " --help"), 0) << sub;
  EXPECT_EQ(run(""), 1);
  EXPECT_EQ(run("frobnicate"), 1);
}

TEST_F(Cli, InfoAcceptsAndRefuses) {
  EXPECT_EQ(run("info " + p("bumpy.off")), 0) << out_;
  EXPECT_NE(out_.find("accepted              yes"), std::string::npos) << out_;
  EXPECT_EQ(run("info " + p("open.off")), 2);
  EXPECT_NE(out_.find("boundary edge"), std::string::npos) << out_;
  EXPECT_EQ(run("info --json " + p("bumpy.off")), 0);
  EXPECT_EQ(nlohmann::json::parse(out_)["genus"], 0);
}

TEST_F(Cli, ParamWritesCertifiedMapAndStats) {
  ASSERT_EQ(run("param " + p("bumpy.off") + " -o " + p("s.obj") + " --stats " + p("s.json")), 0) << out_;
  ASSERT_TRUE(fs::exists(p("s.obj")));
  EXPECT_EQ(run("check " + p("bumpy.off") + " " + p("s.obj")), 0) << out_;
  EXPECT_NE(out_.find("VALID"), std::string::npos);
  std::ifstream in(p("s.json"));
  const nlohmann::json j = nlohmann::json::parse(in);
  for (const char* k : {"vertices", "faces", "constraints", "init", "solver", "iterations", "time_init_s", "time_solve_s",
                        "time_total_s", "objective", "valid", "flipped_faces", "min_det", "status", "solver_status",
                        "solver_message", "solver_options", "identity", "end_state", "solver_version", "solver_brief",
                        "limit", "phases"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_EQ(j["valid"], true);
  EXPECT_EQ(j["limit"]["kind"], "none");
  EXPECT_FALSE(j["solver_version"].get<std::string>().empty());
  EXPECT_FALSE(j["phases"].empty());
  EXPECT_EQ(j["flipped_faces"], 0);
  EXPECT_EQ(j["constraints"].get<int>(), j["vertices"].get<int>() + j["faces"].get<int>());
  EXPECT_EQ(j["solver"], "newton");  // the default back-end
  ASSERT_TRUE(j["identity"].contains("revision"));
  EXPECT_STREQ(j["identity"]["revision"].get<std::string>().c_str(), sm::git_revision());  // stamped at build time
  EXPECT_FALSE(j["identity"]["revision"].get<std::string>().empty());
  // Same vertex order and faces as the input.
  TriMesh in_mesh = read_mesh(p("bumpy.off")), out_mesh = read_mesh(p("s.obj"));
  EXPECT_EQ(in_mesh.F, out_mesh.F);
  EXPECT_EQ(in_mesh.V.rows(), out_mesh.V.rows());
}

// The limit that ended a solve, as the summary says it (no back-end named in the CLI): the
// iteration budget, a back-end option that replaces it, nlopt's evaluation budget.
TEST_F(Cli, TheLimitInEffectIsNamed) {
  // a start far from the optimum that meets eps: the bumpy sphere's radial projection, rotated
  const TriMesh bumpy = read_mesh(p("bumpy.off"));
  TriMesh rotated = bumpy;
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.8, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  rotated.V = bumpy.V.rowwise().normalized() * R.transpose();  // star-shaped about the origin
  write_mesh(p("rot.obj"), rotated);
  const std::string from_rotated = "param " + p("bumpy.off") + " --start " + p("rot.obj");
  EXPECT_EQ(run(from_rotated + " -o " + p("l.obj") + " --max-iter 2 --stats " + p("l.json")), 3) << out_;
  EXPECT_NE(out_.find("did not converge (iteration_limit, newton_iteration_limit) at --max-iter 2;"), std::string::npos)
      << out_;
  std::ifstream in(p("l.json"));
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["limit"], nlohmann::json({{"kind", "iterations"}, {"value", 2}, {"option", ""}}));
  EXPECT_NE(out_.find("solver " + j["solver_brief"].get<std::string>() + "  valid yes"), std::string::npos)
      << "the CLI prints the brief report: " << out_;
  EXPECT_EQ(run(from_rotated + " -o " + p("l.obj") + " --solver nlopt --solver-option max_evaluations=5"), 3) << out_;
  EXPECT_NE(out_.find("at max_evaluations=5 (objective evaluations);"), std::string::npos) << out_;
  EXPECT_EQ(run(from_rotated + " -o " + p("l.obj") + " --solver nlopt --max-iter 1"), 3) << out_;
  EXPECT_NE(out_.find("at --max-iter 1;"), std::string::npos) << out_;
  ASSERT_EQ(run("solvers"), 0);
  EXPECT_NE(out_.find("algorithm=barrier-lbfgs|auglag-lbfgs|slsqp"), std::string::npos) << out_;
}

TEST_F(Cli, PaperConstraintsCountAndSolverNone) {
  ASSERT_EQ(run("param " + p("bumpy.off") + " -o " + p("s.ply") + " --solver none --constraints paper --stats " + p("s.json")),
            0) << out_;
  std::ifstream in(p("s.json"));
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["constraints"].get<int>(), j["vertices"].get<int>() + 3 * j["faces"].get<int>());
  EXPECT_EQ(j["status"], "not_run");
  EXPECT_EQ(run("check " + p("bumpy.off") + " " + p("s.ply")), 0) << out_;
}

TEST_F(Cli, BadInputGetsCode2AndNoOutput) {
  EXPECT_EQ(run("param " + p("open.off") + " -o " + p("x.obj") + " --stats " + p("x.json")), 2);
  EXPECT_NE(out_.find(p("open.off")), std::string::npos) << "message must name the file: " << out_;
  EXPECT_FALSE(fs::exists(p("x.obj")));
  EXPECT_FALSE(fs::exists(p("x.json")));
  EXPECT_EQ(run("param " + p("missing.off") + " -o " + p("x.obj")), 2);
  EXPECT_FALSE(fs::exists(p("x.obj")));
}

TEST_F(Cli, UsageAndOutputErrors) {
  EXPECT_EQ(run("param " + p("bumpy.off") + " -o " + p("x.xyz")), 1);
  EXPECT_EQ(run("param " + p("bumpy.off") + " -o " + p("x.obj") + " --solver no-such"), 1);
  EXPECT_EQ(run("param " + p("bumpy.off") + " -o " + p("x.obj") + " --ipopt-option nonsense"), 1);
  EXPECT_EQ(run("param " + p("bumpy.off") + " -o " + p("no/dir/x.obj")), 4);
  EXPECT_FALSE(fs::exists(p("x.obj")));
}

TEST_F(Cli, LaplaceThatCannotUnfoldFailsWithoutOutput) {
  EXPECT_EQ(run("param " + p("tube.obj") + " -o " + p("t.obj") + " --init laplace --laplace-max-iter 1"), 3) << out_;
  EXPECT_FALSE(fs::exists(p("t.obj")));
  // auto falls back to tutte and succeeds.
  EXPECT_EQ(run("param " + p("tube.obj") + " -o " + p("t.obj") + " --laplace-max-iter 1 --stats " + p("t.json")), 0) << out_;
  std::ifstream in(p("t.json"));
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["init"], "tutte");
  EXPECT_EQ(j["init_attempts"].size(), 2u);
}

TEST_F(Cli, CheckRejectsAFoldedMap) {
  TriMesh m = read_mesh(p("bumpy.off"));
  TriMesh sphere = m;
  for (int i = 0; i < sphere.num_vertices(); ++i) sphere.V.row(i).normalize();
  sphere.V.col(0) *= -1;  // mirrored: every face negative
  write_mesh(p("mirror.obj"), sphere);
  EXPECT_EQ(run("check " + p("bumpy.off") + " " + p("mirror.obj")), 3);
  EXPECT_NE(out_.find("NOT VALID"), std::string::npos) << out_;
}

TEST_F(Cli, CheckRequiresTheMeshsFaces) {
  // A map with IN's positions but one face reversed is not a map of IN: refused as input (exit 2),
  // as morph --sphere-a and param --start refuse it.
  ASSERT_EQ(run("param " + p("bumpy.off") + " -o " + p("s.obj") + " --solver none"), 0) << out_;
  TriMesh s = read_mesh(p("s.obj"));
  std::swap(s.F(0, 1), s.F(0, 2));
  write_mesh(p("flipped.obj"), s);
  EXPECT_EQ(run("check " + p("bumpy.off") + " " + p("flipped.obj")), 2) << out_;
  EXPECT_NE(out_.find("its faces are not those of"), std::string::npos) << out_;
}

TEST_F(Cli, AMapBelowTheRequestedEpsIsNotASuccess) {
  // eps 0.9 of the mean face's det on a thin tube: newton cannot lift every face that far from
  // its start (it ends newton_converged_lowered_eps); the valid map is written, exit 3.
  EXPECT_EQ(run("param " + p("tube.obj") + " -o " + p("t.obj") + " --solver newton --eps 0.9"), 3) << out_;
  EXPECT_NE(out_.find("is below the requested eps"), std::string::npos) << out_;
  EXPECT_EQ(run("check " + p("tube.obj") + " " + p("t.obj")), 0) << out_;
}

// A map of bumpy.off with one vertex reflected across a neighbour: a few faces folded.
void write_folded_start(const std::string& valid_map, const std::string& out) {
  TriMesh s = read_mesh(valid_map);
  const int v = s.F(0, 0), u = s.F(0, 1);
  s.V.row(v) = (2 * s.V.row(u) - s.V.row(v)).normalized();
  write_mesh(out, s);
}

TEST_F(Cli, AllowInvalidStartOnlyWhereTheBackEndCanTakeIt) {
  ASSERT_EQ(run("param " + p("bumpy.off") + " -o " + p("s.obj") + " --solver none"), 0) << out_;
  write_folded_start(p("s.obj"), p("folded.obj"));
  ASSERT_EQ(run("check " + p("bumpy.off") + " " + p("folded.obj")), 3) << out_;  // not a valid map
  const std::string from_folded = "param " + p("bumpy.off") + " --start " + p("folded.obj");
  // Without the flag the folded start is refused, with it ipopt starts from it (its slacks start
  // interior), and the end is certified.
  EXPECT_EQ(run(from_folded + " -o " + p("f.obj") + " --solver ipopt"), 3) << out_;
  EXPECT_FALSE(fs::exists(p("f.obj")));
  ASSERT_EQ(run(from_folded + " -o " + p("f.obj") + " --solver ipopt --allow-invalid-start --stats " + p("f.json")), 0)
      << out_;
  EXPECT_NE(out_.find("not a valid map, solved from as it is: --allow-invalid-start"), std::string::npos) << out_;
  EXPECT_EQ(run("check " + p("bumpy.off") + " " + p("f.obj")), 0) << out_;
  {
    std::ifstream in(p("f.json"));
    const nlohmann::json j = nlohmann::json::parse(in);
    EXPECT_TRUE(j["allow_invalid_start"].get<bool>());
    EXPECT_TRUE(j["started_from_invalid"].get<bool>());
    EXPECT_FALSE(j["init_valid"].get<bool>());
    EXPECT_TRUE(j["valid"].get<bool>());
    EXPECT_TRUE(j["succeeded"].get<bool>());
    EXPECT_EQ(j["starts_tried"], nlohmann::json({"given"}));
  }
  // An end that is not valid is never written: no iteration from the folded start.
  EXPECT_EQ(run(from_folded + " -o " + p("g.obj") + " --solver ipopt --allow-invalid-start --solver-option max_iter=0"), 3)
      << out_;
  EXPECT_NE(out_.find("no valid map"), std::string::npos) << out_;
  EXPECT_FALSE(fs::exists(p("g.obj")));
  // A back-end that needs a valid start refuses the flag before any work: a usage error.
  for (const char* solver : {"newton", "ceres", "nlopt", "none"}) {
    EXPECT_EQ(run(from_folded + " -o " + p("h.obj") + " --stats " + p("h.json") + " --allow-invalid-start --solver " +
                  solver),
              1)
        << solver << ": " << out_;
    EXPECT_NE(out_.find("--allow-invalid-start: the " + std::string(solver) + " back-end cannot start from a map that is not valid"),
              std::string::npos)
        << out_;
    EXPECT_NE(out_.find("back-ends that can: ipopt"), std::string::npos) << out_;
    EXPECT_FALSE(fs::exists(p("h.obj")));
    EXPECT_FALSE(fs::exists(p("h.json")));
  }
  EXPECT_EQ(run("morph " + p("bumpy.off") + " " + p("bumpy.off") + " -o " + p("m") + " --no-render --allow-invalid-start"), 1)
      << out_;
  EXPECT_FALSE(fs::exists(p("m")));
  // The capability is listed.
  ASSERT_EQ(run("solvers"), 0);
  EXPECT_NE(out_.find("accepts_invalid_start=1"), std::string::npos) << out_;
  EXPECT_NE(out_.find("accepts_invalid_start=0"), std::string::npos) << out_;
}

TEST_F(Cli, ObjectiveDistortion) {
  ASSERT_EQ(run("param " + p("bumpy.off") + " -o " + p("d.obj") + " --objective distortion --stats " + p("d.json")), 0)
      << out_;
  EXPECT_EQ(run("check " + p("bumpy.off") + " " + p("d.obj")), 0) << out_;
  {
    std::ifstream in(p("d.json"));
    const nlohmann::json j = nlohmann::json::parse(in);
    EXPECT_EQ(j["objective_definition"]["kind"], "distortion");
    EXPECT_EQ(j["objective_definition"]["lambda"].get<double>(), 0.1);
    EXPECT_TRUE(j["succeeded"].get<bool>());
    EXPECT_TRUE(j.contains("paper_objective"));
  }
  ASSERT_EQ(run("param " + p("bumpy.off") + " -o " + p("e.obj") + " --stats " + p("e.json")), 0) << out_;
  {
    std::ifstream in(p("e.json"));
    const nlohmann::json j = nlohmann::json::parse(in);
    EXPECT_EQ(j["objective_definition"]["kind"], "paper");
  }
  // a back-end without the capability refuses before any work; a bad name is a usage error
  EXPECT_EQ(run("param " + p("bumpy.off") + " -o " + p("f.obj") + " --objective distortion --solver ceres"), 1)
      << out_;
  EXPECT_NE(out_.find("does not solve the distortion objective"), std::string::npos) << out_;
  EXPECT_FALSE(fs::exists(p("f.obj")));
  EXPECT_NE(run("param " + p("bumpy.off") + " -o " + p("f.obj") + " --objective nonsense"), 0) << out_;
  EXPECT_NE(run("param " + p("bumpy.off") + " -o " + p("f.obj") + " --objective-lambda -1"), 0) << out_;
  ASSERT_EQ(run("solvers"), 0);
  EXPECT_NE(out_.find("distortion_objective=1"), std::string::npos) << out_;
}

TEST_F(Cli, OutputThatIsTheInputIsRefused) {
  const auto before = fs::file_size(p("bumpy.off"));
  EXPECT_EQ(run("param " + p("bumpy.off") + " -o " + p("bumpy.off") + " --solver none"), 1) << out_;
  EXPECT_NE(out_.find("refusing to overwrite"), std::string::npos) << out_;
  EXPECT_EQ(fs::file_size(p("bumpy.off")), before);
  EXPECT_EQ(run("info " + p("bumpy.off")), 0) << out_;  // still the mesh
  EXPECT_EQ(run("param " + p("bumpy.off") + " -o " + p("x.obj") + " --stats " + p("x.obj") + " --solver none"), 1) << out_;
  EXPECT_FALSE(fs::exists(p("x.obj")));
  fs::create_directory(p("d.obj"));
  EXPECT_EQ(run("param " + p("bumpy.off") + " -o " + p("d.obj") + " --solver none"), 4) << out_;
  EXPECT_NE(out_.find("is a directory"), std::string::npos) << out_;
}

TEST_F(Cli, SolverOptionReachesTheBackEnd) {
  // A known option is used and recorded; an unknown one is a usage error with no output.
  ASSERT_EQ(run("param " + p("bumpy.off") + " -o " + p("s.obj") + " --solver ipopt --solver-option max_cpu_time=1000 --stats " +
                p("s.json")), 0) << out_;
  std::ifstream in(p("s.json"));
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["solver_options"]["max_cpu_time"], "1000") << j["solver_options"].dump();
  EXPECT_EQ(run("param " + p("bumpy.off") + " -o " + p("t.obj") + " --solver newton --solver-option frobnicate=1"), 1) << out_;
  EXPECT_NE(out_.find("frobnicate"), std::string::npos) << out_;
  EXPECT_FALSE(fs::exists(p("t.obj")));
  EXPECT_EQ(run("param " + p("bumpy.off") + " -o " + p("t.obj") + " --solver-option novalue"), 1) << out_;
  EXPECT_EQ(run("param " + p("bumpy.off") + " -o " + p("t.obj") + " --solver none --solver-option foo=1"), 1) << out_;
  // each value valid, the combination refused by Ceres (dogleg needs a factorization)
  EXPECT_EQ(run("param " + p("bumpy.off") + " -o " + p("t.obj") + " --solver ceres --solver-option linear_solver=cgnr"), 1)
      << out_;
  EXPECT_FALSE(fs::exists(p("t.obj")));
}

TEST_F(Cli, FeaturesWritesRegionsAndPoints) {
  write_mesh(p("star.obj"), shapes::spiky_star(2, 6, 1.8));
  ASSERT_EQ(run("features " + p("star.obj") + " -o " + p("f.ply") + " --json " + p("f.json")), 0) << out_;
  std::ifstream ply(p("f.ply"));
  std::string text((std::istreambuf_iterator<char>(ply)), {});
  const int faces = read_mesh(p("star.obj")).num_faces();
  EXPECT_NE(text.find("element face " + std::to_string(faces) + "\n"), std::string::npos);
  EXPECT_NE(text.find("property int region"), std::string::npos);
  std::ifstream in(p("f.json"));
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_GE(j["regions"].size(), 6u) << "every spike its own region";
  EXPECT_GE(j["feature_points"].size(), j["regions"].size());
  EXPECT_EQ(j["faces"], faces);
  // Refusals: not .ply, a missing or refused input (exit 2, nothing written), OUT = IN.
  EXPECT_EQ(run("features " + p("star.obj") + " -o " + p("f.obj")), 1) << out_;
  EXPECT_EQ(run("features " + p("missing.obj") + " -o " + p("g.ply")), 2) << out_;
  EXPECT_EQ(run("features " + p("open.off") + " -o " + p("g.ply")), 2) << out_;
  EXPECT_FALSE(fs::exists(p("g.ply")));
  EXPECT_EQ(run("features " + p("f.ply") + " -o " + p("f.ply")), 1) << out_;
}

}  // namespace

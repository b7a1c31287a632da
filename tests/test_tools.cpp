// The timing and benchmark programs (sm_time_param, bench_newton, bench_render) run as a user
// would: bad arguments are usage errors found before any work, an output that is an input or
// cannot be written is refused before any work, and an input mesh is never overwritten.
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>

#include "program_test.hpp"

namespace {

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

const char* kTetra = "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";

class TimeParam : public sm::testing::ProgramTest {
 protected:
  TimeParam() : ProgramTest(SM_TIME_PARAM, "sm_time_param_test_") {}
};

TEST_F(TimeParam, NumbersAreCheckedStrictly) {
  for (const char* bad : {"--repeats 1e10", "--repeats 0", "--repeats 2x", "--max-iter 2147483648",
                          "--time-limit 0x10", "--time-limit -1", "--time-limit inf"}) {
    EXPECT_EQ(run(std::string(bad) + " gen:icosphere:1"), 1) << bad << ": " << out_;
    EXPECT_NE(out_.find("expects"), std::string::npos) << bad << ": " << out_;
  }
}

TEST_F(TimeParam, TheInputIsNeverTheOutput) {
  const std::string mesh = p("tetra.off");
  std::ofstream(mesh) << kTetra;
  EXPECT_EQ(run("--solver none --out " + mesh + " " + mesh), 1) << out_;
  EXPECT_NE(out_.find("refusing to overwrite"), std::string::npos) << out_;
  EXPECT_EQ(read_file(mesh), kTetra);
}

TEST_F(TimeParam, OutputProblemsAreFoundBeforeAnyWork) {
  EXPECT_EQ(run("--solver none --out " + p("no/such/dir/x.json") + " gen:icosphere:1"), 4) << out_;
  EXPECT_NE(out_.find("does not exist"), std::string::npos) << out_;
  EXPECT_EQ(out_.find("run 1/1"), std::string::npos) << "it ran before refusing: " << out_;
  EXPECT_EQ(run("--solver none --out " + dir_.string() + " gen:icosphere:1"), 4) << out_;
  EXPECT_NE(out_.find("is a directory"), std::string::npos) << out_;
}

TEST_F(TimeParam, AppendAndReportRefuseFilesThatAreNotRunRecords) {
  const std::string other = p("other.json");
  std::ofstream(other) << "[{\"a\": 1}]\n";
  EXPECT_EQ(run("--solver none --append --out " + other + " gen:icosphere:1"), 2) << out_;
  EXPECT_NE(out_.find("not a file of sm_time_param run records"), std::string::npos) << out_;
  EXPECT_EQ(read_file(other), "[{\"a\": 1}]\n");  // untouched, and nothing was run
  EXPECT_EQ(run("--report " + other), 2) << out_;
  EXPECT_NE(out_.find(other), std::string::npos) << out_;
  // a real records file is accepted by both
  const std::string recs = p("recs.json");
  ASSERT_EQ(run("--solver none --out " + recs + " gen:icosphere:1"), 0) << out_;
  EXPECT_EQ(run("--solver none --append --out " + recs + " gen:icosphere:2"), 0) << out_;
  EXPECT_EQ(run("--report " + recs), 0) << out_;
  EXPECT_NE(out_.find("gen:icosphere:2"), std::string::npos) << out_;
}

TEST_F(TimeParam, ABadMeshIsReportedAndTheOthersRun) {  // through the experiments runner
  const std::string recs = p("recs.json");
  EXPECT_EQ(run("--solver none --repeats 2 --out " + recs + " gen:icosphere:1 " + p("missing.off") + " gen:bumpy:1"), 2)
      << out_;
  EXPECT_NE(out_.find("missing.off"), std::string::npos) << out_;
  EXPECT_NE(out_.find("| gen:bumpy:1 |"), std::string::npos) << out_;  // the table
  const nlohmann::json r = nlohmann::json::parse(read_file(recs));
  ASSERT_EQ(r.size(), 4u);
  EXPECT_EQ(r[0].at("input"), "gen:icosphere:1");
  EXPECT_EQ(r[3].at("input"), "gen:bumpy:1");
  EXPECT_EQ(r[3].at("repeat"), 1);
  for (const char* k : {"repeats", "env", "load_average_before", "identity", "time_total_s", "peak_rss_mib"})
    EXPECT_TRUE(r[0].contains(k)) << k;
  EXPECT_FALSE(r[0].contains("trace"));
}

class BenchNewton : public sm::testing::ProgramTest {
 protected:
  BenchNewton() : ProgramTest(SM_BENCH_NEWTON, "bench_newton_test_") {}
};

TEST_F(BenchNewton, BadArgumentsAreUsageErrorsBeforeAnyWork) {
  EXPECT_EQ(run("--help"), 0);
  EXPECT_NE(out_.find("usage: bench_newton"), std::string::npos) << out_;
  const std::string out = p("r.json");
  for (const char* bad :
       {"--init foo", "--opt nonsense=1", "--solvers newton,ipopt --ipopt-opt bogus_opt=1", "--ipopt-opt max_iter=abc",
        "--solvers foo", "--solvers ,", "--repeats 0", "--time-limit 5abc", "--time-limit -1", "--lod abc",
        "--solvers ipopt --opt mu_factor=0.2", "--loop 9"}) {
    EXPECT_EQ(run(std::string(bad) + " --out " + out + " gen:icosphere:1"), 1) << bad << ": " << out_;
    EXPECT_FALSE(std::filesystem::exists(out)) << bad << ": records were written before the refusal";
  }
}

TEST_F(BenchNewton, RefusedMeshesAndStartsAreNotASuccess) {
  EXPECT_EQ(run("--solvers newton " + p("missing.off")), 2) << out_;
  EXPECT_NE(out_.find("missing.off"), std::string::npos) << out_;
  EXPECT_EQ(run("--solvers newton gen:icosphere:2junk"), 2) << out_;
  // a start that does not unfold (the Laplacian on the bent tube) is said, and exit 2
  EXPECT_EQ(run("--solvers newton --init laplace gen:tube:12"), 2) << out_;
  EXPECT_NE(out_.find("no valid start"), std::string::npos) << out_;
  // and a good run exits 0 with its record
  const std::string out = p("ok.json");
  EXPECT_EQ(run("--solvers newton --out " + out + " gen:icosphere:2"), 0) << out_;
  EXPECT_NE(read_file(out).find("\"solver\": \"newton\""), std::string::npos);
}

TEST_F(BenchNewton, EveryBackEndFromTheOneStartWithItsOwnRecordNames) {  // through the experiments runner
  const std::string out = p("r.json");
  const std::string args = "--solvers newton,none,ipopt --init barycentric --ipopt-time-limit 30 --time-limit 20";
  ASSERT_EQ(run(args + " --lod 100 --repeats 2 --out " + out + " gen:bumpy:2"), 0) << out_;
  EXPECT_NE(out_.find("gen:bumpy:2-lod100: newton vs none: objective gap"), std::string::npos) << out_;
  EXPECT_NE(out_.find("gen:bumpy:2-lod100: newton vs ipopt: objective gap"), std::string::npos) << out_;
  const nlohmann::json r = nlohmann::json::parse(read_file(out));
  ASSERT_EQ(r.size(), 6u);  // solvers x repeats
  const double start = r[0].at("start_objective");
  EXPECT_NEAR(r[2].at("objective").get<double>(), start, 1e-12 * start);  // none returns the start
  for (const auto& j : r) {
    for (const char* k :
         {"mesh",           "input",           "vertices",  "faces",  "init",        "init_message", "time_init_s",
          "local_unfold",   "start_objective", "solver",    "repeat", "iterations",  "time_solve_s", "objective",
          "objective_kind", "status",          "end_state", "valid",  "certificate", "peak_rss_mib", "load_before",
          "load_after",     "message",         "revision",  "options"})
      EXPECT_TRUE(j.contains(k)) << k;
    EXPECT_EQ(j.at("mesh"), "gen:bumpy:2-lod100");
    EXPECT_EQ(j.at("input"), "gen:bumpy:2");
    EXPECT_EQ(j.at("vertices"), 100);
    EXPECT_EQ(j.at("local_unfold"), "off");
    EXPECT_EQ(j.at("init"), "barycentric");
    EXPECT_EQ(j.at("start_objective").get<double>(), start) << j.at("solver");
    EXPECT_EQ(j.at("init_attempts").at(0).at("time_s"), r[0].at("init_attempts").at(0).at("time_s"));  // made once
    EXPECT_EQ(j.at("time_limit_s"), j.at("solver") == "ipopt" ? 30 : 20);
  }
  // an objective a back-end does not solve is a usage error before any work
  EXPECT_EQ(run("--solvers newton,nlopt --objective distortion --out " + p("d.json") + " gen:icosphere:1"), 1) << out_;
  EXPECT_TRUE(out_.find("does not solve the distortion objective") != std::string::npos ||
              out_.find("'nlopt' is not compiled in") != std::string::npos)
      << out_;
  EXPECT_FALSE(std::filesystem::exists(p("d.json")));
}

TEST_F(BenchNewton, TheInputIsNeverTheOutput) {
  const std::string mesh = p("tetra.off");
  std::ofstream(mesh) << kTetra;
  EXPECT_EQ(run("--solvers newton --out " + mesh + " " + mesh), 1) << out_;
  EXPECT_EQ(read_file(mesh), kTetra);
  EXPECT_EQ(run("--solvers newton --out " + dir_.string() + " gen:icosphere:1"), 4) << out_;
}

class BenchRender : public sm::testing::ProgramTest {
 protected:
  BenchRender() : ProgramTest(SM_BENCH_RENDER, "bench_render_test_") {}
};

TEST_F(BenchRender, AnUnwritableOutputIsFoundBeforeRendering) {
  EXPECT_EQ(run("--out " + p("no/such/dir/r.json")), 4) << out_;
  EXPECT_NE(out_.find("does not exist"), std::string::npos) << out_;
  EXPECT_EQ(out_.find("fps"), std::string::npos) << "it rendered before refusing: " << out_;
}

}  // namespace
